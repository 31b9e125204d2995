// Verification: the longitudinal (P-) wave speed of the St. Venant-Kirchhoff substrate,
// c_p = sqrt((lambda + 2 mu) / rho), in a one-dimensional bar, quad4 (plane strain) and hex8.
//
// The bar: 0 <= X <= L along x, one element of side h = L / N across, every node on rollers
// (all transverse components fixed) and the end X = 0 fully fixed, the end X = L free. Every
// cross-section then moves as one, the strain is uniaxial (E_yy = E_zz = 0), so the axial
// stiffness is lambda + 2 mu in plane strain and in 3D alike, and the continuum problem is
// the fixed-free wave equation with fundamental mode
//   u(X, t) = A sin(pi X / (2 L)) cos(omega_1 t),   omega_1 = pi c_p / (2 L).
//
// How c is measured: from the PERIOD of the fundamental mode, started from its mode shape at a
// small amplitude with zero velocity, c = 2 L omega_1 / pi = 4 L / T. Not from a pulse
// arrival: a pulse on the lumped-mass mesh disperses (short wavelengths travel slower), so its
// arrival time depends on the threshold used to detect it, while a single mode has one sharp
// frequency. Moreover, sin(pi X / (2 L)) sampled at the nodes X_i = i h is exactly the lowest
// eigenvector of the lumped-mass chain (nodal masses rho A h, rho A h / 2 at the free end,
// springs (lambda + 2 mu) A / h), so the run is one discrete mode and its period is known in
// closed form:
//   semi-discrete   omega_h   = (2 c_p / h) sin(pi / (4 N))          (lumped mass: too low),
//   leapfrog        sin(omega_dt dt / 2) = omega_h dt / 2             (central difference: too high).
// The check against c_p within 1 percent is the requirement; the check against omega_dt is the
// sharper one, that the code does exactly what this analysis says.
//
// Material: the paper's substrate, E = 220 kPa, nu = 0.493, rho = 1000 kg/m^3 (c_p = 73 m/s).
// Time step: the integrator's automatic choice, 0.5 x the term's critical step h / c_p.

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

struct PeriodMeasurement {
  double omega;  ///< measured angular frequency, rad/s
  double dt;     ///< time step chosen at t = 0, s (re-chosen from the deformed mesh later)
  long long steps;
  int periods;
};

/// A signal sampled at the end of every step: the step's time (s) and value.
struct Samples {
  std::vector<double> time;
  std::vector<double> value;
};

/// Times at which the sampled signal changes sign, each located by the root of the cubic
/// through the four samples around it (Lagrange form in the actual sample times: the
/// automatic step is re-chosen from the deformed mesh every 50 steps, so the samples are not
/// exactly uniform), found by bisection. Linear interpolation would err by up to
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

template <int dim>
void run_case(verification::Checks& checks, const char* element_name) {
  const SvkMaterial material = svk_from_young_poisson(220.0e3, 0.493);
  const double density = 1000.0;
  const double length = 1.0e-3;  // m: a 1 mm bar; the result is scale free (c_p = 4 L / T)
  const int cells = 40;
  const double h = length / cells;
  const double wave_speed = svk_wave_speed(material, density);
  // Tip amplitude 1e-6 L (strain ~ 1.6e-6): the SVK frequency shift, of order strain^2, is
  // ~1e-12 relative, far below what is measured; the displacement still keeps ~10 digits
  // against the positions' round-off (1e-16 L).
  const double amplitude = 1.0e-6 * length;
  const int periods = 10;

  Bar<dim> bar = make_bar<dim>(length, cells, material, density);
  const IntegratorOptions options;  // automatic dt: safety 0.5 x the critical step
  const auto begin = std::chrono::steady_clock::now();
  const PeriodMeasurement m = measure_fundamental<dim>(bar, length, amplitude, periods, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();

  const double measured_speed = 2.0 * length * m.omega / pi;
  const double courant = m.dt * wave_speed / h;
  const double omega_semi_discrete = 2.0 * wave_speed / h * std::sin(pi / (4.0 * cells));
  const double omega_leapfrog = 2.0 / m.dt * std::asin(omega_semi_discrete * m.dt / 2.0);
  std::printf("%s: N = %d, h = %.4g m, c_p = %.9g m/s, dt = %.6g s (Courant %.4f), %lld steps over %d periods, %.3f s\n",
              element_name, cells, h, wave_speed, m.dt, courant, m.steps, m.periods, seconds);

  const double lumped_error = omega_semi_discrete / (pi * wave_speed / (2.0 * length)) - 1.0;
  const double leapfrog_error = omega_leapfrog / omega_semi_discrete - 1.0;
  std::printf("%s: predicted c error: lumped mass %+.3e, central difference %+.3e, together %+.3e\n", element_name,
              lumped_error, leapfrog_error, (1.0 + lumped_error) * (1.0 + leapfrog_error) - 1.0);

  std::string what(element_name);
  checks.relative(what + " critical step / (h / c_p) at t = 0", m.dt / options.safety, h / wave_speed, 1e-12,
                  "square elements: characteristic length is h exactly (round-off only)");
  what = element_name;
  char reason[160];
  std::snprintf(reason, sizeof reason, "requirement; the discretisation error expected is %.1e, (Courant^2 - 1) pi^2 / (96 N^2)",
                (courant * courant - 1.0) * pi * pi / (96.0 * cells * cells));
  checks.relative(what + " wave speed 4 L / T vs c_p", measured_speed, wave_speed, 1e-2, reason);
  what = element_name;
  // What separates the two: the cubic crossing interpolation, O((omega dt)^5) ~ 1e-14; the
  // SVK nonlinearity, a shift of order strain^2 ~ 3e-12; the automatic step re-chosen from
  // the deformed mesh, varying by ~strain and changing the leapfrog error by
  // ~strain (omega dt)^2 / 24 ~ 3e-11; round-off 1e-16 L / 1e-6 L = 1e-10 per sample,
  // averaged over the crossings.
  checks.relative(what + " omega vs discrete leapfrog omega_dt", m.omega, omega_leapfrog, 1e-9,
                  "one discrete mode: interpolation, SVK, step variation, round-off < 1e-10");
}

}  // namespace

int main() {
  // Bars of 40 elements: a thread team costs more than it saves, and the kernels' results do
  // not depend on the thread count (fem/bulk_kernels.hpp).
  omp_set_num_threads(1);
  verification::Checks checks("wave_speed_bar (c_p = sqrt((lambda + 2 mu) / rho), fixed-free bar on rollers)");
  run_case<2>(checks, "quad4");
  run_case<3>(checks, "hex8");
  return checks.exit_code();
}
