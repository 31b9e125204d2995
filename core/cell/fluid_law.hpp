#pragma once
// The isotropic part of the cell's Cauchy stress (Fan & Li, Sec. 2.3.1, Eq. 25, first two
// terms): a compressible Newtonian fluid
//   sigma = kappa ln(J) 1 + 2 mu d,   d = sym(l), l = dF/dt F^-1 (Eq. 27).
// The nematic terms of Eq. 25 live with the director field, not here. Pure functions on
// fixed-size Eigen tensors, dim = 3 or dim = 2 (plane strain: in-plane 2x2 block, d_33 = 0,
// J the area ratio). SI units: Pa, Pa s, 1/s; energy densities in J per REFERENCE m^3,
// dissipation rate densities in W per CURRENT m^3.

#include <Eigen/Core>

#include <cmath>

namespace cellspread {

/// Material constants of the cell fluid (Eq. 25).
struct CellFluid {
  double bulk_modulus;  ///< kappa, Pa (Eq. 25, kappa ln J)
  double viscosity;     ///< mu, Pa s (Eq. 25, 2 mu d)
};

/// Eq. 25, first two terms: sigma = kappa ln(J) 1 + 2 mu d, Pa. J = det F > 0 (volume ratio,
/// dimensionless), rate_of_deformation d = sym(l) in 1/s (Eq. 27).
template <int dim>
Eigen::Matrix<double, dim, dim> cell_fluid_cauchy(const CellFluid& fluid, double J,
                                                  const Eigen::Matrix<double, dim, dim>& rate_of_deformation) {
  Eigen::Matrix<double, dim, dim> sigma = (2.0 * fluid.viscosity) * rate_of_deformation;
  sigma.diagonal().array() += fluid.bulk_modulus * std::log(J);
  return sigma;
}

/// Stored energy of the volumetric term, J per reference m^3:
///   U(J) = kappa (J ln J - J + 1),   U(1) = 0, U >= 0, convex for J > 0.
/// Its derivative dU/dJ = kappa ln J is the mean Cauchy stress of Eq. 25 (force per CURRENT
/// area): for U(J) per reference volume, sigma = (1/J) (dU/dF) F^T = (1/J) U'(J) J F^-T F^T
/// = U'(J) 1, so U is the potential of exactly the kappa ln(J) 1 term.
/// Evaluated with t = J - 1 as (log1p(t) - t) + t log1p(t): the fluid keeps |t| near 1e-4, where
/// J ln J - J + 1 written directly cancels to round-off (U ~ t^2 / 2 against terms of order 1).
inline double volumetric_energy_density(double bulk_modulus, double J) {
  const double t = J - 1.0;
  const double log_j = std::log1p(t);
  return bulk_modulus * ((log_j - t) + t * log_j);
}

/// Viscous dissipation rate density of the 2 mu d term, W per current m^3:
///   D = sigma_visc : d = 2 mu d : d >= 0.
template <int dim>
double viscous_dissipation_density(double viscosity,
                                   const Eigen::Matrix<double, dim, dim>& rate_of_deformation) {
  return 2.0 * viscosity * rate_of_deformation.squaredNorm();
}

/// Acoustic speed of the volumetric term at J = 1, sqrt(kappa / rho), m/s (density in kg/m^3).
inline double cell_fluid_sound_speed(const CellFluid& fluid, double density) {
  return std::sqrt(fluid.bulk_modulus / density);
}

}  // namespace cellspread
