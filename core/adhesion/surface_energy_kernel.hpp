#pragma once
// The surface-surface kernel of the adhesion energy: the exact surface form of the body-body
// energy of Eq. 7 (Fan & Li, Sec. 2.2.1), its plane-strain reduction, the shifted-force
// cutoff, and the flat-gap law that the cutoff kernel implies. SI units: lengths in m,
// eps in J, particle densities in 1/m^3; K in J m^2 (3D) and J m^3 (2D).
//
// Why not Eq. 9/12 as printed. The two pair forces of Eq. 9 and Eq. 12 sum to
// b1 b2 psi s12 x (n2 x n1), which vanishes only for parallel normals, and neither is the
// gradient of an energy: discretised, they conserve neither momentum nor energy. The energy
// of Eq. 7 has an exact surface form instead.
//
// Derivation (3D). Choose a radial K(r) with Laplacian(K) = -phi, i.e. (r^2 K')' = -r^2 phi,
// and K' -> 0 at infinity: r^2 K'(r) = Int_r^inf phi(t) t^2 dt, which is r^3 psi(r) by the
// definition of psi (Eq. 10). So
//     K'(r) = r psi(r),   K(r) = -Int_r^inf s psi(s) ds = -(2/3) eps [ s0^12/(60 r^10) - s0^6/(4 r^4) ]
//           = eps s0^2 [ (1/6) x^4 - (1/90) x^10 ],  x = s0 / r      (psi of Eq. 11).
// For disjoint bodies phi(|x2 - x1|) = -Laplacian_2 K, and Grad_2 K = -Grad_1 K, so the
// divergence theorem in Omega_2 and then in Omega_1 turns Eq. 7 into
//     Pi_ac = b1 b2 Int_dOmega1 Int_dOmega2 (n1 . n2) K(|x2 - x1|) da1 da2,
// exact for closed surfaces and constant densities. The integrand is invariant under rigid
// motions of both bodies together, so its gradient conserves momentum and angular momentum.
//
// Check against Eq. 9 (flat facing half-spaces at gap g, n1 . n2 = -1). Per unit area of
// surface 1, with s^2 = rho^2 + g^2 over the plane of surface 2,
//     U(g) = -b1 b2 2 pi Int_g^inf K(s) s ds = (4 pi/3) b1 b2 eps [ s0^12/(480 g^8) - s0^6/(8 g^2) ],
// the flat_energy of lennard_jones.hpp, and dU/dg = 2 pi b1 b2 g K(g) = -2 pi b1 b2 g
// Int_g^inf s psi ds is the flat traction of Eq. 9 integrated over a plane. On flat facing
// surfaces the forces of this form ARE those of Eq. 9/12; elsewhere they are the exact
// gradient of an energy.
//
// Plane strain (2D). The bodies are prisms of infinite depth and the energy is per metre of
// depth: integrating the 3D kernel along the depth z of surface 2,
//     K2(s) = Int_-inf^inf K(sqrt(s^2 + z^2)) dz,
// with Int (s^2 + z^2)^-m dz = s^(1-2m) sqrt(pi) Gamma(m - 1/2) / Gamma(m) (m = 5: 35 pi/128,
// m = 2: pi/2):
//     K2(s) = -(2/3) eps [ (s0^12/60)(35 pi/128) s^-9 - (s0^6/4)(pi/2) s^-3 ]
//           = eps s0^3 [ (pi/12) x^3 - (7 pi/2304) x^9 ],
//     K2'(s) = eps s0^2 [ (7 pi/256) x^10 - (pi/4) x^4 ].
// Flat facing lines reproduce the same U(g) per unit length (Int s^-9 dx = (32/35) g^-8,
// Int s^-3 dx = 2 g^-2 over the line), which a unit test checks numerically.
//
// Cutoff (shifted force). With the range rc,
//     K_c(s) = K(s) - K(rc) - (s - rc) K'(rc)   for s < rc,   0 beyond,
// so K_c and K_c' are continuous at rc (energy and force continuous; K_c'' jumps). In 3D
// Laplacian(K_c) = -phi - 2 K'(rc)/r inside rc, so the cutoff kernel is the exact surface form
// of the body-body energy of the modified pair potential phi_c(r) = phi(r) + 2 K'(rc)/r for
// r < rc and 0 beyond: K'(rc) = rc psi(rc) < 0, a little extra attraction inside the range.
// In 2D the cut is applied to K2, i.e. to the in-plane distance. The flat-gap functions below
// give the energy, traction, equilibrium gap and work of adhesion of the cutoff kernel.

#include "adhesion/lennard_jones.hpp"
#include "util/simd.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace cellspread {

