// Verification: two parallel flat plates held together by adhesion alone settle at the
// flat-gap equilibrium of the cutoff surface kernel (adhesion/adhesion_term.hpp, the exact
// surface form of Eq. 7, which on flat facing surfaces gives the traction of Eq. 9/12), quad4
// (plane strain) and hex8; and the adhesive forces on the two bodies sum to zero.
//
// Scene (vertical axis last). A "cell" plate of width W and thickness H_c = rc + s0 rests at
// the initial gap 1.1 g* above a "substrate" plate of thickness 2 s0 that is wider by
// M = rc + s0 on every side and fixed at its bottom face. Both are St. Venant-Kirchhoff solids
// (E = 1 MPa, nu = 0.3, rho = 1000 kg/m^3; the cell fluid would flow sideways under the
// adhesion's edge pull, at w / mu ~ 1 m/s); no tension, no other force. Why these choices:
//  - the cell's top face is farther than rc from the substrate, so the plate acts on the
//    substrate like a half-space (with a thinner plate its top face, n . n = +1, would
//    subtract the energy of the half-space beyond it and shift the gap);
//  - the substrate top extends more than rc past the cell, so every point of the cell's
//    bottom sees a full plane; the substrate's own edges lie outside the range;
//  - the lateral sides of both plates are on rollers (mirror planes, as in a periodic array of
//    plates). Free sides matter: the contact line pulls the cell's bottom edge outward with w
//    per unit length, a moment w H_c / 2 that bends the plate on its adhesive foundation; with
//    free sides the hex8 centre gap came out -3.7e-3 below g_c instead of +1.2e-3 above it;
//  - the gap is measured at the centre, more than rc from the plate's edges.
// Damping. A mass-proportional damping f = -c m v (written below) on both bodies: it damps the
// rigid mode of the cell on the adhesion spring. c = sqrt(k / (rho H_c)), the rigid mode's
// frequency (damping ratio 1/2); every underdamped mode then decays at c/2, and the run lasts
// 30 / c (e^-15 of the start).
// Adhesion: s0 = 1 um, beta_c = beta_s = 1e18 /m^3 and eps with w = 0.01 J/m^2; rc = 4 s0
// (2D), 3 s0 (3D, for run time); skin 0.3 s0; two Gauss points per face direction on faces of
// 0.5 s0.
//
// Expected. The continuum equilibrium of the cutoff kernel g_c (zero of
// flat_traction_with_cutoff, the reference of the sharp check) lies +4.5e-4 (rc = 4 s0) and
// +1.4e-3 (rc = 3 s0) above g* = 15^(-1/6) s0 of the uncut law. The face quadrature moves the
// discrete equilibrium by about +1e-3 more (lattice sums of a kernel varying on the scale g*
// over points 0.2-0.3 s0 apart; zero of the force on the centre node of rigid plates: +9.5e-4
// in 2D, +1.9e-3 in 3D; order 1 or faces of 1 s0 give 1.4-3 percent). The requirement is 1
// percent of both g_c and g*.

#include "helpers/bodies.hpp"
#include "adhesion/adhesion_term.hpp"
#include "adhesion/surface_energy_kernel.hpp"
#include "cell/fluid_term.hpp"
#include "check.hpp"
#include "mesh/box.hpp"
#include "solver/leapfrog_integrator.hpp"
#include "substrate/elastic_term.hpp"
#include "substrate/svk_law.hpp"

#include <omp.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double s0 = 1.0e-6;  // m

/// Mass-proportional damping f_i = -c m_i v_i on the listed bodies: dissipation sum c m v^2,
/// explicit limit dt < 2 / c (the kick multiplies v by 1 - c dt).
template <int dim>
class MassDamping final : public ForceTerm<dim> {
 public:
  MassDamping(std::vector<int> bodies, double rate) : bodies_(std::move(bodies)), rate_(rate) {}
  std::string name() const override { return "mass_damping"; }
  void add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) override {
    for (const int b : bodies_) {
      const BodyState<dim>& body = state.bodies[b];
      for (std::size_t i = 0; i < body.x.size(); ++i) forces[b][i] -= (rate_ * body.mass[i]) * body.v[i];
    }
  }
  std::vector<StepLimit> step_limits(const SystemState<dim>&) const override {
    return {StepLimit{"mass_damping", 2.0 / rate_, -1, -1}};
  }
  TermEnergy energy(const SystemState<dim>& state) const override {
    double rate = 0.0;
    for (const int b : bodies_) {
      const BodyState<dim>& body = state.bodies[b];
      for (std::size_t i = 0; i < body.x.size(); ++i) rate += rate_ * body.mass[i] * body.v[i].squaredNorm();
    }
    return {0.0, rate};
  }

 private:
  std::vector<int> bodies_;
  double rate_;  // c, 1/s
};

