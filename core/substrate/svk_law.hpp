#pragma once
// St. Venant-Kirchhoff hyperelasticity of the extracellular matrix (Fan & Li, Sec. 2.3.2,
// Eq. 30-31; Lame constants from Young's modulus and Poisson's ratio by Eq. 47-48).
// Pure functions on fixed-size Eigen tensors, dim = 3 or dim = 2 (plane strain: the in-plane
// 2x2 block with E_33 = 0, so the same formulas hold with 2x2 traces; the out-of-plane stress
// S_33 = lambda tr(E) is carried by the 1 m thickness and does no work). SI units: Pa for
// stresses and moduli, J per reference m^3 for energy densities, strains dimensionless.

#include <Eigen/Core>

#include <cmath>
#include <stdexcept>

namespace cellspread {

/// The substrate's strain energy law. The paper's is St. Venant-Kirchhoff (Eq. 30-31). Its
/// energy stays bounded as an element is crushed (W -> (lambda + 2 mu) / 8 per unit volume as
/// one stretch -> 0), so in compression its stress passes a maximum (uniaxial, laterally held:
/// at stretch 1/sqrt(3), nominal stress 0.19 (lambda + 2 mu)) and a loaded element beyond it
/// collapses. The compressible neo-Hookean law with the same lambda and mu agrees with it to
/// first order in the strain and has W -> infinity as J -> 0: an option for scenes whose
/// compression passes SVK's limit (the soft substrate I of Eq. 49 under the paper's tensions).
enum class SubstrateLaw { st_venant_kirchhoff, neo_hookean };

/// Lame constants of the substrate (Eq. 30-31) and its law.
struct SvkMaterial {
  double lambda;  ///< first Lame constant lambda, Pa (Eq. 47)
  double mu;      ///< shear modulus mu, Pa (Eq. 48)
  SubstrateLaw law = SubstrateLaw::st_venant_kirchhoff;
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

/// Compressible neo-Hookean energy density (not in the paper; see SubstrateLaw):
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

/// P-wave speed c_p = sqrt((lambda + 2 mu) / rho), m/s, at the reference state: the speed the
/// explicit critical time step of the substrate is set by (plane strain has the same c_p; the
/// neo-Hookean law has the same reference moduli, so the same c_p).
/// density rho in kg/m^3.
inline double svk_wave_speed(const SvkMaterial& material, double density) {
  return std::sqrt((material.lambda + 2.0 * material.mu) / density);
}

}  // namespace cellspread
