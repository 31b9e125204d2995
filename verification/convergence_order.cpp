// Verification: observed orders of convergence of the explicit scheme (lumped-mass Q1
// elements in space, central differences in time) on a problem with an exact frequency: the
// fundamental mode of the fixed-free St. Venant-Kirchhoff bar on rollers (see
// wave_speed_bar.cpp), omega_1 = pi c_p / (2 L), quad4 (plane strain) and hex8.
//
// Started from sin(pi X / 2L) at the nodes (the exact lowest eigenvector of the lumped chain),
// the run is one discrete mode with the closed-form frequency
//   omega_h  = (2 c_p / h) sin(pi / (4 N))                  lumped mass:  -(pi / 4N)^2 / 6,
//   omega_dt = (2 / dt) asin(omega_h dt / 2)                 leapfrog:     +(omega_h dt)^2 / 24.
// With dt = C h / c_p (Courant number C) the two errors are -(1 - C^2) pi^2 / (96 N^2) together:
// opposite signs, and in one dimension the time error can never exceed the mass error
// (C <= 1; they cancel exactly at C = 1). So the two refinements are set up so that one
// error dominates or is removed:
//   mesh: N = 10, 20, 40, 80 at C = 0.1 fixed; the time error is C^2 = 1 percent of the mass
//         error and scales with it, error against the continuum omega_1 -> order 2 in h;
//   time: N = 80, C = 0.8, 0.4, 0.2, 0.1; against the continuum the error would saturate at
//         the mass error (printed), so it is measured against the semi-discrete omega_h of the
//         same mesh, which removes the spatial error exactly -> order 2 in dt.
// Frequencies come from 5 periods of zero crossings of the modal amplitude (cubic
// interpolation, least-squares period); the measurement is good to ~3e-11 of omega, the
// smallest error measured is 1.6e-7. The bands on the orders, the signs of the errors and the
// agreement with the closed forms are checked.

#include "check.hpp"
#include "materials/st_venant_kirchhoff.hpp"
#include "mesh/box.hpp"
#include "solver/bulk_terms.hpp"
#include "solver/explicit_integrator.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;

struct PeriodMeasurement {
  double omega;  ///< measured angular frequency, rad/s
  double dt;     ///< time step, s
  long long steps;
  int periods;
};

/// A bar of `cells` cubic (square) elements along x, one across, on rollers, fixed at X = 0.
template <int dim>
struct Bar {
  SystemState<dim> state;
  ForceTerms<dim> terms;
};

template <int dim>
Bar<dim> make_bar(double length, int cells, const SvkMaterial& material, double density) {
  const double h = length / cells;
  // Square (cubic) elements: the critical step's characteristic length (area / longest edge,
  // volume / largest face) is then exactly h, the axial spacing the wave sees.
  Vec<dim> lower = Vec<dim>::Zero();
  Vec<dim> upper = Vec<dim>::Constant(h);
  upper[0] = length;
  std::array<int, dim> counts;
  counts.fill(1);
  counts[0] = cells;
  Mesh<dim> mesh = make_box<dim>(lower, upper, counts);

  Bar<dim> bar;
  BodyState<dim> body;
  body.name = "bar";
  body.x = mesh.nodes;
  body.v.assign(mesh.nodes.size(), Vec<dim>::Zero());
  // Rollers: every transverse component of every node is held, so the motion is axial only.
  constexpr auto transverse = static_cast<std::uint8_t>(((1u << dim) - 1u) & ~1u);
  body.fixed.assign(mesh.nodes.size(), transverse);
  for (const int node : mesh.node_sets.at("x-")) body.fixed[node] = kAllComponents;
  auto term = std::make_unique<SubstrateElasticTerm<dim>>(0, mesh, material, density);
  body.mass = term->lumped_masses();
  body.reference = std::move(mesh);
  bar.state.bodies.push_back(std::move(body));
  bar.terms.push_back(std::move(term));
  return bar;
}

