// Verification: Laplace pressure of a free axisymmetric drop: the scene the run builds from
// studies/free_drop2d.toml with mesh.geometry = "axisymmetric" (the half disc of make_ball<2>
// cut at r = 0, axis nodes held radially; cell/axisymmetric_fluid_term.hpp, the tension gamma_cm
// on its revolved outer surface, interfaces/tension_term.hpp with SurfaceGeometry::revolved), no
// substrate, stepped here by the run's integrator.
//
// The drop, a sphere of radius r meshed in (r, z), starts at rest with no pressure; the tension
// squeezes it, it rings (breathing and shape modes) and the viscosity brings it to rest. At rest
// the only forces are the pressures p_e = -kappa ln(J_bar_e) of the elements and the tension, and
// the Young-Laplace law of a sphere says
//   p = 2 gamma / R,   R = (3 V / (4 pi))^(1/3) from the drop's revolved volume V.
// The discrete statement behind it is the virial of the static forces, sum_a x_a . f_a = 0 with
// x_a = (r_a, z_a) (exact for the held axis nodes too: their reaction is radial and r_a = 0; the
// z origin does not matter since the forces sum to zero along z). The revolved tension energy
// gamma A, A = sum pi (r_a + r_b) l_ab over the meridian's segments, is homogeneous of degree 2
// in x and every revolved element volume V_e (Pappus) of degree 3, so x . dE_t/dx = 2 E_t and
// x . dE_bulk/dx = sum_e kappa ln(J_bar_e) 3 V_e, and
//   sum_e p_e V_e = (2/3) E_tension,
// i.e. the volume-weighted mean pressure is 2 gamma A / (3 V), the Laplace pressure of the
// discrete surface of revolution, exactly at rest. It differs from 2 gamma / R only by the
// isoperimetric ratio A / (4 pi R^2) of the revolved polygon (inscribed chords: A and V both
// short of the sphere's at O(h^2)); measured below: 1.0011 on the shipped mesh (20 segments on
// the half circle) and 1.0003 on twice the count, well inside the 0.5 percent asked.
//
// Parameters: the study's (the calibrated preset: gamma_cm = 0.0728 N/m, r = 5 um,
// rho = 1000 kg/m^3, mu = 1e-2 Pa s) with the aspect ratio 1 and kappa = 2e6 Pa instead of
// 2.2e8 Pa, as laplace_pressure does, for the same reasons: the law is a static balance
// independent of kappa; the smaller kappa makes the volume change p / kappa (1.5 percent) large
// against round-off and raises the acoustic step ten-fold. time.scheme = "imex" (the viscosity
// implicit): explicit, the viscous limit binds (its Gershgorin bound, 6.4e-10 s and 1.4e-10 s on
// the two meshes: 43260 steps and 14 s for the fine one), implicit, the acoustic one (3.1e-9 s
// and 1.5e-9 s: 1900 and 4080 steps); the pressures agree to 3e-7 either way. Meshes: cell core
// 10 / shell 5 (the study's) and 20 / 10; the isoperimetric excess falls by 3.9 between them
// (observed order 1.96, asserted near 2). The drop is at rest after about 5 us. Cost: 0.5 s and
// 5 s on one core (printed, measured on a loaded machine: 2.6 s of CPU in all).

#include "cell/axisymmetric_fluid_term.hpp"
#include "check.hpp"
#include "settle.hpp"
#include "params/study.hpp"
#include "scene/scene.hpp"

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

struct Pressure {
  double volume = 0.0;         ///< revolved volume of the drop, m^3
  double mean_pressure = 0.0;  ///< sum_e p_e V_e / V, Pa
};

Q1<2>::NodalVectors corners(const std::vector<Vec<2>>& x, const Mesh<2>::Element& element) {
  Q1<2>::NodalVectors c;
  for (int a = 0; a < 4; ++a) c.col(a) = x[element[a]];
  return c;
}

/// The drop's volume at positions x and its mean element pressure, p_e = -kappa ln(J_bar_e)
/// with the fluid term's own J_bar.
Pressure measure(const AxisymmetricCellFluidTerm& fluid, const Mesh<2>& reference, const std::vector<Vec<2>>& x) {
  Pressure p;
  double weighted = 0.0;
  for (int e = 0; e < fluid.element_count(); ++e) {
    const double v = revolved_quad_volume(corners(x, reference.elements[e])).volume;
    p.volume += v;
    weighted += -fluid.fluid().bulk_modulus * std::log(fluid.mean_jacobian(x, e)) * v;
  }
  p.mean_pressure = weighted / p.volume;
  return p;
}

