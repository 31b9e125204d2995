// Verification: equilibrium gap of two parallel flat surfaces under the surface-surface law
// of Eq. 9-11, and the balance of the forces of Eq. 9 and Eq. 12.
//
// 1. The attractive traction is evaluated by GSL quadrature of its definition,
//      T(g) = -2 pi b1 b2 g Int_g^inf s psi(s) ds     (positive = attractive),
//    with psi from Eq. 11; its zero, found by Brent's bracketing method, must equal
//    g* = 15^(-1/6) s0 to 1e-8.
// 2. The closed form T(g) = (4 pi/3) b1 b2 eps [s0^6/(4 g^3) - s0^12/(60 g^9)] must equal the
//    quadrature at several gaps (relative to the magnitude of its two terms, since T changes
//    sign at g*).
// 3. The Eq. 9 force on an element da1 of surface 1 from a disk of surface 2 of radius
//    R = 1000 s0 around its foot point, and the Eq. 12 force on the facing element da2 from the
//    disk of surface 1 around its foot point, computed by 2D quadrature in polar coordinates,
//    must sum to zero within round-off; their normal part must equal the exact finite-disk
//    value -2 pi b1 b2 g [I(g) - I(sqrt(R^2 + g^2))], I(a) = Int_a^inf s psi(s) ds.

#include "adhesion/lennard_jones.hpp"
#include "check.hpp"
#include "flat_gap_case.hpp"
#include "gsl_quadrature.hpp"

#include <Eigen/Core>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_roots.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace {

using verification::gsl_trampoline;
using verification::integrate_interval;
using verification::integrate_to_infinity;
using verification::Quadrature;
using verification::Quadratures;
using verification::Solver;

constexpr double pi = std::numbers::pi;

using verification::flat_traction_scale;

// I(a) = Int_a^inf s psi(s) ds = (2/3) eps [ s0^12/(60 a^10) - s0^6/(4 a^4) ], J m^2.
double s_psi_tail(const cellspread::LennardJones& lj, double a) {
  const double x = lj.sigma0 / a;
  const double s0_2 = lj.sigma0 * lj.sigma0;
  return 2.0 / 3.0 * lj.epsilon * s0_2 * (std::pow(x, 10.0) / 60.0 - std::pow(x, 4.0) / 4.0);
}

}  // namespace

