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

#include "bar_case.hpp"
#include "check.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;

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
  verification::Bar<dim> bar = verification::make_bar<dim>(setup.length, cells, setup.material, setup.density);
  IntegratorOptions options;
  // A fixed step, C x the reported limit (h / c_p for these square elements), so the step
  // does not follow the deformed mesh and the closed forms hold with one dt.
  options.fixed_dt = courant * bar.terms[0]->step_limits(bar.state)[0].dt;
  // Tip amplitude 1e-6 L: SVK frequency shift ~strain^2 ~ 1e-12, far below the errors.
  const verification::PeriodMeasurement m = verification::measure_fundamental<dim>(bar, setup.length, 1.0e-6 * setup.length, setup.periods, options);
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
  // results do not depend on the thread count (fem/element_assembly.hpp).
  omp_set_num_threads(1);
  verification::Checks checks("convergence_order (fundamental mode of the fixed-free bar, lumped Q1 + leapfrog)");
  run_studies<2>(checks, "quad4");
  run_studies<3>(checks, "hex8");
  return checks.exit_code();
}