/// Runs the drop on one mesh and returns its isoperimetric excess A / (4 pi R^2) - 1.
double run_case(verification::Checks& checks, int core_cells, int shell_layers) {
  const Study study = load_study("embedded:free_drop2d.toml",
                                 {"mesh.geometry=axisymmetric", "cell.initial_aspect_ratio=1", "cell.bulk_modulus=2e6",
                                  "time.scheme=imex",
                                  "mesh.cell_core_cells=" + std::to_string(core_cells),
                                  "mesh.cell_shell_layers=" + std::to_string(shell_layers)});
  const Parameters& parameters = study.parameters;
  Scene<2> scene = build_scene<2>(parameters);
  const auto* fluid = dynamic_cast<const AxisymmetricCellFluidTerm*>(scene.terms.front().get());
  if (!fluid || !scene.tension) throw std::runtime_error("axisymmetric_laplace_pressure: not an axisymmetric drop");
  SystemState<2>& state = scene.state;
  LeapfrogIntegrator<2> integrator(state, scene.terms, integrator_options(parameters));
  integrator.initialize();
  const BodyState<2>& b = state.bodies[0];
  const double volume0 = measure(*fluid, b.reference, b.reference.nodes).volume;

  // Rest as in laplace_pressure: the mean element pressure, sampled every 20 steps (a tenth of
  // the breathing period), stays within 1e-5 of itself over 1 us (five breathing periods).
  const verification::RestCriterion rest{1e-5, 1e-6, 60e-6, 20};
  const auto begin = std::chrono::steady_clock::now();
  const double rest_time =
      verification::step_to_rest(integrator, state, rest, [&] { return measure(*fluid, b.reference, b.x).mean_pressure; });
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();

  const Pressure p = measure(*fluid, b.reference, b.x);
  const double gamma = parameters.interface.gamma_cm;
  const double radius = std::cbrt(3.0 * p.volume / (4.0 * pi));
  const double laplace = 2.0 * gamma / radius;
  const double volume_pressure = -fluid->fluid().bulk_modulus * std::log(p.volume / volume0);
  const double surface_energy = scene.tension->energy(state).stored;
  const double virial = 2.0 / 3.0 * surface_energy / p.volume;
  const double isoperimetric = virial / laplace;  // A / (4 pi R^2): the revolved polygon's excess
  double axis_drift = 0.0;  // the held axis nodes' radial position (stays exactly 0)
  for (const int node : b.reference.node_sets.at("axis")) axis_drift = std::max(axis_drift, std::fabs(b.x[node][0]));
  const EnergyLedger& ledger = integrator.energies();

  char name[64];
  std::snprintf(name, sizeof name, "core %d shell %d", core_cells, shell_layers);
  std::printf("%s: %d elements, %zu outer segments, dt = %.4g s (binding %s), %lld steps, t = %.4g s, %.2f s wall\n",
              name, fluid->element_count(), scene.tension->cell_faces().size(), state.dt,
              integrator.binding_limit().mechanism.c_str(), state.step, state.time, seconds);
  std::printf("%s: at rest (p within %.0e of itself for %.0e s) from t = %.4g s; kinetic energy then %.3e of the"
              " tension energy; axis nodes' |r| <= %.1e m\n",
              name, rest.band, rest.hold, rest_time, ledger.kinetic / surface_energy, axis_drift);
  std::printf("%s: R = %.6e m (r = %.1e m), V/V0 - 1 = %.4e; pressures: mean element %.6f Pa, from volume %.6f Pa,"
              " virial 2 gamma A / (3 V) %.6f Pa, Laplace 2 gamma / R %.6f Pa\n",
              name, radius, parameters.cell.radius, p.volume / volume0 - 1.0, p.mean_pressure, volume_pressure, virial,
              laplace);
  std::printf("%s: errors vs Laplace: mean element %+.3e, from volume %+.3e; vs virial: %+.3e; discrete"
              " isoperimetric ratio A / (4 pi R^2) %.6f; ledger residual %.3e of scale\n",
              name, p.mean_pressure / laplace - 1.0, volume_pressure / laplace - 1.0, p.mean_pressure / virial - 1.0,
              isoperimetric, ledger.residual / ledger.scale);

  const std::string what(name);
  checks.absolute(what + " time to rest, s", rest_time > 0.0 ? rest_time : NAN, 0.0, rest.max_time,
                  "any time within the 60 us budget; NaN = never at rest");
  checks.relative(what + " mean element pressure vs 2 gamma / R", p.mean_pressure, laplace, 5e-3,
                  "requirement; expected: the isoperimetric excess A / (4 pi R^2) - 1, 1.1e-3 and 3e-4");
  checks.relative(what + " mean element pressure vs 2 gamma A / (3 V)", p.mean_pressure, virial, 1e-4,
                  "exact at rest (the virial); the ringing left at the rest criterion is < 1e-5 of p");
  checks.absolute(what + " axis nodes' radius, m", axis_drift, 0.0, 0.0, "held radially by the scene: exactly 0");
  return isoperimetric - 1.0;
}

}  // namespace

int main() {
  // One thread: the axisymmetric terms run serially in element order anyway, and a spinning
  // OpenMP team on a loaded machine only costs time (laplace_pressure).
  omp_set_num_threads(1);
  verification::Checks checks(
      "axisymmetric_laplace_pressure (free drop of revolution: cell fluid + gamma_cm, p = 2 gamma / R)");
  const double coarse = run_case(checks, 10, 5);
  const double fine = run_case(checks, 20, 10);
  const double order = std::log(coarse / fine) / std::log(2.0);
  std::printf("isoperimetric excess %.3e (core 10) and %.3e (core 20): observed order %.3f\n", coarse, fine, order);
  checks.absolute("observed order of the isoperimetric excess", order, 2.0, 0.3,
                  "the chord surface's area and volume deficits are O(h^2); measured 1.96");
  return checks.exit_code();
}
