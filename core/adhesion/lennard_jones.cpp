#include "adhesion/lennard_jones.hpp"

#include <cmath>
#include <numbers>

namespace cellspread {

namespace {

constexpr double pi = std::numbers::pi;

// (s0 / r)^6, the building block of every Lennard-Jones term below (dimensionless).
double ratio6(double sigma0, double r) {
  const double x = sigma0 / r;
  const double x2 = x * x;
  return x2 * x2 * x2;
}

// (4 pi / 3) b1 b2 eps, J/m^6: the common prefactor of the flat-gap law. Each flat-gap
// quantity is written as this prefactor times a power of s0 times a polynomial in x = s0/g,
// which keeps the arithmetic far from under- and overflow whatever length unit s0 is.
double flat_prefactor(const FlatGapLaw& law) {
  return 4.0 * pi / 3.0 * law.beta_1 * law.beta_2 * law.lj.epsilon;
}

}  // namespace

double lj_potential(const LennardJones& lj, double r) {
  const double x6 = ratio6(lj.sigma0, r);
  return lj.epsilon * x6 * x6 - 2.0 * lj.epsilon * x6;
}

double psi(const LennardJones& lj, double s) {
  const double x6 = ratio6(lj.sigma0, s);
  return 2.0 / 3.0 * lj.epsilon * (x6 * x6 / 6.0 - x6);
}

double dpsi_ds(const LennardJones& lj, double s) {
  const double x6 = ratio6(lj.sigma0, s);
  return 4.0 / 3.0 * lj.epsilon / s * (3.0 * x6 - x6 * x6);
}

double flat_traction(const FlatGapLaw& law, double g) {
  // s0^6/(4 g^3) - s0^12/(60 g^9) = s0^3 [ x^3/4 - x^9/60 ]
  const double s0 = law.lj.sigma0;
  const double x = s0 / g;
  const double x3 = x * x * x;
  return flat_prefactor(law) * s0 * s0 * s0 * (x3 / 4.0 - x3 * x3 * x3 / 60.0);
}

double flat_energy(const FlatGapLaw& law, double g) {
  // s0^12/(480 g^8) - s0^6/(8 g^2) = s0^4 [ x^8/480 - x^2/8 ]
  const double s0 = law.lj.sigma0;
  const double x = s0 / g;
  const double x2 = x * x;
  const double x8 = x2 * x2 * x2 * x2;
  return flat_prefactor(law) * s0 * s0 * s0 * s0 * (x8 / 480.0 - x2 / 8.0);
}

double flat_stiffness(const FlatGapLaw& law, double g) {
  // 3 s0^12/(20 g^10) - 3 s0^6/(4 g^4) = s0^2 [ 3 x^10/20 - 3 x^4/4 ]
  const double s0 = law.lj.sigma0;
  const double x = s0 / g;
  const double x2 = x * x;
  const double x4 = x2 * x2;
  return flat_prefactor(law) * s0 * s0 * (3.0 * x4 * x4 * x2 / 20.0 - 3.0 * x4 / 4.0);
}

double flat_equilibrium_gap(const FlatGapLaw& law) {
  return std::pow(15.0, -1.0 / 6.0) * law.lj.sigma0;
}

double flat_adhesion_work(const FlatGapLaw& law) {
  const double s0 = law.lj.sigma0;
  return pi / 8.0 * std::cbrt(15.0) * law.beta_1 * law.beta_2 * law.lj.epsilon * s0 * s0 * s0 *
         s0;
}

double flat_peak_traction_gap(const FlatGapLaw& law) {
  return std::pow(5.0, -1.0 / 6.0) * law.lj.sigma0;
}

double flat_peak_traction(const FlatGapLaw& law) {
  const double s0 = law.lj.sigma0;
  return 2.0 * pi / 9.0 * std::sqrt(5.0) * law.beta_1 * law.beta_2 * law.lj.epsilon * s0 * s0 *
         s0;
}

double flat_stiffness_at_equilibrium(const FlatGapLaw& law) {
  const double s0 = law.lj.sigma0;
  return 2.0 * pi * std::pow(15.0, 2.0 / 3.0) * law.beta_1 * law.beta_2 * law.lj.epsilon * s0 *
         s0;
}

}  // namespace cellspread
