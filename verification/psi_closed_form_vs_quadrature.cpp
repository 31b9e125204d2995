// Verification: the closed form psi(s) of Eq. 11 against GSL adaptive quadrature of its
// definition, Eq. 10, psi(s) = s^-3 Int_s^inf phi(r) r^2 dr with phi the Lennard-Jones
// potential of Eq. 6, at 200 log-spaced s from 0.5 s0 to 20 s0.
//
// psi changes sign at s = 6^(-1/6) s0, so the error is measured relative to the magnitude of
// the two terms of Eq. 11, |(2/3) eps (1/6)(s0/s)^12| + |(2/3) eps (s0/s)^6|, not to |psi|.
// The quadrature is asked for 1e-13 of that scale; 1e-10 leaves a thousandfold margin for
// the round-off of the closed form and of the quadrature's sum.

#include "adhesion/lennard_jones.hpp"
#include "check.hpp"
#include "gsl_quadrature.hpp"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace {

using verification::integrate_to_infinity;
using verification::Quadrature;
using verification::Workspace;

}  // namespace

int main() {
  gsl_set_error_handler_off();  // statuses are checked below instead of aborting
  verification::Checks checks("psi_closed_form_vs_quadrature (Eq. 10 vs Eq. 11)");

  const cellspread::LennardJones lj{5.0e-16, 1.0e-6};  // printed set: eps = 5e-16 J, s0 = 1 um
  const double eps = lj.epsilon;
  const double s0 = lj.sigma0;
  Workspace workspace(gsl_integration_workspace_alloc(2000));

  constexpr int points = 200;
  const double s_min = 0.5 * s0;
  const double s_max = 20.0 * s0;
  double worst = 0.0;
  double worst_s = 0.0;
  int failed_quadratures = 0;

  for (int i = 0; i < points; ++i) {
    const double s = s_min * std::pow(s_max / s_min, static_cast<double>(i) / (points - 1));
    const double x6 = std::pow(s0 / s, 6.0);
    const double scale = std::fabs(2.0 / 3.0 * eps * x6 * x6 / 6.0) +
                         std::fabs(2.0 / 3.0 * eps * x6);  // J, magnitude of Eq. 11's terms

    // In rho = r / s0: psi(s) = (s0/s)^3 Int_{s/s0}^inf phi(s0 rho) rho^2 drho, which keeps the
    // QAGIU map x = a + (1 - t)/t on the scale of the potential's range.
    auto integrand = [&](double rho) { return cellspread::lj_potential(lj, s0 * rho) * rho * rho; };
    const double to_psi = std::pow(s0 / s, 3.0);
    const Quadrature q =
        integrate_to_infinity(integrand, s / s0, 1e-13 * scale / to_psi, 1e-13, workspace.get());
    if (q.status != GSL_SUCCESS) ++failed_quadratures;

    const double quadrature = to_psi * q.value;
    const double closed = cellspread::psi(lj, s);
    char what[64];
    std::snprintf(what, sizeof what, "psi(s = %.4f s0)", s / s0);
    checks.relative(what, closed, quadrature, 1e-10,
                    "relative to |terms| of Eq. 11 (psi changes sign at 6^(-1/6) s0)", scale);
    const double error = std::fabs(closed - quadrature) / scale;
    if (error > worst) {
      worst = error;
      worst_s = s;
    }
  }

  checks.absolute("QAGIU calls that did not converge", failed_quadratures, 0.0, 0.0,
                  "every quadrature must meet its requested accuracy");
  std::printf("worst psi error %.3e (relative to the terms' magnitude) at s = %.6f s0\n", worst,
              worst_s / s0);
  return checks.exit_code();
}
