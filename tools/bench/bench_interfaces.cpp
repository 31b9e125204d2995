// Cost of the interface terms per surface quadrature point and its growth with the surface:
// the tension term (Eq. 13, 24, 32-42: cell faces and the substrate's top, contact weights,
// the covered area) and the coarse-grained adhesion (Eq. 9-12: pair search with a skin, the
// surface-surface double integral within the cutoff) on the calibrated 3D scene
// (studies/presets/paper-calibrated.toml), the cell a sphere 0.3 um above the substrate, at
// cube-sphere cores n = 6, 8, 10 (the paper's), 14 with shells n / 2 and the substrate's
// O-grid refined alongside (core 1.8 n, rings 0.9 n): refinement at fixed geometry (second
// argument 0), and growth at fixed element size (second argument 1: the cell's radius 5 um x
// n / 10 and the substrate's 20 um x n / 10, so n = 14 and 20 double and quadruple the
// surfaces of n = 10). Under refinement the adhesion's pairs grow as n^4: the cutoff is a
// fixed length (5 sigma0), so the points within it of each point grow as n^2.
//
// One iteration is one add_forces call; the positions alternate between the initial ones and
// a copy moved by 1e-12 m (inside the skin: no list rebuild, but no caching either).
// Counters: quadrature points of the cell's outer surface (faces x order^2), of the substrate's
// top, ns per cell-surface point, and for the adhesion the point pairs inside the cutoff and
// ns per pair (AdhesionFarField, the fast settings' far field: kernel evaluations, point pairs
// and centre pairs). One thread (the figures of BENCHMARKS.md); OMP_NUM_THREADS sets others.
#include "adhesion/adhesion_term.hpp"
#include "params/study.hpp"
#include "scene/dynamics.hpp"

#include <benchmark/benchmark.h>

#include <chrono>
#include <stdexcept>
#include <string>
#include <vector>

namespace cellspread {
namespace {

Scene<3> contact_scene(int core, bool grow, double far_field_sigma0 = 0.0) {
  const double scale = grow ? core / 10.0 : 1.0;
  std::vector<std::string> overrides = {
      "cell.radius=" + std::to_string(5e-6 * scale),
      "substrate.radius=" + std::to_string(20e-6 * scale),
      "mesh.cell_core_cells=" + std::to_string(core),
      "mesh.cell_shell_layers=" + std::to_string(core / 2),
      "mesh.substrate_core_cells=" + std::to_string(core * 9 / 5),
      "mesh.substrate_ring_layers=" + std::to_string(core * 9 / 10),
      "cell.initial_gap=0.3e-6",
      "nematic.enabled=false",
      "time.t_end=1e-9",
      "interface.actin_on_time=0",
      "adhesion.far_field_sigma0=" + std::to_string(far_field_sigma0),
  };
  const Study study = load_study("embedded:presets/paper-calibrated.toml", overrides);
  return build_scene<3>(study.parameters);
}

ForceTerm<3>& term_named(Scene<3>& scene, const std::string& name) {
  for (auto& term : scene.terms) {
    if (term->name() == name) return *term;
  }
  throw std::runtime_error("no term " + name);
}

void InterfaceTerm(benchmark::State& state, const std::string& name, double far_field_sigma0 = 0.0) {
  const int core = static_cast<int>(state.range(0));
  Scene<3> scene = contact_scene(core, state.range(1) != 0, far_field_sigma0);
  ForceTerm<3>& term = term_named(scene, name);
  SystemState<3> moved = scene.state;
  for (auto& body : moved.bodies) {
    for (auto& x : body.x) x[0] += 1e-12;
  }
  BodyForces<3> forces(scene.state.bodies.size());
  for (std::size_t b = 0; b < forces.size(); ++b) forces[b].assign(scene.state.bodies[b].x.size(), Vec<3>::Zero());

  const int order = 2;  // interface.quadrature_order and adhesion.quadrature_order default
  const double cell_points = static_cast<double>(scene.state.bodies[0].reference.face_sets.at("outer").size()) * order * order;
  const double substrate_points = static_cast<double>(scene.state.bodies[1].reference.face_sets.at("top").size()) * order * order;

  long long calls = 0;
  const auto start = std::chrono::steady_clock::now();
  for (auto _ : state) {
    term.add_forces((calls++ % 2 == 0) ? scene.state : moved, forces);
    benchmark::DoNotOptimize(forces[0][0]);
  }
  const double ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - start).count();
  state.counters["cell_points"] = cell_points;
  state.counters["substrate_points"] = substrate_points;
  state.counters["ns_per_cell_point"] = ns / (static_cast<double>(calls) * cell_points);
  if (const auto* adhesion = dynamic_cast<const AdhesionTerm<3>*>(&term)) {
    const double pairs = static_cast<double>(adhesion->point_pairs_in_range());
    state.counters["point_pairs"] = pairs;
    state.counters["ns_per_pair"] = pairs > 0 ? ns / (static_cast<double>(calls) * pairs) : 0.0;
  }
}

void Tension(benchmark::State& state) { InterfaceTerm(state, "interface_tension"); }
void Adhesion(benchmark::State& state) { InterfaceTerm(state, "adhesion"); }
/// The fast settings' far field (adhesion.far_field_sigma0 = 3: centre pairs beyond 3.75 sigma0).
void AdhesionFarField(benchmark::State& state) { InterfaceTerm(state, "adhesion", 3.0); }

void sizes(benchmark::internal::Benchmark* b) {
  for (const int core : {6, 8, 10, 14}) b->Args({core, 0});
  for (const int core : {14, 20}) b->Args({core, 1});
  b->Unit(benchmark::kMicrosecond)->UseRealTime();
}

BENCHMARK(Tension)->Apply(sizes);
BENCHMARK(Adhesion)->Apply(sizes);
BENCHMARK(AdhesionFarField)->Args({10, 0})->Args({14, 0})->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace cellspread

BENCHMARK_MAIN();
