#pragma once
// Shared case for the bar verification programs (wave_speed_bar, convergence_order,
// stability_threshold, damped_leapfrog_stability_bound, implicit_bulk_acoustic_mode,
// implicit_substrate_p_wave): the fixed-free St. Venant-Kirchhoff bar on rollers, 0 <= X <= L
// along x, one square (cubic) element of side h = L / N across, every transverse component of
// every node held and the end X = 0 fully fixed, with the helpers that start it from its
// fundamental mode sin(pi X / (2 L)), measure that mode's frequency from the zero crossings of
// its modal amplitude, and check what the implicit programs check besides. Header-only; the
// programs that include it describe the analysis.

#include "cell/fluid_term.hpp"
#include "check.hpp"
#include "solver/leapfrog_integrator.hpp"
#include "substrate/elastic_term.hpp"
#include "substrate/svk_law.hpp"
#include "system_case.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <numbers>
#include <utility>
#include <vector>

namespace verification {

/// A bar of `cells` cubic (square) elements along x, one across, on rollers, fixed at X = 0:
/// the state (one body) and its force terms (one bulk term).
template <int dim>
using Bar = SystemCase<dim>;

/// Builds the bar of length `length` (m) with `cells` square (cubic) elements of side
/// h = length / cells along x and one across, at rest in its reference configuration, with
/// the force term make_term(mesh) returns (it has lumped_masses()) and its masses. Rollers:
/// every transverse component of every node is held, so the motion is axial only; the nodes
/// at X = 0 are fully fixed.
template <int dim, typename MakeTerm>
Bar<dim> make_bar_with(double length, int cells, MakeTerm&& make_term) {
  using namespace cellspread;
  const double h = length / cells;
  // Square (cubic) elements: the critical step's characteristic length (area / longest edge,
  // volume / largest face) is then exactly h, the axial spacing the wave sees.
  Vec<dim> upper = Vec<dim>::Constant(h);
  upper[0] = length;
  const Mesh<dim> mesh = box_along<dim>(Vec<dim>::Zero(), upper, 0, cells, 1);

  Bar<dim> bar;
  BodyState<dim> body = fixtures::body_at_rest<dim>("bar", mesh);
  // Rollers: every transverse component of every node is held, so the motion is axial only.
  constexpr auto transverse = static_cast<std::uint8_t>(((1u << dim) - 1u) & ~1u);
  body.fixed.assign(mesh.nodes.size(), transverse);
  for (const int node : mesh.node_sets.at("x-")) body.fixed[node] = kAllComponents;
  add_body(bar, std::move(body), make_term(mesh));
  return bar;
}

template <int dim>
Bar<dim> make_bar(double length, int cells, const cellspread::SvkMaterial& material, double density) {
  return make_bar_with<dim>(length, cells, [&](const cellspread::Mesh<dim>& mesh) {
    return std::make_unique<cellspread::SubstrateElasticTerm<dim>>(0, mesh, material, density);
  });
}

/// The same bar of cell fluid (one CellFluidTerm, hourglass coefficient 0.1): in uniaxial
/// strain its axial stiffness is kappa (the 1-point volumetric term), so the chain is the
/// SVK bar's with lambda + 2 mu -> kappa.
template <int dim>
Bar<dim> make_fluid_bar(double length, int cells, const cellspread::CellFluid& fluid, double density) {
  return make_bar_with<dim>(length, cells, [&](const cellspread::Mesh<dim>& mesh) {
    return std::make_unique<cellspread::CellFluidTerm<dim>>(0, mesh, fluid, density, 0.1);
  });
}

/// Modal amplitude of the axial mode shape phi(X) (phi(reference position) -> value):
/// q = sum m u_x phi / sum m phi^2, m.
template <int dim, typename Shape>
double modal_amplitude(const cellspread::BodyState<dim>& body, Shape&& shape) {
  double projection = 0.0;
  double norm = 0.0;
  for (std::size_t i = 0; i < body.x.size(); ++i) {
    const double phi = shape(body.reference.nodes[i]);
    projection += body.mass[i] * (body.x[i][0] - body.reference.nodes[i][0]) * phi;
    norm += body.mass[i] * phi * phi;
  }
  return projection / norm;
}

/// Modal amplitude of the fundamental, phi = sin(pi X / 2L).
template <int dim>
double fundamental_amplitude(const cellspread::BodyState<dim>& body, double length) {
  return modal_amplitude<dim>(body, [length](const cellspread::Vec<dim>& X) {
    return std::sin(std::numbers::pi * X[0] / (2.0 * length));
  });
}

/// Moves the bar's nodes to the fundamental mode shape u_x = amplitude sin(pi X / (2 L)) (m),
/// velocities untouched.
template <int dim>
void displace_to_fundamental(Bar<dim>& bar, double length, double amplitude) {
  cellspread::BodyState<dim>& body = bar.state.bodies[0];
  for (std::size_t i = 0; i < body.x.size(); ++i) {
    const double X = body.reference.nodes[i][0];
    body.x[i][0] = X + amplitude * std::sin(std::numbers::pi * X / (2.0 * length));
  }
}

/// The result of measure_fundamental.
struct PeriodMeasurement {
  double omega;  ///< measured angular frequency, rad/s
  double dt;     ///< time step at t = 0, s (an automatic step is re-chosen from the deformed mesh later)
  long long steps;
  int periods;
};

/// A signal sampled at the end of every step: the step's time (s) and value.
struct Samples {
  std::vector<double> time;
  std::vector<double> value;
};

/// Times at which the sampled signal changes sign, each located by the root of the cubic
/// through the four samples around it (Lagrange form in the actual sample times: an automatic
/// step is re-chosen from the deformed mesh every 50 steps, so the samples need not be
/// exactly uniform), found by bisection. Linear interpolation would err by up to
/// ~0.016 (omega dt)^3 / omega per crossing (a sine has no curvature at its zero, but a third
/// derivative); the cubic leaves an error of order (omega dt)^5 / omega.
inline std::vector<double> zero_crossings(const Samples& samples) {
  const std::vector<double>& t = samples.time;
  const std::vector<double>& q = samples.value;
  std::vector<double> crossings;
  for (std::size_t k = 1; k + 2 < q.size(); ++k) {
    if ((q[k] > 0.0) == (q[k + 1] > 0.0)) continue;
    const auto cubic = [&](double time) {
      double sum = 0.0;
      for (std::size_t a = k - 1; a <= k + 2; ++a) {
        double basis = q[a];
        for (std::size_t b = k - 1; b <= k + 2; ++b) {
          if (b != a) basis *= (time - t[b]) / (t[a] - t[b]);
        }
        sum += basis;
      }
      return sum;
    };
    double lo = t[k];
    double hi = t[k + 1];
    const bool rising = q[k + 1] > q[k];
    for (int iteration = 0; iteration < 60; ++iteration) {
      const double mid = 0.5 * (lo + hi);
      ((cubic(mid) > 0.0) == rising ? hi : lo) = mid;
    }
    crossings.push_back(0.5 * (lo + hi));
  }
  return crossings;
}

/// Runs the bar from the fundamental mode shape (tip amplitude `amplitude`, zero velocity)
/// over at least `periods` full periods and returns the frequency from the zero crossings of
/// the modal amplitude.
template <int dim>
PeriodMeasurement measure_fundamental(Bar<dim>& bar, double length, double amplitude, int periods,
                                      const cellspread::IntegratorOptions& options) {
  using namespace cellspread;
  constexpr double pi = std::numbers::pi;
  BodyState<dim>& body = bar.state.bodies[0];
  displace_to_fundamental<dim>(bar, length, amplitude);
  LeapfrogIntegrator<dim> integrator(bar.state, bar.terms, options);
  integrator.initialize();
  const double dt = bar.state.dt;
  // q(t) = A cos(omega t) crosses zero at T/4 and then every T/2; the run stops once the
  // wanted number of crossings has the two samples after it that its cubic needs.
  Samples samples{{bar.state.time}, {fundamental_amplitude(body, length)}};
  const std::size_t wanted = 2 * static_cast<std::size_t>(periods) + 1;
  std::size_t sign_changes = 0;
  std::size_t last_change = 0;  // index k of the sample before the last sign change
  while (sign_changes < wanted || samples.value.size() < last_change + 3) {
    integrator.step();
    samples.time.push_back(bar.state.time);
    samples.value.push_back(fundamental_amplitude(body, length));
    const std::size_t n = samples.value.size();
    if ((samples.value[n - 2] > 0.0) != (samples.value[n - 1] > 0.0)) {
      ++sign_changes;
      last_change = n - 2;
    }
  }
  // Half the period is the least-squares slope of the crossing times against their index.
  // Over an odd number of crossings symmetric about the middle one this is blind to the
  // alternation of long and short half periods that the SVK quadratic term causes (it shifts
  // the mean position), and it averages the round-off of all crossings, not just two.
  const std::vector<double> crossings = zero_crossings(samples);
  const std::size_t count = std::min(crossings.size(), wanted);
  const double middle = 0.5 * static_cast<double>(count - 1);
  double covariance = 0.0;
  double variance = 0.0;
  for (std::size_t k = 0; k < count; ++k) {
    covariance += (static_cast<double>(k) - middle) * crossings[k];
    variance += (static_cast<double>(k) - middle) * (static_cast<double>(k) - middle);
  }
  const double period = 2.0 * covariance / variance;
  return {2.0 * pi / period, dt, bar.state.step, periods};
}

/// The largest |energy residual| over `steps` steps of `bar` started from its fundamental mode,
/// with the starting total energy (J; J/m in 2D).
struct LedgerMeasurement {
  double initial_total;
  double largest_residual;
  double largest_dissipated;  ///< the largest |energy booked as dissipated| (an implicit correction's work)
};

template <int dim>
LedgerMeasurement measure_ledger(Bar<dim>& bar, double length, double amplitude, long long steps,
                                 const cellspread::IntegratorOptions& options) {
  displace_to_fundamental<dim>(bar, length, amplitude);
  cellspread::LeapfrogIntegrator<dim> integrator(bar.state, bar.terms, options);
  integrator.initialize();
  LedgerMeasurement ledger{integrator.energies().initial_total, 0.0, 0.0};
  while (bar.state.step < steps) {
    integrator.step();
    ledger.largest_residual = std::max(ledger.largest_residual, std::fabs(integrator.energies().residual));
    ledger.largest_dissipated = std::max(ledger.largest_dissipated, std::fabs(integrator.energies().dissipated));
  }
  return ledger;
}

/// Explicit leapfrog (no implicit part) at the fixed step dt, taken even above the critical step
/// (allow_unstable): an instability must then be caught by the engine while it runs.
inline cellspread::IntegratorOptions unstable_fixed_step(double dt) {
  cellspread::IntegratorOptions options;
  options.fixed_dt = dt;
  options.allow_unstable = true;
  return options;
}

/// Whether explicit leapfrog (no implicit part) at the fixed step dt fails within `steps` steps of
/// `bar` started from its fundamental mode, caught by the engine; `message` gets its report.
template <int dim>
bool explicit_run_fails(Bar<dim>& bar, double length, double amplitude, double dt, long long steps,
                        std::string& message) {
  displace_to_fundamental<dim>(bar, length, amplitude);
  const cellspread::IntegratorOptions options = unstable_fixed_step(dt);
  cellspread::LeapfrogIntegrator<dim> integrator(bar.state, bar.terms, options);
  integrator.initialize();
  try {
    while (bar.state.step < steps) integrator.step();
  } catch (const cellspread::SimulationFailure& failure) {
    message = failure.what();
    return true;
  }
  message = "ran through";
  return false;
}

/// The checks of the implicit bar programs besides the frequency, for a run of `steps` steps at
/// the fixed step options.fixed_dt beyond the explicit limit, each on a fresh bar from
/// make_bar(): the energy ledger closes to the solver's tolerance (largest |residual| / energy
/// within 1e-6), and explicit leapfrog at the same step fails, caught by the engine (check
/// `explicit_what`, tolerance 0, for `explicit_reason`). report_correction_work adds the largest
/// work booked for the implicit correction to the printed ledger.
template <int dim, typename MakeBar>
void check_ledger_and_explicit_failure(Checks& checks, const char* element_name, MakeBar&& make_bar, double length,
                                       double amplitude, long long steps, const cellspread::IntegratorOptions& options,
                                       bool report_correction_work, const char* explicit_what,
                                       const char* explicit_reason) {
  const std::string name(element_name);
  // The energy ledger over the same steps: closed to the solver's tolerance.
  Bar<dim> ledger_bar = make_bar();
  const LedgerMeasurement ledger = measure_ledger<dim>(ledger_bar, length, amplitude, steps, options);
  if (report_correction_work) {
    std::printf("%s: ledger: energy %.4e J, largest |residual| %.3e J, largest |correction work| %.3e J\n",
                element_name, ledger.initial_total, ledger.largest_residual, ledger.largest_dissipated);
  } else {
    std::printf("%s: ledger: energy %.4e J, largest |residual| %.3e J\n", element_name, ledger.initial_total,
                ledger.largest_residual);
  }
  checks.absolute(name + " |ledger residual| / energy", ledger.largest_residual / ledger.initial_total, 0.0, 1e-6,
                  "the correction's work is booked with the implicit kick's: exact for a linear system up to "
                  "the CG tolerance (1e-9)");

  // Explicit leapfrog at the same step: caught, not silent.
  Bar<dim> explicit_bar = make_bar();
  std::string message;
  const bool failed = explicit_run_fails<dim>(explicit_bar, length, amplitude, options.fixed_dt, steps, message);
  std::printf("%s: explicit at the same step: %s\n", element_name, message.c_str());
  checks.absolute(name + explicit_what, failed ? 1.0 : 0.0, 1.0, 0.0, explicit_reason);
}

}  // namespace verification