int main() {
  Quadratures quadratures;  // GSL statuses are counted below instead of aborting
  verification::Checks checks("flat_gap_equilibrium (Eq. 9-12, flat surfaces)");

  const cellspread::FlatGapLaw law = verification::printed_flat_gap_law();
  const double s0 = law.lj.sigma0;

  // T(g) by quadrature, in sigma = s / s0: g Int_g^inf s psi ds = g s0^2 Int_{g/s0}^inf sigma psi.
  auto traction_by_quadrature = [&](double g) {
    auto integrand = [&](double sigma) { return sigma * cellspread::psi(law.lj, s0 * sigma); };
    const double to_traction = -2.0 * pi * law.beta_1 * law.beta_2 * g * s0 * s0;
    const double epsabs = 1e-14 * flat_traction_scale(law, g) / std::fabs(to_traction);
    const Quadrature q = integrate_to_infinity(integrand, g / s0, epsabs, 1e-13, quadratures.outer.get());
    return to_traction * quadratures.value(q);
  };

  // 1. Zero of the quadrature traction by Brent's method on [0.5 s0, 0.9 s0] (repulsive at the
  //    left end, attractive at the right), interval converged to 1e-13 relative.
  {
    auto f = [&](double g_over_s0) { return traction_by_quadrature(g_over_s0 * s0); };
    gsl_function fn{&gsl_trampoline<decltype(f)>, &f};
    Solver solver(gsl_root_fsolver_alloc(gsl_root_fsolver_brent));
    double lo = 0.5;
    double hi = 0.9;
    gsl_root_fsolver_set(solver.get(), &fn, lo, hi);
    int status = GSL_CONTINUE;
    int iterations = 0;
    for (; status == GSL_CONTINUE && iterations < 200; ++iterations) {
      if (gsl_root_fsolver_iterate(solver.get()) != GSL_SUCCESS) break;
      lo = gsl_root_fsolver_x_lower(solver.get());
      hi = gsl_root_fsolver_x_upper(solver.get());
      status = gsl_root_test_interval(lo, hi, 0.0, 1e-13);
    }
    const double root = gsl_root_fsolver_root(solver.get()) * s0;
    std::printf("brent: %d iterations, bracket [%.15f, %.15f] s0\n", iterations, lo, hi);
    checks.absolute("brent converged (0 = yes)", status == GSL_SUCCESS ? 0.0 : 1.0, 0.0, 0.0,
                    "bracket must shrink to 1e-13 relative");
    checks.relative("zero of quadrature T vs 15^(-1/6) s0", root,
                    cellspread::flat_equilibrium_gap(law), 1e-8,
                    "quadrature T accurate to ~1e-14 of its terms; root to 1e-13");
    checks.relative("closed-form T at 15^(-1/6) s0 (zero)",
                    cellspread::flat_traction(law, cellspread::flat_equilibrium_gap(law)), 0.0,
                    1e-14, "cancellation of two O(1) terms in double precision",
                    flat_traction_scale(law, cellspread::flat_equilibrium_gap(law)));
  }

  // 2. Closed form against quadrature at several gaps.
  for (const double g_over_s0 : {0.45, 0.55, 0.6, 0.637, 0.7, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0}) {
    const double g = g_over_s0 * s0;
    char what[64];
    std::snprintf(what, sizeof what, "T closed vs quadrature, g = %.3f s0", g_over_s0);
    checks.relative(what, cellspread::flat_traction(law, g), traction_by_quadrature(g), 1e-10,
                    "relative to |terms| of T (T changes sign at g*)", flat_traction_scale(law, g));
  }

  // 3. Eq. 9 and Eq. 12 integrated over a disk of radius R in polar coordinates (rho, theta).
  //    Body 1 lies below z = 0 (n1 = +e_z), body 2 above z = g (n2 = -e_z).
  const Eigen::Vector3d n1(0.0, 0.0, 1.0);
  const Eigen::Vector3d n2(0.0, 0.0, -1.0);
  const double radius = 1000.0 * s0;
  for (const double g_over_s0 : {0.55, std::pow(15.0, -1.0 / 6.0), 1.0, 2.0}) {
    const double g = g_over_s0 * s0;
    // The integral over [0, R] is done in u = rho / g, split at u = 20: the integrand is
    // concentrated within a few g of the foot point and decays as rho^-5 beyond.
    auto patch_force = [&](bool on_surface_1) {
      Eigen::Vector3d total = Eigen::Vector3d::Zero();
      for (int component = 0; component < 3; ++component) {
        auto radial = [&](double u) {
          const double rho = u * g;
          auto angular = [&](double theta) {
            const Eigen::Vector3d in_plane(rho * std::cos(theta), rho * std::sin(theta), 0.0);
            Eigen::Vector3d f;
            if (on_surface_1) {
              // da1 at the origin, da2 at (in_plane, g): s12 = s2 - s1.
              const Eigen::Vector3d s12 = in_plane + Eigen::Vector3d(0.0, 0.0, g);
              f = cellspread::surface_force_on_1<3>(n1, n2, s12, law.beta_1, law.beta_2, law.lj);
            } else {
              // da2 at (0, 0, g), da1 at in_plane on z = 0: s12 = s2 - s1.
              const Eigen::Vector3d s12 = Eigen::Vector3d(0.0, 0.0, g) - in_plane;
              f = cellspread::surface_force_on_2<3>(n1, n2, s12, law.beta_1, law.beta_2, law.lj);
            }
            return f(component) * rho;
          };
          // Magnitude of the angular integral: 2 pi rho b1 b2 g times |terms| of psi(s).
          const double x6 = std::pow(law.lj.sigma0 / std::hypot(rho, g), 6.0);
          const double angular_scale = 2.0 * pi * rho * law.beta_1 * law.beta_2 * g * 2.0 / 3.0 *
                                       law.lj.epsilon * (x6 * x6 / 6.0 + x6);
          const Quadrature q =
              integrate_interval(angular, 0.0, 2.0 * pi, 1e-14 * angular_scale, 1e-13, quadratures.inner.get());
          return quadratures.value(q) * g;  // d rho = g du
        };
        const double scale = flat_traction_scale(law, g);
        double sum = 0.0;
        for (const auto& [a, b] : {std::pair{0.0, 20.0}, std::pair{20.0, radius / g}}) {
          const Quadrature q = integrate_interval(radial, a, b, 1e-14 * scale, 1e-12, quadratures.outer.get());
          sum += quadratures.value(q);
        }
        total(component) = sum;
      }
      return total;
    };
    const Eigen::Vector3d f1 = patch_force(true);
    const Eigen::Vector3d f2 = patch_force(false);
    const double scale = flat_traction_scale(law, g);
    const double finite_disk = -2.0 * pi * law.beta_1 * law.beta_2 * g *
                               (s_psi_tail(law.lj, g) - s_psi_tail(law.lj, std::hypot(radius, g)));
    char what[80];
    std::snprintf(what, sizeof what, "|F1 + F2| (Eq. 9 + Eq. 12), g = %.3f s0", g_over_s0);
    checks.relative(what, (f1 + f2).norm(), 0.0, 1e-12,
                    "pointwise opposite for n2 = -n1: round-off only", scale);
    std::snprintf(what, sizeof what, "|F1 tangential|, g = %.3f s0", g_over_s0);
    checks.relative(what, f1.head<2>().norm(), 0.0, 1e-11,
                    "cos/sin over a full period: quadrature round-off", scale);
    std::snprintf(what, sizeof what, "F1.e_z vs finite-disk T, g = %.3f s0", g_over_s0);
    checks.relative(what, f1(2), finite_disk, 1e-10, "relative to |terms| of T", scale);
    std::snprintf(what, sizeof what, "finite disk R=1000 s0 vs infinite T, g = %.3f s0", g_over_s0);
    checks.relative(what, finite_disk, cellspread::flat_traction(law, g), 1e-9,
                    "truncated tail ~ (g/R)^4 <= 1.6e-11 at g = 2 s0", scale);
  }

  checks.absolute("GSL calls that did not converge", quadratures.failed, 0.0, 0.0,
                  "every quadrature must meet its requested accuracy");
  return checks.exit_code();
}
