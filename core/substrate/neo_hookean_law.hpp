#pragma once
// The compressible neo-Hookean law of the substrate (not in the paper), with the same Lame
// constants as St. Venant-Kirchhoff: they agree to first order in the strain, and W -> infinity as
// J -> 0, so it has no compressive limit point (an option for scenes whose compression passes
// SVK's: the soft substrate I of Eq. 49 under the paper's tensions). SI units: Pa, J per
// reference m^3.

#include "substrate/svk_law.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <string_view>

namespace cellspread {

/// Compressible neo-Hookean energy density (not in the paper):
///   W(F) = mu/2 (tr(F^T F) - dim) - mu ln J + lambda/2 (ln J)^2,  J = det F > 0,
/// J per reference m^3. In plane strain F is the in-plane 2x2 block with F_33 = 1, which the
/// same formula covers (tr C = tr C_2x2 + 1, so tr C - 3 = tr C_2x2 - 2). Its linearisation is
/// Eq. 30's, lambda/2 (tr eps)^2 + mu eps : eps. NaN for J <= 0 (an inverted point: the
/// integrator's failure checks catch it).
/// log_j = ln(det F), taken as an argument so that a caller needing W and P forms it once.
template <int dim>
[[gnu::always_inline]] inline double neo_hookean_energy_density(const SvkMaterial& material,
                                                                const Eigen::Matrix<double, dim, dim>& F, double log_j) {
  return 0.5 * material.mu * (F.squaredNorm() - dim) - material.mu * log_j + 0.5 * material.lambda * log_j * log_j;
}
template <int dim>
[[gnu::always_inline]] inline double neo_hookean_energy_density(const SvkMaterial& material,
                                                                const Eigen::Matrix<double, dim, dim>& F) {
  return neo_hookean_energy_density<dim>(material, F, std::log(F.determinant()));
}

/// First Piola-Kirchhoff stress of the neo-Hookean law, P = dW/dF = mu (F - F^-T) + lambda ln J F^-T, Pa
/// (log_j = ln(det F) as above).
template <int dim>
[[gnu::always_inline]] inline Eigen::Matrix<double, dim, dim> neo_hookean_first_piola(
    const SvkMaterial& material, const Eigen::Matrix<double, dim, dim>& F, double log_j) {
  const Eigen::Matrix<double, dim, dim> inverse_transpose = F.inverse().transpose();
  return material.mu * F + (material.lambda * log_j - material.mu) * inverse_transpose;
}
template <int dim>
[[gnu::always_inline]] inline Eigen::Matrix<double, dim, dim> neo_hookean_first_piola(
    const SvkMaterial& material, const Eigen::Matrix<double, dim, dim>& F) {
  return neo_hookean_first_piola<dim>(material, F, std::log(F.determinant()));
}

/// The law as a row of SubstrateLawList (substrate/substrate_laws.hpp).
struct NeoHookean {
  static constexpr std::string_view name = "neo_hookean";
  static constexpr std::string_view description =
      "compressible neo-Hookean (same Lame constants, W -> infinity as J -> 0: no collapse past SVK's "
      "compressive limit point)";
  /// P (Pa) at H = F - I, and with with_energy W (J per reference m^3) into `energy`; ln J once.
  template <int dim, bool with_energy>
  [[gnu::always_inline]] static Eigen::Matrix<double, dim, dim> point(const SvkMaterial& material,
                                                                     const Eigen::Matrix<double, dim, dim>& H,
                                                                     double& energy) {
    const Eigen::Matrix<double, dim, dim> F = H + Eigen::Matrix<double, dim, dim>::Identity();
    const double log_j = std::log(F.determinant());
    if constexpr (with_energy) energy = neo_hookean_energy_density<dim>(material, F, log_j);
    return neo_hookean_first_piola<dim>(material, F, log_j);
  }
  /// The direction D of the volumetric measure's rate, d(ln J) = D : dF with D = F^-T (the lambda
  /// part is P_lambda = lambda ln J F^-T): the rows of the implicit volumetric operator,
  /// (K_lambda w)_a = lambda sum_q (D : grad_X w) D grad_X N_a w_q det J0_q (substrate_laws.hpp);
  /// the tangent's other term, -lambda ln J F^-T dF^T F^-T, is of the order of the pressure.
  template <int dim>
  static Eigen::Matrix<double, dim, dim> volumetric_rate_direction(const Eigen::Matrix<double, dim, dim>& F) {
    return F.inverse().transpose();
  }
};

}  // namespace cellspread
