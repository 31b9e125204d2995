#pragma once
// The adhesion law the adhesion tests share: beta = 1e18 /m^3 on both bodies and eps chosen so
// that the work of adhesion w = (pi/8) 15^(1/3) b1 b2 eps s0^4 is 0.01 J/m^2 (Eq. 9-11).

#include "adhesion/lennard_jones.hpp"

#include <cmath>
#include <numbers>

namespace cellspread::fixtures {

inline FlatGapLaw adhesion_test_law(double sigma0) {
  const double b = 1.0e18;
  const double eps = 0.01 / (std::numbers::pi / 8.0 * std::cbrt(15.0) * b * b * std::pow(sigma0, 4.0));
  return {b, b, {eps, sigma0}};
}

}  // namespace cellspread::fixtures
