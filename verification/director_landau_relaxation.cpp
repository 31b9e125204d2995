// Verification: a uniform director under the Landau-Ginzburg penalty alone relaxes its length
// to 1 at the analytic rate (Eq. 26, 28, 29; core/cell/nematic_term.hpp), ball meshes
// (quad4 disk and hex8 cube-sphere), no flow, no anchoring.
//
// For a uniform h the Laplacian vanishes and, with v = 0, Eq. 26 with Eq. 29 is
//   dh/dt = -gamma r(h) = -(gamma / eps^2) (|h|^2 - 1) h,
// so h keeps its direction and u = |h|^2 obeys du/dt = -2 k u (u - 1), k = gamma / eps^2.
// With w = 1/u this is linear, dw/dt = 2 k (1 - w), hence
//   |h|(t) = [1 + (1/|h0|^2 - 1) exp(-2 k t)]^(-1/2).
// Checked at t = 1 / (2 k) (one e-folding of 1/u - 1).
//
// Parameters: the paper's gamma = 1e-4 m^2/s and eps = 1e-4 m (k = 1e4 1/s), dt = 1e-3 / k.
// The discrete K h of a uniform field is zero up to round-off; explicit diffusion would
// amplify that round-off if dt exceeded its limit l^2 / (2 d gamma), so the ball has a radius of
// 2 mm (smallest element ~0.2 mm, limit ~1e-4 s against dt = 1e-7 s): the Laplacian coupling
// stays stable and negligible, as the case demands.
//
// Tolerance: the update is forward Euler in this setting (no spin), first order. Its leading
// global error is dt E(t) with E' = f'(y) E - y''/2, E(0) = 0 for y = |h|, y' = f(y); the
// program integrates that error equation (RK4, fine steps) and allows twice its prediction
// (the factor 2 covers the O(dt^2) remainder, which at k dt = 1e-3 is ~1e-3 of the leading term).

#include "helpers/bodies.hpp"
#include "cell/nematic_term.hpp"
#include "check.hpp"
#include "mesh/generators.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

/// y' = f(y) = -k y (y^2 - 1): the length of a uniform director (Eq. 28-29, no flow).
double length_rate(double y, double k) { return -k * y * (y * y - 1.0); }
double length_rate_derivative(double y, double k) { return -k * (3.0 * y * y - 1.0); }

/// Analytic |h|(t) (file comment).
double analytic_length(double h0, double k, double t) {
  return 1.0 / std::sqrt(1.0 + (1.0 / (h0 * h0) - 1.0) * std::exp(-2.0 * k * t));
}

/// Leading forward-Euler error coefficient E(t) (global error ~ dt E(t)), by RK4 on (y, E).
double euler_error_coefficient(double h0, double k, double t_end) {
  const auto rhs = [k](double y, double e) {
    const double f = length_rate(y, k);
    const double fp = length_rate_derivative(y, k);
    return std::pair<double, double>{f, fp * e - 0.5 * fp * f};  // y'' = f'(y) f(y)
  };
  const int steps = 100000;
  const double h = t_end / steps;
  double y = h0;
  double e = 0.0;
  for (int i = 0; i < steps; ++i) {
    const auto [a1, b1] = rhs(y, e);
    const auto [a2, b2] = rhs(y + 0.5 * h * a1, e + 0.5 * h * b1);
    const auto [a3, b3] = rhs(y + 0.5 * h * a2, e + 0.5 * h * b2);
    const auto [a4, b4] = rhs(y + h * a3, e + h * b3);
    y += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    e += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
  }
  return e;
}

template <int dim>
void run_case(verification::Checks& checks, const char* element_name, double initial_length) {
  const double radius = 2.0e-3;  // m: coarse enough that explicit diffusion is stable (file comment)
  const Mesh<dim> mesh = make_ball<dim>({radius, 4, 2, 0.4, 1.0}, Vec<dim>::Zero());
  NematicParams constants;  // the paper's: eta 5e-8 N, nu1 = nu2 = 2, eps = gamma = 1e-4, xi 1e-5 Pa, lambda 1
  const double k = constants.gamma / (constants.epsilon * constants.epsilon);  // 1/s

  Vec<dim> direction = Vec<dim>::Ones();
  direction[0] = 2.0;
  direction.normalize();
  NematicTerm<dim> term(0, mesh, {}, constants,
                        std::vector<Vec<dim>>(mesh.nodes.size(), Vec<dim>(initial_length * direction)));

  SystemState<dim> state = fixtures::single_body(mesh);

  const double dt = 1.0e-3 / k;
  const double t_end = 0.5 / k;
  const int steps = static_cast<int>(std::lround(t_end / dt));
  const StepLimit diffusion = term.step_limits(state)[0];
  for (int n = 0; n < steps; ++n) term.advance(state, dt);

  double mean_length = 0.0;
  double spread = 0.0;
  double worst_direction = 0.0;
  for (const Vec<dim>& h : term.director()) mean_length += h.norm();
  mean_length /= static_cast<double>(term.director().size());
  for (const Vec<dim>& h : term.director()) {
    spread = std::max(spread, std::fabs(h.norm() - mean_length));
    worst_direction = std::max(worst_direction, (h.normalized() - direction).norm());
  }
  const double expected = analytic_length(initial_length, k, t_end);
  const double predicted_error = std::fabs(dt * euler_error_coefficient(initial_length, k, t_end));
  std::printf("%s: |h0| = %.2f, k = %.3g 1/s, dt = %.3g s (director_diffusion limit %.3g s), %d steps to t = %.3g s;"
              " predicted forward-Euler error %.3e\n",
              element_name, initial_length, k, dt, diffusion.dt, steps, t_end, predicted_error);
  const std::string tag = std::string(element_name) + " ";
  checks.absolute(tag + "|h|(1/2k) against the analytic relaxation", mean_length, expected, 2.0 * predicted_error,
                  "twice the leading forward-Euler error dt E(t) of the error equation");
  checks.absolute(tag + "node-to-node spread of |h| (stays uniform)", spread, 0.0, 1e-12,
                  "K h of a uniform field is round-off; stable diffusion keeps it there");
  checks.absolute(tag + "change of direction of h", worst_direction, 0.0, 1e-12,
                  "r(h) is parallel to h: only round-off can turn it");
}

}  // namespace

int main() {
  verification::Checks checks("director_landau_relaxation");
  run_case<2>(checks, "quad4", 1.5);
  run_case<3>(checks, "hex8", 0.5);
  return checks.exit_code();
}
