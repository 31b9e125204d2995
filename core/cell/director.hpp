#pragma once
// Point physics of the cell's active nematic director h (Fan & Li, Sec. 2.3.1 and 2.4,
// Eq. 25-29 and 43-46): pure functions on fixed-size Eigen types, dim = 3, or dim = 2 (plane
// strain: h, l and sigma are the in-plane blocks). The assembly over the mesh lives in
// cell/nematic_term.hpp.
//
// Units (reference/calibration.md, "Units of the nematic constants"): h is dimensionless;
// gamma m^2/s (a diffusivity), epsilon m, eta N, xi Pa, nu1, nu2, lambda dimensionless. Then
// lap h is 1/m^2, r(h) 1/m^2, Dh/Dt 1/s and s = -eta lap h is N/m^2 = Pa, a stress.
//
// The time rate of Eq. 29 and its objectivity. Eq. 29 sets
//   D~h/Dt = Dh/Dt + l^T h,   l = d + w (w = skew(l)), so l^T h = d h - w h,
//   D~h/Dt = (Dh/Dt - w h) + d h = Jaumann rate + d h.
// Under a superposed rigid motion x* = Q(t) x + c(t) with h* = Q h (h a spatial vector) and
// l* = Q l Q^T + Omega, Omega = dQ/dt Q^T skew:
//   Dh*/Dt + l*^T h* = (Omega Q h + Q Dh/Dt) + (Q l^T Q^T - Omega) Q h = Q (Dh/Dt + l^T h),
// so the rate IS objective (tests/test_nematic.cpp checks it for random Q, Omega, l, h). It is
// not, however, a corotational rate as the text calls it: D~h/Dt = 0 convects h as a
// covector (like the normal of a material surface, h(t) = F^-T h(0)), i.e. the lower-convected
// (Oldroyd/Cotter-Rivlin) rate of a vector. It differs from the corotational (Jaumann) rate by
// the stretch term d h, so with Eq. 29 the -nu1 d h coupling of Eq. 26 acts as -(1 + nu1) d h
// relative to the corotational frame. Eq. 26 with Eq. 29, solved for the material rate:
//   Dh/Dt = w h - (1 + nu1) d h - nu2 tr(l) h + gamma (lap h - r(h)).
// The term integrates the spin part w h with a Cayley (Hughes-Winget) rotation, exact in
// length and incrementally objective: a rigidly rotating cell carries its director along
// without growth of |h|; everything else is forward Euler.

#include <Eigen/Core>
#include <Eigen/LU>

#include "params/parameters.hpp"

#include <cmath>