/// Surface kernel without cutoff: K(s) (dim 3, J m^2) or K2(s) (dim 2, J m^3); see the file
/// comment. s in m, > 0.
inline double surface_kernel(const LennardJones& lj, double s, int dim) {
  constexpr double pi = std::numbers::pi;
  const double x = lj.sigma0 / s;
  const double x2 = x * x;
  const double x4 = x2 * x2;
  const double s0 = lj.sigma0;
  if (dim == 3) return lj.epsilon * s0 * s0 * x4 * (1.0 / 6.0 - x4 * x2 / 90.0);
  const double x3 = x2 * x;
  return lj.epsilon * s0 * s0 * s0 * x3 * (pi / 12.0 - 7.0 * pi / 2304.0 * x4 * x2);
}

/// dK/ds (dim 3: s psi(s), J m; dim 2: dK2/ds, J m^2). s in m, > 0.
inline double surface_kernel_derivative(const LennardJones& lj, double s, int dim) {
  constexpr double pi = std::numbers::pi;
  const double x = lj.sigma0 / s;
  const double x2 = x * x;
  const double x4 = x2 * x2;
  const double x6 = x4 * x2;
  const double s0 = lj.sigma0;
  if (dim == 3) return lj.epsilon * s0 * x4 * x * (x6 / 9.0 - 2.0 / 3.0);
  return lj.epsilon * s0 * s0 * x4 * (7.0 * pi / 256.0 * x6 - pi / 4.0);
}

/// Shifted-force cutoff kernel K_c(s) = K(s) - K(rc) - (s - rc) K'(rc) for s < rc, else 0.
inline double cutoff_surface_kernel(const LennardJones& lj, double s, double cutoff, int dim) {
  if (s >= cutoff) return 0.0;
  return surface_kernel(lj, s, dim) - surface_kernel(lj, cutoff, dim) -
         (s - cutoff) * surface_kernel_derivative(lj, cutoff, dim);
}

/// dK_c/ds = K'(s) - K'(rc) for s < rc, else 0.
inline double cutoff_surface_kernel_derivative(const LennardJones& lj, double s, double cutoff, int dim) {
  if (s >= cutoff) return 0.0;
  return surface_kernel_derivative(lj, s, dim) - surface_kernel_derivative(lj, cutoff, dim);
}

/// K_c and K_c'/s at one distance: what the pair loop needs.
struct KernelValue {
  double k;           ///< K_c(s), J m^2 (3D) or J m^3 (2D)
  double dk_over_s;   ///< K_c'(s) / s, J (3D) or J m (2D)
};

/// The cutoff kernel with its constants precomputed once, for the pair loop: evaluated from
/// s^2 with one square root and one division. Valid only for 0 < s^2 < rc^2; callers
/// skip s^2 >= rc^2, where K_c and K_c' vanish.
template <int dim>
class CutoffSurfaceKernel {
 public:
  CutoffSurfaceKernel(const LennardJones& lj, double cutoff)
      : s0_sq_(lj.sigma0 * lj.sigma0), s0_(lj.sigma0), cutoff_(cutoff) {
    if (!(cutoff > 0.0) || !(lj.sigma0 > 0.0)) throw std::invalid_argument("CutoffSurfaceKernel: need rc > 0 and s0 > 0");
    constexpr double pi = std::numbers::pi;
    const double eps = lj.epsilon;
    const double s0 = lj.sigma0;
    if constexpr (dim == 3) {
      // K = x^4 (eps s0^2/6 - eps s0^2 x^6/90); K'/s = x^6 (-2 eps/3 + eps x^6/9): no s needed.
      k_low_ = eps * s0 * s0 / 6.0;
      k_high_ = -eps * s0 * s0 / 90.0;
      d_low_ = -2.0 * eps / 3.0;
      d_high_ = eps / 9.0;
    } else {
      // K2 = x^3 (pi eps s0^3/12 - 7 pi eps s0^3 x^6/2304); K2'/s = x^5 (-pi eps s0/4 + 7 pi eps s0 x^6/256).
      k_low_ = pi * eps * s0 * s0 * s0 / 12.0;
      k_high_ = -7.0 * pi * eps * s0 * s0 * s0 / 2304.0;
      d_low_ = -pi * eps * s0 / 4.0;
      d_high_ = 7.0 * pi * eps * s0 / 256.0;
    }
    k_rc_ = surface_kernel(lj, cutoff, dim);
    dk_rc_ = surface_kernel_derivative(lj, cutoff, dim);
  }

  double cutoff() const { return cutoff_; }
  double cutoff_squared() const { return cutoff_ * cutoff_; }

  /// Multiplications only, besides the square root and 1/s: the constants' divisions are done
  /// once in the constructor.
  KernelValue operator()(double s_sq) const {
    KernelValue value;
    evaluate(s_sq, value.k, value.dk_over_s);
    return value;
  }