/// The law with w = (pi/8) 15^(1/3) b1 b2 eps s0^4 = 0.01 J/m^2.
FlatGapLaw plate_law() {
  const double beta = 1.0e18;
  const double eps = 0.01 / (std::numbers::pi / 8.0 * std::cbrt(15.0) * beta * beta * std::pow(s0, 4.0));
  return {beta, beta, {eps, s0}};
}

template <int dim>
int nearest_node(const Mesh<dim>& mesh, const Vec<dim>& target) {
  int best = -1;
  double best_distance = std::numeric_limits<double>::infinity();
  for (int i = 0; i < mesh.node_count(); ++i) {
    const double distance = (mesh.nodes[i] - target).norm();
    if (distance < best_distance) {
      best_distance = distance;
      best = i;
    }
  }
  return best;
}

template <int dim>
void run_case(verification::Checks& checks, const char* element_name, double width, double cutoff) {
  constexpr int up = dim - 1;
  const FlatGapLaw law = plate_law();
  const double h = 0.5 * s0;  // lateral face size
  const double skin = 0.3 * s0;
  const double margin = cutoff + s0;
  const double cell_height = cutoff + s0;
  const double substrate_height = 2.0 * s0;
  const double g_star = flat_equilibrium_gap(law);
  const double g_cut = flat_equilibrium_gap_with_cutoff(law, cutoff, dim);
  const double gap0 = 1.1 * g_star;
  const double density = 1000.0;
  const SvkMaterial material = svk_from_young_poisson(1.0e6, 0.3);

  Vec<dim> lower = Vec<dim>::Zero(), upper = Vec<dim>::Constant(width);
  lower[up] = gap0;
  upper[up] = gap0 + cell_height;
  std::array<int, dim> cells;
  cells.fill(static_cast<int>(std::lround(width / h)));
  cells[up] = static_cast<int>(std::lround(cell_height / s0));
  Mesh<dim> cell = make_box<dim>(lower, upper, cells);
  Vec<dim> sub_lower = Vec<dim>::Constant(-margin), sub_upper = Vec<dim>::Constant(width + margin);
  sub_lower[up] = -substrate_height;
  sub_upper[up] = 0.0;
  std::array<int, dim> sub_cells;
  sub_cells.fill(static_cast<int>(std::lround((width + 2.0 * margin) / h)));
  sub_cells[up] = static_cast<int>(std::lround(substrate_height / s0));
  Mesh<dim> substrate = make_box<dim>(sub_lower, sub_upper, sub_cells);

  Vec<dim> centre = Vec<dim>::Constant(0.5 * width);
  centre[up] = gap0;
  const int cell_probe = nearest_node(cell, centre);
  centre[up] = 0.0;
  const int substrate_probe = nearest_node(substrate, centre);

  std::vector<typename Mesh<dim>::Face> outer;
  for (const auto& [name, faces] : cell.face_sets) outer.insert(outer.end(), faces.begin(), faces.end());
  const char* top = dim == 2 ? "y+" : "z+";
  const char* bottom = dim == 2 ? "y-" : "z-";

  ForceTerms<dim> terms;
  SystemState<dim> state;
  auto cell_elastic = std::make_unique<SubstrateElasticTerm<dim>>(0, cell, material, density);
  auto substrate_elastic = std::make_unique<SubstrateElasticTerm<dim>>(1, substrate, material, density);
  state.bodies.push_back(fixtures::body_at_rest<dim>("cell", cell, cell_elastic->lumped_masses()));
  state.bodies.push_back(fixtures::body_at_rest<dim>("substrate", substrate, substrate_elastic->lumped_masses()));
  for (const int node : substrate.node_sets.at(bottom)) state.bodies[1].fixed[node] = kAllComponents;
  // Rollers on the lateral sides of both plates: each side keeps its in-plane normal
  // coordinate, a mirror plane as in a periodic array of plates.
  const char* sides[2][2] = {{"x-", "x+"}, {"y-", "y+"}};
  for (int axis = 0; axis < dim - 1; ++axis) {
    for (const char* side : sides[axis]) {
      for (const int node : cell.node_sets.at(side)) state.bodies[0].fixed[node] |= 1u << axis;
      for (const int node : substrate.node_sets.at(side)) state.bodies[1].fixed[node] |= 1u << axis;
    }
  }

  auto adhesion = std::make_unique<AdhesionTerm<dim>>(0, 1, outer, substrate.face_sets.at(top), law, cutoff, skin, 2);
  AdhesionTerm<dim>* adhesion_term = adhesion.get();
  const double k = flat_stiffness_at_equilibrium(law);
  const double damping = std::sqrt(k / (density * cell_height));
  terms.push_back(std::move(cell_elastic));
  terms.push_back(std::move(substrate_elastic));
  terms.push_back(std::move(adhesion));
  terms.push_back(std::make_unique<MassDamping<dim>>(std::vector<int>{0, 1}, damping));

  IntegratorOptions options;  // automatic dt: 0.5 x the smallest critical step
  LeapfrogIntegrator<dim> integrator(state, terms, options);
  integrator.initialize();
  const double dt0 = state.dt;
  const auto gap_at_centre = [&] {
    return state.bodies[0].x[cell_probe][up] - state.bodies[1].x[substrate_probe][up];
  };
  const double end_time = 30.0 / damping;
  double gap_at_90_percent = 0.0;
  double smallest_gap = gap0;
  const auto begin = std::chrono::steady_clock::now();
  while (state.time < end_time) {
    integrator.step();
    smallest_gap = std::min(smallest_gap, gap_at_centre());
    if (gap_at_90_percent == 0.0 && state.time >= 0.9 * end_time) gap_at_90_percent = gap_at_centre();
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  const double gap = gap_at_centre();

  // The adhesive forces alone at the final state.
  BodyForces<dim> forces(2);
  forces[0].assign(state.bodies[0].x.size(), Vec<dim>::Zero());
  forces[1].assign(state.bodies[1].x.size(), Vec<dim>::Zero());
  adhesion_term->add_forces(state, forces);
  Vec<dim> on_cell = Vec<dim>::Zero(), on_substrate = Vec<dim>::Zero();
  double magnitude = 0.0;
  for (const auto& f : forces[0]) {
    on_cell += f;
    magnitude += f.norm();
  }
  for (const auto& f : forces[1]) {
    on_substrate += f;
    magnitude += f.norm();
  }

  const EnergyLedger& ledger = integrator.energies();
  std::printf("%s: W = %.3g s0, rc = %.3g s0, %d + %d nodes, %d face pairs, %lld point pairs in range, "
              "%lld list builds\n",
              element_name, width / s0, cutoff / s0, cell.node_count(), substrate.node_count(),
              adhesion_term->pair_search().pair_count(), adhesion_term->point_pairs_in_range(),
              adhesion_term->pair_search().build_count());
  std::printf("%s: dt = %.4g s (binding %s), c = %.4g 1/s, %lld steps to %.4g s, %.2f s (%.2f ms/step)\n", element_name,
              dt0, integrator.binding_limit().mechanism.c_str(), damping, state.step, state.time, seconds,
              1e3 * seconds / state.step);
  std::printf("%s: g* = %.9e m, g_c (cutoff) = %.9e m (%+.3e), centre gap %.9e m: %+.3e vs g_c, %+.3e vs g*; "
              "smallest %.4f g*\n",
              element_name, g_star, g_cut, g_cut / g_star - 1.0, gap, gap / g_cut - 1.0, gap / g_star - 1.0,
              smallest_gap / g_star);
  std::printf("%s: ledger: kinetic %.3e J, stored %.6e J (adhesion %.6e J), dissipated %.6e J, residual %.3e J\n",
              element_name, ledger.kinetic, ledger.stored, ledger.stored_by_term[2], ledger.dissipated, ledger.residual);

  std::string what(element_name);
  checks.relative(what + " centre gap vs g_c (zero of cutoff traction)", gap, g_cut, 1e-2,
                  "requirement; face quadrature error expected ~1e-3");
  what = element_name;
  checks.relative(what + " centre gap vs g_c, sharp", gap, g_cut, 3e-3,
                  "face quadrature +1e-3 to +2e-3 (rigid plates), plus settling below 1e-4");
  what = element_name;
  checks.relative(what + " centre gap vs g* = 15^(-1/6) s0", gap, g_star, 1e-2,
                  "requirement; the cutoff moves g_c by 4.5e-4 (rc 4 s0) / 1.4e-3 (rc 3 s0)");
  what = element_name;
  checks.absolute(what + " gap change over the last 10 percent / g*", std::fabs(gap - gap_at_90_percent) / g_star, 0.0,
                  1e-4, "settled: the slowest mode has decayed by e^-15 at the end");
  what = element_name;
  checks.absolute(what + " |sum adhesive forces| / sum |forces|", (on_cell + on_substrate).norm() / magnitude, 0.0,
                  1e-13, "translation invariance of the discrete energy: round-off only");
  what = element_name;
  checks.absolute(what + " |ledger residual| / dissipated", std::fabs(ledger.residual) / ledger.dissipated, 0.0, 0.05,
                  "leapfrog energy balance with a rectangle-rule dissipation: first order in c dt");
}

}  // namespace

int main() {
  // One thread: the run time stays predictable on a loaded machine, and the adhesion term's
  // results do not depend on the thread count (adhesion/adhesion_term.hpp).
  omp_set_num_threads(1);
  verification::Checks checks("adhesion_flat_pair_equilibrium (flat plates under the surface form of Eq. 7)");
  run_case<2>(checks, "quad4", 24.0 * s0, 4.0 * s0);
  run_case<3>(checks, "hex8", 10.0 * s0, 3.0 * s0);
  return checks.exit_code();
}