/// Modal amplitude of the fundamental: q = sum m u_x phi / sum m phi^2, phi = sin(pi X / 2L).
template <int dim>
double fundamental_amplitude(const BodyState<dim>& body, double length) {
  double projection = 0.0;
  double norm = 0.0;
  for (std::size_t i = 0; i < body.x.size(); ++i) {
    const double shape = std::sin(pi * body.reference.nodes[i][0] / (2.0 * length));
    projection += body.mass[i] * (body.x[i][0] - body.reference.nodes[i][0]) * shape;
    norm += body.mass[i] * shape * shape;
  }
  return projection / norm;
}

/// A signal sampled at the end of every step: the step's time (s) and value.
struct Samples {
  std::vector<double> time;
  std::vector<double> value;
};

/// Times at which the sampled signal changes sign, each located by the root of the cubic
/// through the four samples around it (Lagrange form in the sample times), found by
/// bisection. Linear interpolation would err by up to
/// ~0.016 (omega dt)^3 / omega per crossing (a sine has no curvature at its zero, but a third
/// derivative); the cubic leaves an error of order (omega dt)^5 / omega.
std::vector<double> zero_crossings(const Samples& samples) {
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
                                      const IntegratorOptions& options) {
  BodyState<dim>& body = bar.state.bodies[0];
  for (std::size_t i = 0; i < body.x.size(); ++i) {
    body.x[i][0] = body.reference.nodes[i][0] + amplitude * std::sin(pi * body.reference.nodes[i][0] / (2.0 * length));
  }
  ExplicitIntegrator<dim> integrator(bar.state, bar.terms, options);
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

/// One row of a refinement table.
struct Row {
  int cells;
  double courant;
  double measured_error;   ///< omega measured / reference - 1
  double predicted_error;  ///< closed form / reference - 1
  double continuum_error;  ///< omega measured / omega_1 - 1 (printed for the time study)
  long long steps;
};

struct Setup {
  SvkMaterial material = svk_from_young_poisson(220.0e3, 0.493);
  double density = 1000.0;
  double length = 1.0e-3;  // m
  int periods = 5;
};

/// Runs one (N, C) pair; the reference is the continuum omega_1 (mesh study) or the
/// semi-discrete omega_h of the same mesh (time study).
template <int dim>
Row run(const Setup& setup, int cells, double courant, bool against_semi_discrete) {
  const double h = setup.length / cells;
  const double wave_speed = svk_wave_speed(setup.material, setup.density);
  Bar<dim> bar = make_bar<dim>(setup.length, cells, setup.material, setup.density);
  IntegratorOptions options;
  // A fixed step, C x the reported limit (h / c_p for these square elements), so the step
  // does not follow the deformed mesh and the closed forms hold with one dt.
  options.fixed_dt = courant * bar.terms[0]->step_limits(bar.state)[0].dt;
  // Tip amplitude 1e-6 L: SVK frequency shift ~strain^2 ~ 1e-12, far below the errors.
  const PeriodMeasurement m = measure_fundamental<dim>(bar, setup.length, 1.0e-6 * setup.length, setup.periods, options);
  const double omega_continuum = pi * wave_speed / (2.0 * setup.length);
  const double omega_semi_discrete = 2.0 * wave_speed / h * std::sin(pi / (4.0 * cells));
  const double omega_leapfrog = 2.0 / m.dt * std::asin(omega_semi_discrete * m.dt / 2.0);
  const double reference = against_semi_discrete ? omega_semi_discrete : omega_continuum;
  return {cells, m.dt * wave_speed / h, m.omega / reference - 1.0, omega_leapfrog / reference - 1.0,
          m.omega / omega_continuum - 1.0, m.steps};
}

/// Prints the table and checks the observed orders, the signs and the closed forms.
void assess(verification::Checks& checks, const std::string& name, const std::vector<Row>& rows,
            bool refine_time, double expected_sign) {
  std::printf("%s\n  %4s %8s %14s %14s %10s %16s %8s\n", name.c_str(), "N", "Courant", "error", "predicted",
              "order", "vs continuum", "steps");
  double worst_closed_form = 0.0;
  double worst_sign = 0.0;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const Row& row = rows[r];
    char order_text[32] = "";
    double order = 0.0;
    if (r > 0) {
      const double ratio = refine_time ? rows[r - 1].courant / row.courant
                                       : static_cast<double>(row.cells) / rows[r - 1].cells;
      order = std::log(std::fabs(rows[r - 1].measured_error / row.measured_error)) / std::log(ratio);
      std::snprintf(order_text, sizeof order_text, "%.4f", order);
    }
    std::printf("  %4d %8.3f %14.6e %14.6e %10s %16.6e %8lld\n", row.cells, row.courant, row.measured_error,
                row.predicted_error, order_text, row.continuum_error, row.steps);
    worst_closed_form = std::max(worst_closed_form, std::fabs((1.0 + row.measured_error) / (1.0 + row.predicted_error) - 1.0));
    if (row.measured_error * expected_sign <= 0.0) worst_sign = 1.0;
    if (r > 0) {
      char what[96];
      if (refine_time) {
        std::snprintf(what, sizeof what, "%s order, Courant %.2f -> %.2f", name.c_str(), rows[r - 1].courant, row.courant);
      } else {
        std::snprintf(what, sizeof what, "%s order, N %d -> %d", name.c_str(), rows[r - 1].cells, row.cells);
      }
      // The closed forms' next terms change the ratio of successive errors by a relative
      // ~(pi / 4N)^2 / 20 (mesh, <= 3e-4 at N = 10) or ~(omega dt)^2 / 10 (time, <= 4e-5),
      // i.e. the order by < 1e-3; the measurement floor (< 1e-10 of omega, below) against
      // errors >= 1.6e-7 adds < 1e-3. A band of 0.02 still rejects any other behaviour.
      checks.absolute(what, order, 2.0, 0.02, "asymptotic series: 2 +- 1e-3; measurement floor: +- 1e-3");
    }
  }
  // The measurement floor, found by repeating the runs at 10x and 1/10 the amplitude: the
  // SVK softening shift ~ -1.5e-12 (grows as amplitude^2) and the round-off of positions
  // stored as X + u (1 ulp of X ~ 2e-19 m per step against a 1e-9 m amplitude, over up to
  // 16800 steps) ~3e-11 (grows as 1/amplitude).
  checks.absolute(name + " max |omega / closed-form omega_dt - 1|", worst_closed_form, 0.0, 1e-10,
                  "one discrete mode: SVK shift ~1.5e-12 + position round-off ~3e-11");
  checks.absolute(name + " error sign wrong (0 = as expected)", worst_sign, 0.0, 0.0,
                  refine_time ? "central difference raises the frequency" : "lumped mass lowers the frequency");
}