  /// operator() on four squared distances side by side (util/simd.hpp), each lane operation
  /// for operation the scalar arithmetic, so bit for bit its values (the four-lane pair loop of
  /// adhesion/adhesion_term.cpp). The square roots compile to one vector instruction where the
  /// translation unit is built without errno from sqrt (-fno-math-errno), else to four calls.
  [[gnu::always_inline]] void lanes(const Lanes4& s_sq, Lanes4& k, Lanes4& dk_over_s) const {
    evaluate(s_sq, k, dk_over_s);
  }

 private:
  // Out-parameters: a 32-byte vector returned from a function compiled for SSE2 changes the ABI.
  [[gnu::always_inline]] static void square_root(double value, double& root) { root = std::sqrt(value); }
  [[gnu::always_inline]] static void square_root(const Lanes4& value, Lanes4& root) {
    for (int l = 0; l < 4; ++l) root[l] = std::sqrt(value[l]);
  }

  /// K_c(s) and K_c'(s)/s from s^2, on a double or on four lanes (the same operations).
  template <typename Value>
  [[gnu::always_inline]] void evaluate(const Value& s_sq, Value& k, Value& dk_over_s) const {
    Value s;
    square_root(s_sq, s);
    const Value inv_s = 1.0 / s;
    const Value x2 = s0_sq_ * (inv_s * inv_s);
    const Value x4 = x2 * x2;
    const Value x6 = x4 * x2;
    if constexpr (dim == 3) {
      k = x4 * (k_low_ + k_high_ * x6);
      dk_over_s = x6 * (d_low_ + d_high_ * x6);
    } else {
      const Value x = s0_ * inv_s;
      k = x2 * x * (k_low_ + k_high_ * x6);
      dk_over_s = x4 * x * (d_low_ + d_high_ * x6);
    }
    k = k - k_rc_ - (s - cutoff_) * dk_rc_;
    dk_over_s = dk_over_s - dk_rc_ * inv_s;
  }

  double s0_sq_;
  double s0_;
  double cutoff_;
  double k_low_ = 0.0, k_high_ = 0.0;  // coefficients of K in x = s0/s (see operator())
  double d_low_ = 0.0, d_high_ = 0.0;  // coefficients of K'/s
  double k_rc_ = 0.0;                  // K(rc)
  double dk_rc_ = 0.0;                 // K'(rc)
};

namespace detail {

/// The law's densities times eps, b1 b2 eps, J/m^6.
inline double density_energy(const FlatGapLaw& law) { return law.beta_1 * law.beta_2 * law.lj.epsilon; }

}  // namespace detail

/// Energy per unit area of two flat facing surfaces at gap g under the cutoff kernel, J/m^2
/// (the discrete term's continuum limit for flat plates wider than rc; 0 for g >= rc):
///   3D: U_c(g) = -2 pi b1 b2 Int_g^rc K_c(s) s ds
///              = -2 pi b1 b2 eps s0^4 { (1/12)(X^2 - Xr^2) - (1/720)(X^8 - Xr^8)
///                 - k_r (R^2 - G^2)/2 - k'_r [ (R^3 - G^3)/3 - R (R^2 - G^2)/2 ] },
///   2D: U_c(g) = -b1 b2 Int_-L^L K2_c(sqrt(x^2 + g^2)) dx,  L = sqrt(rc^2 - g^2),
///              = -b1 b2 eps s0^4 { -(7 pi/2304) X^8 2 P7(u) + (pi/12) X^2 2 u
///                 - k_r 2 Lam - k'_r [ G^2 asinh(Lam/G) - Lam R ] },
/// with G = g/s0, R = rc/s0, X = 1/G, Xr = 1/R, Lam = L/s0, u = L/rc, K(rc) = eps s0^2 k_r and
/// K'(rc) = eps s0 k'_r in 3D (eps s0^3 k_r, eps s0^2 k'_r in 2D), and
/// P7(u) = u - u^3 + 3u^5/5 - u^7/7 = Int_0^asin(u) cos^7 (from x = g tan(theta)).
/// Without cutoff (rc -> inf) both give flat_energy(law, g). g, rc in m; dim 2 or 3.
inline double flat_energy_with_cutoff(const FlatGapLaw& law, double g, double cutoff, int dim) {
  if (g >= cutoff) return 0.0;
  const double s0 = law.lj.sigma0;
  const double G = g / s0;
  const double R = cutoff / s0;
  const double X = 1.0 / G;
  const double X2 = X * X;
  const double X8 = X2 * X2 * X2 * X2;
  const LennardJones unit{1.0, 1.0};  // the kernel in units of eps and s0
  const double k_r = surface_kernel(unit, R, dim);
  const double dk_r = surface_kernel_derivative(unit, R, dim);
  const double scale = detail::density_energy(law) * s0 * s0 * s0 * s0;
  if (dim == 3) {
    constexpr double pi = std::numbers::pi;
    const double Xr = 1.0 / R;
    const double Xr2 = Xr * Xr;
    const double Xr8 = Xr2 * Xr2 * Xr2 * Xr2;
    const double integral = (X2 - Xr2) / 12.0 - (X8 - Xr8) / 720.0 - k_r * 0.5 * (R * R - G * G) -
                            dk_r * ((R * R * R - G * G * G) / 3.0 - 0.5 * R * (R * R - G * G));
    return -2.0 * pi * scale * integral;
  }
  constexpr double pi = std::numbers::pi;
  const double Lam = std::sqrt(R * R - G * G);
  const double u = Lam / R;
  const double u2 = u * u;
  const double p7 = u * (1.0 + u2 * (-1.0 + u2 * (3.0 / 5.0 - u2 / 7.0)));
  const double integral = -7.0 * pi / 2304.0 * X8 * 2.0 * p7 + pi / 12.0 * X2 * 2.0 * u - k_r * 2.0 * Lam -
                          dk_r * (G * G * std::asinh(Lam / G) - Lam * R);
  return -scale * integral;
}

