// Verification: Laplace pressure of a free drop, the cell fluid (Eq. 25, first two terms) with
// the interface tension gamma_cm on its outer surface (core/interfaces/tension_term.hpp, no
// substrate), disk (quad4, plane strain) and sphere (hex8).
//
// A drop of radius r starts at rest with no pressure; the tension squeezes it, it rings
// (breathing and shape modes) and the viscosity brings it to rest. At rest the only forces are
// the pressure p_e = -kappa ln(J_bar_e) of each element and the tension, and the Young-Laplace
// law says
//   p = gamma / R (2D),   p = 2 gamma / R (3D),   R the current radius from the volume.
// The discrete statement behind it is the virial of the static forces: sum_a x_a . f_a = 0
// with the tension energy homogeneous of degree dim - 1 in x and every element volume of
// degree dim gives
//   sum_e p_e V_e = (dim - 1) / dim E_tension,
// so the volume-weighted mean pressure equals gamma P / (2 V) (2D) or 2 gamma A / (3 V) (3D),
// the Laplace pressure of the discrete surface. It differs from gamma (dim - 1) / R only by the
// isoperimetric ratio of the polygon/polyhedron, P / (2 sqrt(pi V)) in 2D (1.0010 for a
// regular 40-gon; the disk's 40 segments measure 1.0011) and A / (4 pi R^2) in 3D (the
// cube-sphere's 384 quads measure 1.0030), well inside the 1 percent asked.
//
// Parameters: the paper's gamma_cm = 0.0728 N/m, r = 5 um, rho = 1000 kg/m^3 and
// mu = 1e-2 Pa s, but kappa = 2e6 Pa instead of 2.2e8 Pa. The law is a static balance between
// the tension and whatever pressure the bulk holds, so it does not depend on kappa; a smaller
// kappa makes the volume change p / kappa (0.7 percent in 2D, 1.5 percent in 3D instead of
// 1.3e-4) large against round-off and raises the acoustic step ten-fold (c = 45 m/s instead
// of 469 m/s), so the run to rest takes seconds. At this kappa the breathing mode (period
// ~2 pi R / (pi c) ~ 0.2 us) and the capillary modes (l = 2: ~3 us) are both damped by mu at
// ~1e6 1/s (viscous rate nu / R^2 times mode factors, Ohnesorge 0.5): the pressure settles
// to 1e-5 in about 8 us (2D) and 15 us (3D), some 7000 and 13000 steps.

#include "cell/fluid_law.hpp"
#include "cell/fluid_term.hpp"
#include "check.hpp"
#include "settle.hpp"
#include "interfaces/tension_term.hpp"
#include "mesh/generators.hpp"
#include "mesh/quality.hpp"
#include "solver/leapfrog_integrator.hpp"
#include "substrate/elastic_term.hpp"
#include "system_case.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double pi = std::numbers::pi;

/// Current volume (area in 2D) of the body and the volume-weighted mean of -kappa ln(J_bar).
template <int dim>
struct Pressure {
  double volume = 0.0;        ///< m^3 (m^2 in 2D)
  double mean_pressure = 0.0; ///< sum_e p_e V_e / V, Pa
};

template <int dim>
Pressure<dim> measure(const Mesh<dim>& reference, const std::vector<Vec<dim>>& x, double kappa) {
  Mesh<dim> current;
  current.nodes = x;
  current.elements = reference.elements;
  Pressure<dim> p;
  double weighted = 0.0;
  for (int e = 0; e < reference.element_count(); ++e) {
    const double v = element_volume<dim>(current, e);
    const double v0 = element_volume<dim>(reference, e);
    p.volume += v;
    weighted += -kappa * std::log(v / v0) * v;
  }
  p.mean_pressure = weighted / p.volume;
  return p;
}

