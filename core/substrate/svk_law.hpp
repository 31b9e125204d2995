#pragma once
// St. Venant-Kirchhoff hyperelasticity of the extracellular matrix (Fan & Li, Sec. 2.3.2,
// Eq. 30-31; Lame constants from Young's modulus and Poisson's ratio by Eq. 47-48).
// Pure functions on fixed-size Eigen tensors, dim = 3 or dim = 2 (plane strain: the in-plane
// 2x2 block with E_33 = 0, so the same formulas hold with 2x2 traces; the out-of-plane stress
// S_33 = lambda tr(E) is carried by the 1 m thickness and does no work). SI units: Pa for
// stresses and moduli, J per reference m^3 for energy densities, strains dimensionless.

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string_view>

namespace cellspread {

/// Lame constants of the substrate (Eq. 30-31) and its law.
struct SvkMaterial {
  double lambda;  ///< first Lame constant lambda, Pa (Eq. 47)
  double mu;      ///< shear modulus mu, Pa (Eq. 48)
  /// The strain energy law: its index in SubstrateLawList (substrate/substrate_laws.hpp);
  /// 0 is St. Venant-Kirchhoff, the paper's.
  std::size_t law = 0;
};

/// Eq. 47-48: lambda = nu E / ((1 + nu)(1 - 2 nu)), mu = E / (2 (1 + nu)). These are the
/// three-dimensional constants, which is also what plane strain needs (plane stress would
/// not). youngs_modulus E in Pa, > 0; poisson_ratio nu in (-1, 1/2). Throws
/// std::invalid_argument outside those ranges.
inline SvkMaterial svk_from_young_poisson(double youngs_modulus, double poisson_ratio) {
  if (!(youngs_modulus > 0.0)) throw std::invalid_argument("svk_from_young_poisson: E must be > 0");
  if (!(poisson_ratio > -1.0 && poisson_ratio < 0.5)) {
    throw std::invalid_argument("svk_from_young_poisson: nu must lie in (-1, 0.5)");
  }
  const double E = youngs_modulus;
  const double nu = poisson_ratio;
  return {nu * E / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))};
}

/// Green-Lagrange strain E = (F^T F - I) / 2 from the displacement gradient H = F - I,
/// written E = (H + H^T + H^T H) / 2 so small strains keep their digits.
template <int dim>
[[gnu::always_inline]] inline Eigen::Matrix<double, dim, dim> green_lagrange_strain(const Eigen::Matrix<double, dim, dim>& H) {
  return 0.5 * (H + H.transpose() + H.transpose() * H);
}

/// Eq. 31: second Piola-Kirchhoff stress S = dW/dE = lambda tr(E) I + 2 mu E, Pa.
template <int dim>
[[gnu::always_inline]] inline Eigen::Matrix<double, dim, dim> second_piola_kirchhoff(const SvkMaterial& material,
                                                       const Eigen::Matrix<double, dim, dim>& E) {
  Eigen::Matrix<double, dim, dim> S = (2.0 * material.mu) * E;
  S.diagonal().array() += material.lambda * E.trace();
  return S;
}

/// Eq. 30: W(E) = lambda/2 (tr E)^2 + mu tr(E^2), J per reference m^3 (per m^2 and metre of
/// depth in 2D). tr(E^2) = E : E since E is symmetric.
template <int dim>
[[gnu::always_inline]] inline double svk_energy_density(const SvkMaterial& material, const Eigen::Matrix<double, dim, dim>& E) {
  const double trace = E.trace();
  return 0.5 * material.lambda * trace * trace + material.mu * (E * E).trace();
}

/// P-wave speed c_p = sqrt((lambda + 2 mu) / rho), m/s, at the reference state: the speed the
/// explicit critical time step of the substrate is set by (plane strain has the same c_p; the
/// neo-Hookean law has the same reference moduli, so the same c_p).
/// density rho in kg/m^3.
inline double svk_wave_speed(const SvkMaterial& material, double density) {
  return std::sqrt((material.lambda + 2.0 * material.mu) / density);
}

/// The paper's law as a row of SubstrateLawList (substrate/substrate_laws.hpp). Its energy
/// stays bounded as an element is crushed (W -> (lambda + 2 mu) / 8 per unit volume as one
/// stretch -> 0), so in compression its stress passes a maximum (uniaxial, laterally held: at
/// stretch 1/sqrt(3), nominal stress 0.19 (lambda + 2 mu)) and a loaded element beyond it
/// collapses. The kernel runs it four elements at a time (SvkKernel's batched pass); `point` is
/// its one-point form.
struct StVenantKirchhoff {
  static constexpr std::string_view name = "st_venant_kirchhoff";
  static constexpr std::string_view description = "St. Venant-Kirchhoff (Eq. 30-31, the paper's)";
  /// First Piola-Kirchhoff stress P = F S (Pa) at displacement gradient H = F - I, and with
  /// with_energy the energy density W (J per reference m^3) into `energy`.
  template <int dim, bool with_energy>
  [[gnu::always_inline]] static Eigen::Matrix<double, dim, dim> point(const SvkMaterial& material,
                                                                     const Eigen::Matrix<double, dim, dim>& H,
                                                                     double& energy) {
    const Eigen::Matrix<double, dim, dim> E = green_lagrange_strain<dim>(H);
    if constexpr (with_energy) energy = svk_energy_density<dim>(material, E);
    const Eigen::Matrix<double, dim, dim> S = second_piola_kirchhoff<dim>(material, E);
    return S + H * S;  // F S with F = I + H
  }
  /// The direction D of the volumetric measure's rate, d(tr E) = D : dF with D = F (the lambda
  /// part of Eq. 31 is P_lambda = lambda tr(E) F): the rows of the implicit volumetric operator,
  /// (K_lambda w)_a = lambda sum_q (D : grad_X w) D grad_X N_a w_q det J0_q (substrate_laws.hpp).
  template <int dim>
  static Eigen::Matrix<double, dim, dim> volumetric_rate_direction(const Eigen::Matrix<double, dim, dim>& F) {
    return F;
  }
};

}  // namespace cellspread
