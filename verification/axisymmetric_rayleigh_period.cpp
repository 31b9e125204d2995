// Verification: the l = 2 shape oscillation of a free axisymmetric drop (Rayleigh 1879):
//   omega_l^2 = l (l - 1) (l + 2) gamma / (rho R^3),   l = 2:  omega^2 = 8 gamma / (rho R^3),
// on the scene the run builds from studies/free_drop2d.toml with mesh.geometry = "axisymmetric"
// (cell/axisymmetric_fluid_term.hpp, the revolved tension gamma_cm, axis nodes held radially),
// stepped here by the run's integrator (explicit leapfrog: the acoustic limit binds).
//
// The drop starts at rest as the prolate spheroid of aspect ratio 1.04 (cell.initial_aspect_ratio,
// a^2 c = r^3: the sphere's volume kept), 2.6 percent of R in P2, and oscillates between prolate
// and oblate; a second run starts from 1.02. Expected: omega from the drop's mass M, rho R^3 =
// 3 M / (4 pi) whatever the compression (R from the revolved volume, rho = M / V).
// Measured: the mass quadrupole Q(t) = sum_a m_a ((z_a - z_cm)^2 - r_a^2 / 2) (a ring's mean x^2
// is r^2 / 2), sampled every 5 steps over three periods, fitted by least squares (Gauss-Newton
// from its zero crossings) with a damped cosine on a slow quadratic baseline,
//   Q = c0 + c1 t + c2 t^2 + exp(-beta t) (a cos(omega_d t) + b sin(omega_d t)).
// Why Q and the baseline: Q is linear in the l = 2 amplitude alone (the other shapes are
// orthogonal to it, the breathing mode scales it at second order) and averages every node. The
// poles' distance, the drop's vertical extent, is disturbed by the poles' own ringing: the
// frustum tension's force on an axis node falls a quarter short of the Laplace pressure's on a
// sphere (its discrete curvature is 3 / (2 R)), so at rest the poles stand out by O(h^2) (1
// percent of R on core 10, 0.3 percent on core 20) and the sphere they start on rings about
// that; the extent's fit leaves 4.6 percent of its amplitude on core 10 (omega -8.7e-3 off) and
// 1.1 percent on core 20 (-1.7e-3, as Q; asserted there). The baseline takes up the slow creep of
// the surface nodes towards the discrete equilibrium (-25 percent of the amplitude over the fit
// on core 10, -4 percent on core 20); without it the fit's rms was 7 to 14 percent of the
// amplitude on core 10 (1 to 2 on core 20) and omega there moved by up to 5.6e-3.
//
// The settings and the corrections they leave, each against the 1 percent asked:
// - viscosity mu = 1e-4 Pa s (the study's 1e-2 gives Ohnesorge 0.52): Oh = mu / sqrt(rho gamma r)
//   = 5.2e-3. Lamb's decay rate (l - 1)(2 l + 1) nu / R^2 = 5 nu / R^2 = 2.0e4 1/s is 0.93
//   percent of omega; the damped mode's frequency is omega_d = sqrt(omega^2 - beta^2) to
//   higher order in nu, a shift of beta^2 / (2 omega^2) = 4e-5. The fit measures beta and omega_d;
//   omega = sqrt(omega_d^2 + beta^2) is compared (the correction, +3e-5 to +4e-5, is printed).
//   The measured beta: -7 and -8 percent of Lamb's on core 20 (asserted within 15 percent: Lamb's
//   rate has relative corrections of order (nu / (omega R^2))^(1/2) = 0.04), -20 and -34 percent
//   on core 10.
// - bulk modulus kappa = 2e7 Pa: the breathing mode (pi c / R for a sphere with a free surface,
//   c = sqrt(kappa / rho) = 141 m/s) is 41x above the l = 2 frequency, and compressibility lowers
//   omega^2 by x^2 / (l (2 l + 3)) = x^2 / 14 (the interior's Helmholtz field: R j_2'(kR) /
//   j_2(kR) = 2 - x^2 / 7), x = omega R / c = 0.076: -2.1e-4 in omega, not corrected. The paper's
//   2.2e8 Pa would shorten the acoustic step 3.3-fold for nothing.
// - amplitude: 2.6 and 1.3 percent of R; their difference, the O(eps^2) shift, is -2.2e-4 on core
//   20 (+2.6e-4 on core 10, within that mesh's fit noise).
// - the mesh: cell core 10 / shell 5 (the study's: 20 segments on the half meridian) and 20 / 10.
//   omega / Rayleigh - 1 = -4.7e-3 and -5.0e-3 on core 10, -1.7e-3 and -1.5e-3 on core 20; the
//   chord surface's O(h^2) error extrapolated away (4 e_20 - e_10) / 3 leaves -3.2e-4, against
//   compressibility's -2.1e-4; the error beyond the latter has observed order 1.90 (printed).
// Cost: 0.6 s per run on core 10 and 4 s on core 20 on one core (printed); 8 s in all.