namespace cellspread {

/// The director field's and the nematic stress's constants (Eq. 25-28) are the [nematic]
/// section itself (params/parameters.hpp: NematicParams, SI).

template <int dim>
using NematicTensor = Eigen::Matrix<double, dim, dim>;

template <int dim>
using DirectorVector = Eigen::Matrix<double, dim, 1>;

/// The dipole moment m = e_ijk sigma_jk e_i (Eq. 43): a 3-vector in 3D; in plane strain only
/// its out-of-plane component m_3 = sigma_12 - sigma_21 exists, stored as a 1-vector.
template <int dim>
using DipoleMoment = Eigen::Matrix<double, (dim == 3 ? 3 : 1), 1>;

/// Eq. 28: Landau-Ginzburg potential R(h) = (|h|^2 - 1)^2 / (4 eps^2), 1/m^2.
template <int dim>
double landau_ginzburg_potential(const DirectorVector<dim>& h, double epsilon) {
  const double excess = h.squaredNorm() - 1.0;
  return excess * excess / (4.0 * epsilon * epsilon);
}

/// Eq. 28: r(h) = dR/dh = h (|h|^2 - 1) / eps^2, 1/m^2.
template <int dim>
DirectorVector<dim> landau_ginzburg_force(const DirectorVector<dim>& h, double epsilon) {
  return ((h.squaredNorm() - 1.0) / (epsilon * epsilon)) * h;
}

/// Eq. 25: molecular field s = -eta lap(h), Pa (laplacian in 1/m^2, eta in N).
template <int dim>
DirectorVector<dim> molecular_field(const DirectorVector<dim>& laplacian_h, double eta) {
  return -eta * laplacian_h;
}

/// Eq. 25, terms 3-5: the nematic part of the cell's Cauchy stress, Pa,
///   sigma_n = lambda/2 (h (x) s + s (x) h) - 1/2 (h (x) s - s (x) h) - xi h (x) h,
/// with (a (x) b)_ij = a_i b_j. Asymmetric: its antisymmetric part -1/2 (h (x) s - s (x) h)
/// has the dipole moment m = s x h (Eq. 43). The fluid part kappa ln J 1 + 2 mu d
/// (cell/fluid_law.hpp) is symmetric and adds nothing to m.
/// Entry by entry, on doubles or on four elements side by side (util/simd.hpp: the batched
/// stress pass of cell/nematic_stress.cpp), the same operations either way.
template <int dim, typename Value>
[[gnu::always_inline]] inline void nematic_stress_entries(const Value (&h)[dim], const Value (&s)[dim],
                                                          const NematicParams& c, Value (&sigma)[dim][dim]) {
  const double symmetric = 0.5 * c.lambda;
  for (int i = 0; i < dim; ++i) {
    for (int j = 0; j < dim; ++j) {
      const Value hs = h[i] * s[j];
      const Value sh = h[j] * s[i];
      sigma[i][j] = symmetric * (hs + sh) - 0.5 * (hs - sh) - c.xi * (h[i] * h[j]);
    }
  }
}

/// nematic_stress_entries as a tensor.
template <int dim>
[[gnu::always_inline]] inline NematicTensor<dim> nematic_stress(const DirectorVector<dim>& h, const DirectorVector<dim>& s,
                                  const NematicParams& c) {
  double h_entries[dim], s_entries[dim], sigma[dim][dim];
  for (int i = 0; i < dim; ++i) {
    h_entries[i] = h[i];
    s_entries[i] = s[i];
  }
  nematic_stress_entries<dim>(h_entries, s_entries, c, sigma);
  NematicTensor<dim> tensor;
  for (int i = 0; i < dim; ++i) {
    for (int j = 0; j < dim; ++j) tensor(i, j) = sigma[i][j];
  }
  return tensor;
}

/// Eq. 26 with the rate of Eq. 29, solved for the material rate Dh/Dt, 1/s:
///   Dh/Dt = -l^T h + gamma (lap h - r(h)) - nu1 d h - nu2 tr(l) h,
/// l the velocity gradient (1/s, Eq. 27), laplacian_h in 1/m^2.
template <int dim>
DirectorVector<dim> director_material_rate(const DirectorVector<dim>& h, const DirectorVector<dim>& laplacian_h,
                                           const NematicTensor<dim>& l, const NematicParams& c) {
  const NematicTensor<dim> d = 0.5 * (l + l.transpose());
  return -l.transpose() * h + c.gamma * (laplacian_h - landau_ginzburg_force<dim>(h, c.epsilon)) - c.nu1 * (d * h) -
         (c.nu2 * l.trace()) * h;
}

/// director_material_rate minus its spin part w h (w = skew(l)): the part the term integrates
/// by forward Euler, 1/s:  -(1 + nu1) d h - nu2 tr(l) h + gamma (lap h - r(h)).
template <int dim>
DirectorVector<dim> director_rate_without_spin(const DirectorVector<dim>& h, const DirectorVector<dim>& laplacian_h,
                                               const NematicTensor<dim>& l, const NematicParams& c) {
  const NematicTensor<dim> d = 0.5 * (l + l.transpose());
  return c.gamma * (laplacian_h - landau_ginzburg_force<dim>(h, c.epsilon)) - (1.0 + c.nu1) * (d * h) -
         (c.nu2 * l.trace()) * h;
}

/// Cayley (Hughes-Winget) rotation of a spin w (skew, 1/s) over dt:
///   R = (1 - dt/2 w)^-1 (1 + dt/2 w),
/// orthogonal for any skew w and dt, second-order accurate for exp(w dt): its angle
/// 2 atan(|w| dt / 2) lags |w| dt by (|w| dt)^3 / 12 per step.
template <int dim>
NematicTensor<dim> cayley_rotation(const NematicTensor<dim>& spin, double dt) {
  const NematicTensor<dim> identity = NematicTensor<dim>::Identity();
  return (identity - (0.5 * dt) * spin).inverse() * (identity + (0.5 * dt) * spin);
}

/// Eq. 43: m = e_ijk sigma_jk e_i, Pa: (sigma_23 - sigma_32, sigma_31 - sigma_13,
/// sigma_12 - sigma_21) in 3D, (sigma_12 - sigma_21) in plane strain.
template <int dim>
DipoleMoment<dim> dipole_moment(const NematicTensor<dim>& sigma) {
  DipoleMoment<dim> m;
  if constexpr (dim == 3) {
    m << sigma(1, 2) - sigma(2, 1), sigma(2, 0) - sigma(0, 2), sigma(0, 1) - sigma(1, 0);
  } else {
    m << sigma(0, 1) - sigma(1, 0);
  }
  return m;
}

/// Eq. 46: cos(theta-bar) = p/|p| . n, with p = m - m0 (Eq. 44) and n the unit nematic axis.
/// Returns 0 where p = 0 (no direction: the initial state of Sec. 2.4, where m = m0). In plane
/// strain p is normal to the plane and n lies in it, so the order parameter is identically 0:
/// it exists only in 3D.
template <int dim>
double orientation_order(const DipoleMoment<dim>& p, const DirectorVector<dim>& n) {
  if constexpr (dim == 3) {
    const double length = p.norm();
    const double n_length = n.norm();
    if (length == 0.0 || n_length == 0.0) return 0.0;
    return p.dot(n) / (length * n_length);
  } else {
    (void)p;
    (void)n;
    return 0.0;
  }
}

}  // namespace cellspread