/// Attractive traction (positive = attractive, as flat_traction) of the cutoff kernel, Pa:
/// T_c = dU_c/dg. 3D: T_c = 2 pi b1 b2 g K_c(g) (the integrand of U_c does not depend on g).
/// 2D: T_c = -b1 b2 g Int_-L^L K2_c'(s)/s dx
///         = -b1 b2 eps s0^3 { (7 pi/256) X^9 2 Q9(u) - (pi/4) X^3 2 Q3(u) - k'_r 2 G asinh(Lam/G) },
/// Q9(u) = u - 4u^3/3 + 6u^5/5 - 4u^7/7 + u^9/9, Q3(u) = u - u^3/3 (Int cos^9, Int cos^3).
inline double flat_traction_with_cutoff(const FlatGapLaw& law, double g, double cutoff, int dim) {
  if (g >= cutoff) return 0.0;
  constexpr double pi = std::numbers::pi;
  const double s0 = law.lj.sigma0;
  if (dim == 3) {
    return 2.0 * pi * law.beta_1 * law.beta_2 * g * cutoff_surface_kernel(law.lj, g, cutoff, 3);
  }
  const double G = g / s0;
  const double R = cutoff / s0;
  const double X = 1.0 / G;
  const double X3 = X * X * X;
  const double X9 = X3 * X3 * X3;
  const double Lam = std::sqrt(R * R - G * G);
  const double u = Lam / R;
  const double u2 = u * u;
  const double q9 = u * (1.0 + u2 * (-4.0 / 3.0 + u2 * (6.0 / 5.0 + u2 * (-4.0 / 7.0 + u2 / 9.0))));
  const double q3 = u * (1.0 - u2 / 3.0);
  const LennardJones unit{1.0, 1.0};
  const double dk_r = surface_kernel_derivative(unit, R, 2);
  const double bracket = 7.0 * pi / 256.0 * X9 * 2.0 * q9 - pi / 4.0 * X3 * 2.0 * q3 - dk_r * 2.0 * G * std::asinh(Lam / G);
  return -detail::density_energy(law) * s0 * s0 * s0 * bracket;
}

/// Zero of flat_traction_with_cutoff between 0.5 g* and the peak-traction gap 5^(-1/6) s0, m,
/// by bisection to the last bits. Throws std::invalid_argument when the cutoff is so short that
/// the traction does not change sign there (rc below about 1.5 s0).
inline double flat_equilibrium_gap_with_cutoff(const FlatGapLaw& law, double cutoff, int dim) {
  double lo = 0.5 * flat_equilibrium_gap(law);
  double hi = flat_peak_traction_gap(law);
  if (!(flat_traction_with_cutoff(law, lo, cutoff, dim) < 0.0) || !(flat_traction_with_cutoff(law, hi, cutoff, dim) > 0.0)) {
    throw std::invalid_argument("flat_equilibrium_gap_with_cutoff: no attractive well below the peak gap; raise rc");
  }
  for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (flat_traction_with_cutoff(law, mid, cutoff, dim) < 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

/// Work of adhesion of the cutoff kernel, J/m^2: -U_c at its own equilibrium gap.
inline double flat_adhesion_work_with_cutoff(const FlatGapLaw& law, double cutoff, int dim) {
  return -flat_energy_with_cutoff(law, flat_equilibrium_gap_with_cutoff(law, cutoff, dim), cutoff, dim);
}

}  // namespace cellspread
