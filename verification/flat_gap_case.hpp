#pragma once
// Shared case for the flat-gap programs (flat_gap_equilibrium,
// flat_traction_is_energy_derivative): the printed surface-surface law and the magnitude of the
// closed-form traction's two terms, the scale its errors are measured against (T changes sign
// at g*). Header-only.

#include "adhesion/lennard_jones.hpp"

#include <cmath>
#include <numbers>

namespace verification {

/// The printed set: beta = 3.3e28 /m^3 on both bodies, eps = 5e-16 J, s0 = 1 um.
inline cellspread::FlatGapLaw printed_flat_gap_law() { return {3.3e28, 3.3e28, {5.0e-16, 1.0e-6}}; }

/// (4 pi / 3) b1 b2 eps, J/m^6: the factor of the closed forms of T and U.
inline double flat_gap_prefactor(const cellspread::FlatGapLaw& law) {
  return 4.0 * std::numbers::pi / 3.0 * law.beta_1 * law.beta_2 * law.lj.epsilon;
}

/// Magnitude of the two terms of the closed-form traction
/// T(g) = (4 pi/3) b1 b2 eps [s0^6/(4 g^3) - s0^12/(60 g^9)], Pa.
inline double flat_traction_scale(const cellspread::FlatGapLaw& law, double g) {
  const double x = law.lj.sigma0 / g;
  return flat_gap_prefactor(law) * std::pow(law.lj.sigma0, 3.0) * (std::pow(x, 3.0) / 4.0 + std::pow(x, 9.0) / 60.0);
}

}  // namespace verification