#include "cell/axisymmetric_fluid_term.hpp"
#include "check.hpp"
#include "params/study.hpp"
#include "scene/scene.hpp"

#include <Eigen/Dense>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;

struct DampedCosine {
  double offset = 0.0;      ///< the baseline's mean over the fit, signal's unit
  double drift = 0.0;       ///< the baseline's change over the fit, signal's unit
  double a = 0.0, b = 0.0;  ///< signal's unit
  double beta = 0.0;        ///< decay rate, 1/s
  double omega = 0.0;       ///< omega_d, rad/s
  double rms = 0.0;         ///< residual, signal's unit
  int iterations = 0;
};

/// Least squares through (t, signal) of a slow quadratic baseline plus a damped cosine,
///   s(t) = c0 + c1 tau + c2 tau^2 + exp(-beta t) (a cos(omega t) + b sin(omega t)),   tau = t / t_last,
/// by Gauss-Newton from omega0 (the zero crossings) and beta = 0.
DampedCosine fit_damped_cosine(const std::vector<double>& t, const std::vector<double>& signal, double omega0) {
  constexpr int kBaseline = 3;             // c0, c1, c2
  constexpr int kUnknowns = kBaseline + 4;  // then a, b, beta / omega0, omega / omega0
  const Eigen::Index n = static_cast<Eigen::Index>(t.size());
  const double t_last = t.back();
  // The signal about its mean in units of its rms (and beta, omega in units of omega0):
  // columns of comparable size, whatever the signal's unit.
  double mean = 0.0, scale = 0.0;
  for (const double v : signal) mean += v;
  mean /= static_cast<double>(n);
  for (const double v : signal) scale += (v - mean) * (v - mean);
  scale = std::sqrt(scale / static_cast<double>(n));
  Eigen::VectorXd q = Eigen::VectorXd::Zero(kUnknowns);
  q[kBaseline + 3] = omega0;
  Eigen::VectorXd residual(n);
  Eigen::MatrixXd jacobian(n, kUnknowns);
  const auto evaluate = [&](const Eigen::VectorXd& p) {
    for (Eigen::Index i = 0; i < n; ++i) {
      const double ti = t[static_cast<std::size_t>(i)], tau = ti / t_last;
      const double a = p[kBaseline], b = p[kBaseline + 1], beta = p[kBaseline + 2], omega = p[kBaseline + 3];
      const double decay = std::exp(-beta * ti), c = std::cos(omega * ti), s = std::sin(omega * ti);
      const double wave = decay * (a * c + b * s);
      residual[i] = (signal[static_cast<std::size_t>(i)] - mean) / scale - (p[0] + p[1] * tau + p[2] * tau * tau + wave);
      jacobian(i, 0) = 1.0;
      jacobian(i, 1) = tau;
      jacobian(i, 2) = tau * tau;
      jacobian(i, kBaseline) = decay * c;
      jacobian(i, kBaseline + 1) = decay * s;
      jacobian(i, kBaseline + 2) = -ti * wave * omega0;                      // d/d(beta / omega0)
      jacobian(i, kBaseline + 3) = ti * decay * (-a * s + b * c) * omega0;  // d/d(omega / omega0)
    }
  };
  // First the linear unknowns alone (baseline, a, b at beta = 0, omega = omega0).
  evaluate(q);
  q.head(kBaseline + 2) += jacobian.leftCols(kBaseline + 2).colPivHouseholderQr().solve(residual);
  DampedCosine fit;
  for (int iteration = 0; iteration < 50; ++iteration) {
    evaluate(q);
    Eigen::VectorXd step = jacobian.colPivHouseholderQr().solve(residual);
    step.tail(2) *= omega0;
    q += step;
    fit.iterations = iteration + 1;
    const double omega = q[kBaseline + 3];
    if (std::fabs(step[kBaseline + 3]) < 1e-13 * omega && std::fabs(step[kBaseline + 2]) < 1e-10 * omega) break;
  }
  evaluate(q);
  fit.offset = mean + scale * (q[0] + q[1] / 2.0 + q[2] / 3.0);
  fit.drift = scale * (q[1] + q[2]);
  fit.a = scale * q[kBaseline];
  fit.b = scale * q[kBaseline + 1];
  fit.beta = q[kBaseline + 2];
  fit.omega = q[kBaseline + 3];
  fit.rms = scale * std::sqrt(residual.squaredNorm() / static_cast<double>(n));
  return fit;
}