template <int dim>
void run_studies(verification::Checks& checks, const char* element_name) {
  const Setup setup;
  const auto begin = std::chrono::steady_clock::now();
  std::vector<Row> mesh_rows;
  for (const int cells : {10, 20, 40, 80}) mesh_rows.push_back(run<dim>(setup, cells, 0.1, false));
  std::string name(element_name);
  assess(checks, name + " mesh refinement (C = 0.1, error vs pi c_p / 2L)", mesh_rows, false, -1.0);
  std::vector<Row> time_rows;
  for (const double courant : {0.8, 0.4, 0.2, 0.1}) time_rows.push_back(run<dim>(setup, 80, courant, true));
  name = element_name;
  assess(checks, name + " time refinement (N = 80, error vs omega_h of the mesh)", time_rows, true, 1.0);
  std::printf("%s: %.2f s\n", element_name,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count());
}

}  // namespace

int main() {
  // Bars of at most 80 elements: a thread team costs more than it saves, and the kernels'
  // results do not depend on the thread count (fem/bulk_kernels.hpp).
  omp_set_num_threads(1);
  verification::Checks checks("convergence_order (fundamental mode of the fixed-free bar, lumped Q1 + leapfrog)");
  run_studies<2>(checks, "quad4");
  run_studies<3>(checks, "hex8");
  return checks.exit_code();
}