template <int dim>
void run_case(verification::Checks& checks, const char* element_name, const BallSpec& spec) {
  const CellFluid fluid{2.0e6, 1.0e-2};  // kappa reduced 110x (see the header), the paper's mu
  const double density = 1000.0;
  const double hourglass_coefficient = 0.1;
  TensionParams tension;
  tension.gamma_cm = 0.0728;
  tension.gamma_cs = 0.0728;  // unused without a substrate (w = 0), but must be > 0
  tension.gamma_ms = 0.0;
  tension.gamma_actin = 0.0;
  tension.contact_gap = 0.0;
  tension.contact_transition = 1e-6;
  tension.quadrature_order = 2;

  const Mesh<dim> mesh = make_ball<dim>(spec, Vec<dim>::Zero());
  verification::SystemCase<dim> drop;
  verification::add_body(drop, fixtures::body_at_rest<dim>("cell", mesh),
                         std::make_unique<CellFluidTerm<dim>>(0, mesh, fluid, density, hourglass_coefficient));
  auto tension_term = std::make_unique<TensionTerm<dim>>(0, mesh.face_sets.at("outer"), -1,
                                                         std::vector<typename Mesh<dim>::Face>{}, tension, density);
  const TensionTerm<dim>& tension_view = *tension_term;
  drop.terms.push_back(std::move(tension_term));
  SystemState<dim>& state = drop.state;
  ForceTerms<dim>& terms = drop.terms;

  IntegratorOptions options;  // automatic dt, 0.5 x the smallest critical step
  LeapfrogIntegrator<dim> integrator(state, terms, options);
  integrator.initialize();
  const BodyState<dim>& b = state.bodies[0];
  const double volume0 = measure<dim>(b.reference, b.reference.nodes, fluid.bulk_modulus).volume;

  // Rest: the mean element pressure, sampled every 20 steps (~20 ns, a tenth of the breathing
  // period), stays within 1e-5 of itself over 1 us (five breathing periods). The breathing
  // ringing is what decays slowest in p (amplitude rate ~1e6 1/s); what moves after it is a
  // slow viscous creep of the surface nodes towards a more regular polygon/polyhedron, which
  // changes p by < 1e-4 of itself over tens of microseconds and is quasi-static: the virial
  // balance holds through it.
  const verification::RestCriterion rest{1e-5, 1e-6, 60e-6, 20};
  const auto begin = std::chrono::steady_clock::now();
  const double rest_time =
      verification::step_to_rest(integrator, state, rest, [&] { return measure<dim>(b.reference, b.x, fluid.bulk_modulus).mean_pressure; });
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();

  const Pressure<dim> p = measure<dim>(b.reference, b.x, fluid.bulk_modulus);
  const double radius = dim == 2 ? std::sqrt(p.volume / pi) : std::cbrt(3.0 * p.volume / (4.0 * pi));
  const double laplace = (dim - 1) * tension.gamma_cm / radius;
  const double volume_pressure = -fluid.bulk_modulus * std::log(p.volume / volume0);
  const double surface_energy = tension_view.energy(state).stored;
  const double virial = (dim - 1.0) / dim * surface_energy / p.volume;
  const double isoperimetric = virial / laplace;  // the discrete surface's excess over a sphere
  const EnergyLedger& ledger = integrator.energies();

  std::printf("%s: %d elements, %zu outer faces, dt = %.4g s (binding %s), %lld steps, t = %.4g s, %.2f s wall\n",
              element_name, b.reference.element_count(), tension_view.cell_faces().size(), state.dt,
              integrator.binding_limit().mechanism.c_str(), state.step, state.time, seconds);
  std::printf("%s: at rest (p within %.0e of itself for %.0e s) from t = %.4g s; kinetic energy then %.3e of the"
              " tension energy\n",
              element_name, rest.band, rest.hold, rest_time, ledger.kinetic / surface_energy);
  std::printf("%s: R = %.6e m (r = %.1e m), V/V0 - 1 = %.4e; pressures: mean element %.6f Pa, from volume %.6f Pa,"
              " virial %.6f Pa, Laplace %.6f Pa\n",
              element_name, radius, spec.radius, p.volume / volume0 - 1.0, p.mean_pressure, volume_pressure, virial,
              laplace);
  std::printf("%s: errors vs Laplace: mean element %+.3e, from volume %+.3e; discrete isoperimetric ratio %.6f;"
              " ledger residual %.3e of scale\n",
              element_name, p.mean_pressure / laplace - 1.0, volume_pressure / laplace - 1.0, isoperimetric,
              ledger.residual / ledger.scale);

  std::string what(element_name);
  checks.absolute(what + " time to rest, s", rest_time > 0.0 ? rest_time : NAN, 0.0, rest.max_time,
                  "any time within the 60 us budget; NaN = never at rest");
  what = element_name;
  checks.relative(what + " mean element pressure vs (dim-1) gamma / R", p.mean_pressure, laplace, 1e-2,
                  "requirement; expected: the isoperimetric excess, 1.1e-3 (2D), 3.0e-3 (3D)");
  what = element_name;
  checks.relative(what + " -kappa ln(V/V0) vs (dim-1) gamma / R", volume_pressure, laplace, 1e-2,
                  "requirement; J_bar nearly uniform at rest, so as the mean element pressure");
  what = element_name;
  checks.relative(what + " mean element pressure vs virial (dim-1)/dim E_t / V", p.mean_pressure, virial, 1e-4,
                  "exact at rest; the ringing left at the rest criterion is < 1e-5 of p");
}

}  // namespace

int main() {
  // One thread: the bulk kernels fork a team several times per step, which for 1664 elements
  // gains little, and on a loaded machine the spinning team made this run 20x slower (238 s
  // against 12 s, measured); no term's result depends on the thread count, only the time.
  omp_set_num_threads(1);
  verification::Checks checks("laplace_pressure (free drop: cell fluid + gamma_cm, p = (dim - 1) gamma / R)");
  // Cube-sphere / square-disk O-grid of radius 5 um; core fraction 0.4 near the optimum of the
  // smallest element (mesh/generators.hpp), uniform shell layers.
  run_case<2>(checks, "quad4 disk", BallSpec{5e-6, 10, 5, 0.4, 1.0});
  run_case<3>(checks, "hex8 sphere", BallSpec{5e-6, 8, 3, 0.4, 1.0});
  return checks.exit_code();
}