struct Oscillation {
  double omega_measured = 0.0;  ///< sqrt(omega_d^2 + beta^2), rad/s
  double omega_damped = 0.0;    ///< omega_d, rad/s
  double beta = 0.0;            ///< 1/s
  double omega_rayleigh = 0.0;  ///< sqrt(8 gamma / (rho R^3)), rad/s
  double beta_lamb = 0.0;       ///< 5 nu / R^2, 1/s
  double omega_extent = 0.0;    ///< the same from the poles' distance, rad/s
  double compressible = 0.0;    ///< -x^2 / 28, x = omega R / c: compressibility's shift of omega, -
  double seconds = 0.0;         ///< wall time of the run, s
  /// omega / Rayleigh's - 1.
  double error() const { return omega_measured / omega_rayleigh - 1.0; }
};

Oscillation run_case(int core_cells, int shell_layers, double aspect_ratio, double periods) {
  char text[96];
  std::snprintf(text, sizeof text, "cell.initial_aspect_ratio=%.17g", aspect_ratio);
  const Study study = load_study("embedded:free_drop2d.toml",
                                 {"mesh.geometry=axisymmetric", text, "cell.viscosity=1e-4", "cell.bulk_modulus=2e7",
                                  "mesh.cell_core_cells=" + std::to_string(core_cells),
                                  "mesh.cell_shell_layers=" + std::to_string(shell_layers)});
  const Parameters& parameters = study.parameters;
  Scene<2> scene = build_scene<2>(parameters);
  const auto* fluid = dynamic_cast<const AxisymmetricCellFluidTerm*>(scene.terms.front().get());
  if (!fluid) throw std::runtime_error("axisymmetric_rayleigh_period: not an axisymmetric drop");
  SystemState<2>& state = scene.state;
  const BodyState<2>& b = state.bodies[0];

  // The poles: the outer surface's nodes on the axis, highest and lowest.
  int top = -1, bottom = -1;
  for (const int node : b.reference.node_sets.at("axis")) {
    bool on_surface = false;
    for (const auto& face : b.reference.face_sets.at("outer")) on_surface = on_surface || face[0] == node || face[1] == node;
    if (!on_surface) continue;
    if (top < 0 || b.x[node][1] > b.x[top][1]) top = node;
    if (bottom < 0 || b.x[node][1] < b.x[bottom][1]) bottom = node;
  }
  double mass = 0.0;
  for (const double m : b.mass) mass += m;
  const double gamma = parameters.interface.gamma_cm;
  const double rho_r3 = 3.0 * mass / (4.0 * pi);  // rho R^3 of the drop, kg
  Oscillation o;
  o.omega_rayleigh = std::sqrt(8.0 * gamma / rho_r3);
  const double period = 2.0 * pi / o.omega_rayleigh;
  const double t_end = periods * period;

  // The mass quadrupole Q = sum_a m_a ((z_a - z_cm)^2 - r_a^2 / 2) (a ring's mean x^2 is r^2 / 2):
  // linear in the l = 2 amplitude alone (the other shapes are orthogonal to it, the breathing
  // mode scales it at second order), and a mean over every node.
  const auto quadrupole = [&b] {
    double m = 0.0, mz = 0.0;
    for (std::size_t i = 0; i < b.x.size(); ++i) {
      m += b.mass[i];
      mz += b.mass[i] * b.x[i][1];
    }
    const double z_cm = mz / m;
    double q = 0.0;
    for (std::size_t i = 0; i < b.x.size(); ++i) {
      const double dz = b.x[i][1] - z_cm;
      q += b.mass[i] * (dz * dz - 0.5 * b.x[i][0] * b.x[i][0]);
    }
    return q;
  };
  LeapfrogIntegrator<2> integrator(state, scene.terms, integrator_options(parameters));
  integrator.initialize();
  std::vector<double> times{state.time}, extents{b.x[top][1] - b.x[bottom][1]}, moments{quadrupole()};
  double volume_sum = 0.0;
  int volume_count = 0;
  const auto begin = std::chrono::steady_clock::now();
  while (state.time < t_end) {
    integrator.step();
    if (state.step % 5 != 0) continue;
    times.push_back(state.time);
    extents.push_back(b.x[top][1] - b.x[bottom][1]);
    moments.push_back(quadrupole());
    if (state.step % 100 == 0) {
      double v = 0.0;
      for (int e = 0; e < fluid->element_count(); ++e) {
        Q1<2>::NodalVectors c;
        for (int k = 0; k < 4; ++k) c.col(k) = b.x[b.reference.elements[e][k]];
        v += revolved_quad_volume(c).volume;
      }
      volume_sum += v;
      ++volume_count;
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  const double volume = volume_sum / volume_count;
  const double radius = std::cbrt(3.0 * volume / (4.0 * pi));
  const double rho = mass / volume;
  o.beta_lamb = 5.0 * parameters.cell.viscosity / rho / (radius * radius);
  const double x = o.omega_rayleigh * radius / std::sqrt(parameters.cell.bulk_modulus / rho);
  o.compressible = -x * x / 28.0;

  // The fit starts from the quadrupole's zero crossings, about its mean; the extent's fit from
  // the quadrupole's result (its own crossings are disturbed by the poles' ringing).
  double mean = 0.0;
  for (const double q : moments) mean += q;
  mean /= static_cast<double>(moments.size());
  std::vector<double> crossings;
  for (std::size_t i = 1; i < moments.size(); ++i) {
    const double q0 = moments[i - 1] - mean, q1 = moments[i] - mean;
    if ((q0 < 0.0) != (q1 < 0.0)) crossings.push_back(times[i - 1] + (times[i] - times[i - 1]) * q0 / (q0 - q1));
  }
  if (crossings.size() < 4) throw std::runtime_error("axisymmetric_rayleigh_period: fewer than two periods seen");
  const double omega_crossings =
      pi * static_cast<double>(crossings.size() - 1) / (crossings.back() - crossings.front());
  std::printf("core %d shell %d, aspect %.3f: %d elements, dt = %.4g s (binding %s), %lld steps to %.4g s"
              " (%.1f periods), %.2f s wall; R = %.6e m, rho = %.4f kg/m^3, Rayleigh omega %.6e rad/s"
              " (period %.5e s), Lamb beta %.4e 1/s\n",
              core_cells, shell_layers, aspect_ratio, fluid->element_count(), state.dt,
              integrator.binding_limit().mechanism.c_str(), state.step, state.time, periods, seconds, radius, rho,
              o.omega_rayleigh, 2.0 * pi / o.omega_rayleigh, o.beta_lamb);
  const auto report = [&](const DampedCosine& fit, const char* label) {
    const double omega = std::sqrt(fit.omega * fit.omega + fit.beta * fit.beta);
    std::printf("  %-10s fit: rms %.2e of the amplitude, drift %+.2e of it (%d iterations); omega_d %.6e, beta %.4e 1/s"
                " (Lamb %+.3f); omega = sqrt(omega_d^2 + beta^2) %.6e rad/s (%+.2e), period %.5e s; vs Rayleigh %+.3e\n",
                label, fit.rms / std::hypot(fit.a, fit.b), fit.drift / std::hypot(fit.a, fit.b), fit.iterations,
                fit.omega, fit.beta, fit.beta / o.beta_lamb - 1.0, omega, omega / fit.omega - 1.0, 2.0 * pi / omega,
                omega / o.omega_rayleigh - 1.0);
    return omega;
  };
  std::printf("  quadrupole %zu zero crossings: omega %.6e rad/s, vs Rayleigh %+.3e\n", crossings.size(), omega_crossings,
              omega_crossings / o.omega_rayleigh - 1.0);
  const DampedCosine fit = fit_damped_cosine(times, moments, omega_crossings);
  o.omega_damped = fit.omega;
  o.beta = fit.beta;
  o.omega_measured = report(fit, "quadrupole");
  const DampedCosine extent_fit = fit_damped_cosine(times, extents, fit.omega);
  o.omega_extent = report(extent_fit, "extent Z");
  std::printf("  (extent: Z0 = %.6e m = 2 R %+.3e, amplitude %.3e m)\n", extent_fit.offset,
              extent_fit.offset / (2.0 * radius) - 1.0, std::hypot(extent_fit.a, extent_fit.b));
  o.seconds = seconds;
  std::fflush(stdout);
  return o;
}

}  // namespace

int main() {
  omp_set_num_threads(1);  // serial terms; a spinning team on a loaded machine only costs time
  verification::Checks checks("axisymmetric_rayleigh_period (free drop, l = 2: omega^2 = 8 gamma / (rho R^3))");
  struct MeshCase {
    int core_cells, shell_layers;
    Oscillation large, small;  // aspect 1.04 and 1.02
  };
  std::vector<MeshCase> meshes = {{10, 5, {}, {}}, {20, 10, {}, {}}};
  const double periods = 3.0;
  for (MeshCase& mesh : meshes) {
    mesh.large = run_case(mesh.core_cells, mesh.shell_layers, 1.04, periods);
    mesh.small = run_case(mesh.core_cells, mesh.shell_layers, 1.02, periods);
  }
  for (const MeshCase& mesh : meshes) {
    std::printf("core %2d shell %2d: omega / Rayleigh - 1 = %+.3e (aspect 1.04), %+.3e (1.02): amplitude effect"
                " %+.2e; decay / Lamb - 1 = %+.3f, %+.3f; wall %.1f s\n",
                mesh.core_cells, mesh.shell_layers, mesh.large.error(), mesh.small.error(),
                mesh.large.error() - mesh.small.error(), mesh.large.beta / mesh.large.beta_lamb - 1.0,
                mesh.small.beta / mesh.small.beta_lamb - 1.0, mesh.large.seconds + mesh.small.seconds);
  }
  // The mesh's effect: the chord surface's error is O(h^2), so (4 e_fine - e_coarse) / 3 removes
  // it; what is left should be compressibility's -x^2 / 28 (and noise of a few 1e-4).
  const Oscillation& coarse = meshes[0].small;
  const Oscillation& fine = meshes[1].small;
  const double extrapolated = (4.0 * fine.error() - coarse.error()) / 3.0;
  const double order = std::log((coarse.error() - fine.compressible) / (fine.error() - fine.compressible)) / std::log(2.0);
  std::printf("aspect 1.02: the mesh moves omega by %+.3e from core 10 to 20; extrapolated in h^2: %+.3e, against"
              " compressibility's -x^2 / 28 = %+.3e; observed order of the error beyond it %.2f\n",
              fine.error() - coarse.error(), extrapolated, fine.compressible, order);

  for (const MeshCase& mesh : meshes) {
    const std::string what = "core " + std::to_string(mesh.core_cells) + ": omega";
    checks.relative(what + " (aspect 1.04) vs Rayleigh", mesh.large.omega_measured, mesh.large.omega_rayleigh, 1e-2,
                    "requirement; expected: the chord surface's O(h^2), -4.7e-3 (core 10), -1.7e-3 (core 20)");
    checks.relative(what + " (aspect 1.02) vs Rayleigh", mesh.small.omega_measured, mesh.small.omega_rayleigh, 1e-2,
                    "requirement; the amplitude's O(eps^2) shift is a few 1e-4 between the two");
  }
  const Oscillation& fine_large = meshes[1].large;
  checks.relative("core 20: omega from the poles' distance (aspect 1.04)", fine_large.omega_extent,
                  fine_large.omega_rayleigh, 1e-2,
                  "requirement; on core 10 the poles' own ringing takes it to -8.7e-3 (printed)");
  checks.relative("core 20: decay rate (aspect 1.04) vs Lamb 5 nu / R^2", fine_large.beta, fine_large.beta_lamb, 0.15,
                  "Lamb's rate has relative corrections ~ (nu / (omega R^2))^(1/2) = 0.04; core 10: -0.20, printed");
  return checks.exit_code();
}
