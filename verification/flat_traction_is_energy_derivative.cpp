// Verification: the flat-gap traction is the derivative of the flat-gap energy, T = dU/dg
// (positive T = attractive), and the closed-form U(g) is the body-body energy of Eq. 7 for two
// half-spaces, U(g) = b1 b2 Int_g^inf (D - g) Phi(D) dD, Phi(D) = 2 pi Int_D^inf phi(r) r dr.
//
// 1. Central differences (U(g + h) - U(g - h)) / (2h) at 40 gaps from 0.6 s0 to 5 s0, against
//    the closed-form T, relative to the magnitude of T's two terms (T changes sign at g*).
//    Step h = 2e-6 g, from the balance of the two errors, with a = h/g:
//      truncation h^2 U'''/6 relative to T: for the g^-8 term of U it is 90/6 a^2 = 15 a^2,
//      for the g^-2 term 2 a^2, so at most 15 a^2;
//      round-off: each U carries ~2 eps_mach of its terms' magnitude, which is up to g/2 times
//      T's (g^-2 term), so the quotient carries ~ eps_mach / a of T's scale.
//    15 a^2 = eps_mach / a balances at a = (eps_mach / 30)^(1/3) = 1.9e-6; at a = 2e-6 the sum
//    is about 6e-11 + 1.1e-10 ~ 2e-10. Tolerance 1e-9 leaves a factor of five.
// 2. Closed-form U against nested GSL quadrature (QAGIU for Phi inside QAGIU over D) at the
//    same gaps, relative 1e-8 of the magnitude of U's two terms (U vanishes at 60^(-1/6) s0,
//    just below the range). Phi(D) closed form is checked against its quadrature on the way.

#include "adhesion/lennard_jones.hpp"
#include "check.hpp"
#include "flat_gap_case.hpp"
#include "gsl_quadrature.hpp"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace {

using verification::flat_gap_prefactor;
using verification::flat_traction_scale;
using verification::integrate_to_infinity;
using verification::Quadrature;
using verification::Quadratures;

constexpr double pi = std::numbers::pi;

// Magnitude of the two terms of U (J/m^2); those of T: flat_traction_scale (flat_gap_case.hpp).
double energy_scale(const cellspread::FlatGapLaw& law, double g) {
  const double x = law.lj.sigma0 / g;
  return flat_gap_prefactor(law) * std::pow(law.lj.sigma0, 4.0) *
         (std::pow(x, 8.0) / 480.0 + std::pow(x, 2.0) / 8.0);
}

// Phi(D) = 2 pi Int_D^inf phi(r) r dr = 2 pi eps [ s0^12/(10 D^10) - s0^6/(2 D^4) ], J m^2,
// and the magnitude of its two terms.
double phi_plane(const cellspread::LennardJones& lj, double d) {
  const double x = lj.sigma0 / d;
  return 2.0 * pi * lj.epsilon * lj.sigma0 * lj.sigma0 *
         (std::pow(x, 10.0) / 10.0 - std::pow(x, 4.0) / 2.0);
}
double phi_plane_scale(const cellspread::LennardJones& lj, double d) {
  const double x = lj.sigma0 / d;
  return 2.0 * pi * lj.epsilon * lj.sigma0 * lj.sigma0 *
         (std::pow(x, 10.0) / 10.0 + std::pow(x, 4.0) / 2.0);
}

}  // namespace

int main() {
  Quadratures quadratures;  // GSL statuses are counted below instead of aborting
  verification::Checks checks("flat_traction_is_energy_derivative (T = dU/dg, U = Eq. 7)");

  const cellspread::FlatGapLaw law = verification::printed_flat_gap_law();
  const double s0 = law.lj.sigma0;

  constexpr int gaps = 40;
  const double g_min = 0.6 * s0;
  const double g_max = 5.0 * s0;
  auto gap = [&](int i) {
    return g_min * std::pow(g_max / g_min, static_cast<double>(i) / (gaps - 1));
  };

  // 1. Central differences.
  double worst_fd = 0.0;
  double worst_fd_g = 0.0;
  for (int i = 0; i < gaps; ++i) {
    const double g = gap(i);
    const double h = 2e-6 * g;
    const double fd =
        (cellspread::flat_energy(law, g + h) - cellspread::flat_energy(law, g - h)) / (2.0 * h);
    const double scale = flat_traction_scale(law, g);
    char what[64];
    std::snprintf(what, sizeof what, "dU/dg (FD) vs T, g = %.4f s0", g / s0);
    checks.relative(what, fd, cellspread::flat_traction(law, g), 1e-9,
                    "h = 2e-6 g: truncation 15a^2 + round-off eps/a ~ 2e-10", scale);
    const double error = std::fabs(fd - cellspread::flat_traction(law, g)) / scale;
    if (error > worst_fd) {
      worst_fd = error;
      worst_fd_g = g;
    }
  }

  // 2. Body-body energy by nested quadrature, in units of s0: D = s0 delta, r = s0 rho,
  //    U = b1 b2 s0^2 Int_{g/s0}^inf (delta - g/s0) Phi(s0 delta) d delta,
  //    Phi(D) = 2 pi s0^2 Int_{D/s0}^inf phi(s0 rho) rho d rho.
  auto phi_plane_by_quadrature = [&](double d) {
    auto integrand = [&](double rho) { return cellspread::lj_potential(law.lj, s0 * rho) * rho; };
    const double to_phi = 2.0 * pi * s0 * s0;
    const Quadrature q = integrate_to_infinity(
        integrand, d / s0, 1e-14 * phi_plane_scale(law.lj, d) / to_phi, 1e-13, quadratures.inner.get());
    return to_phi * quadratures.value(q);
  };

  double worst_phi = 0.0;
  for (const double d_over_s0 : {0.5, 0.7, 0.7647, 1.0, 2.0, 5.0, 20.0}) {
    const double d = d_over_s0 * s0;
    char what[64];
    std::snprintf(what, sizeof what, "Phi(D) closed vs quadrature, D = %.4f s0", d_over_s0);
    checks.relative(what, phi_plane(law.lj, d), phi_plane_by_quadrature(d), 1e-10,
                    "relative to |terms| of Phi (Phi changes sign at 5^(-1/6) s0)",
                    phi_plane_scale(law.lj, d));
    worst_phi = std::fmax(worst_phi, std::fabs(phi_plane(law.lj, d) - phi_plane_by_quadrature(d)) /
                                         phi_plane_scale(law.lj, d));
  }

  double worst_u = 0.0;
  double worst_u_g = 0.0;
  for (int i = 0; i < gaps; ++i) {
    const double g = gap(i);
    auto integrand = [&](double delta) {
      return (delta - g / s0) * phi_plane_by_quadrature(s0 * delta);
    };
    const double to_energy = law.beta_1 * law.beta_2 * s0 * s0;
    const double scale = energy_scale(law, g);
    const Quadrature q =
        integrate_to_infinity(integrand, g / s0, 1e-12 * scale / to_energy, 1e-11, quadratures.outer.get());
    const double body_body = to_energy * quadratures.value(q);
    char what[64];
    std::snprintf(what, sizeof what, "U closed vs body-body quadrature, g = %.4f s0", g / s0);
    checks.relative(what, cellspread::flat_energy(law, g), body_body, 1e-8,
                    "relative to |terms| of U; nested quadrature asked for 1e-11", scale);
    const double error = std::fabs(cellspread::flat_energy(law, g) - body_body) / scale;
    if (error > worst_u) {
      worst_u = error;
      worst_u_g = g;
    }
  }

  checks.absolute("QAGIU calls that did not converge", quadratures.failed, 0.0, 0.0,
                  "every quadrature must meet its requested accuracy");
  std::printf("worst FD error %.3e (of T's terms) at g = %.4f s0\n", worst_fd, worst_fd_g / s0);
  std::printf("worst Phi error %.3e (of Phi's terms)\n", worst_phi);
  std::printf("worst U error %.3e (of U's terms) at g = %.4f s0\n", worst_u, worst_u_g / s0);
  return checks.exit_code();
}
