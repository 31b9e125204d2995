// Cost per element and step of the nematic term (core/cell/nematic_term.hpp) on the paper's
// cell mesh (Fan & Li, Sec. 3.1: cube-sphere n = 10, L = 5, r = 5 um, 4000 hex8 / 4341 nodes;
// core_fraction 0.358 of the calibrated preset), and the 2D analogue, for 1 and 2 OpenMP
// threads. Three rows per case:
//   NematicForces   add_forces: the Laplacian pass (K h, M), s = -eta lap h, the stress pass
//                   and the nodal gather (one call per step);
//   NematicAdvance  advance: midpoint geometry, the Laplacian + velocity-gradient pass, the
//                   nodal update with the Cayley rotation and the surface normals;
//   NematicStep     both, i.e. what the director adds to one time step.
//   NematicSubsteps one step (advance, then add_forces) with nematic.max_substeps = 8 and dt
//                   sized so that advance() takes `substeps` director substeps (1 = the
//                   NematicStep row): the cost of each substep after the first.
// items = elements, so items_per_second is element-steps per second and ns_per_element its
// inverse in ns. Wall-clock time, since the work is threaded; cpu_ns_per_element is the CPU
// time of the measuring (main) thread per element-step, the figure to compare on a loaded
// machine.
#include "helpers/bodies.hpp"
#include "bench_fixtures.hpp"
#include "cell/nematic_term.hpp"

#include <benchmark/benchmark.h>

#include <limits>

namespace cellspread {
namespace {

using bench::Clock;
using bench::jittered;
using bench::paper_cell_center;
using bench::paper_cell_mesh;
using bench::random_field;
using bench::report_per_element;
using bench::TeamSize;
using bench::thread_cpu_ns;

enum class Part { forces, advance, step, substeps };

/// The term on a deformed, moving cell with a perturbed radial director (random perturbations
/// of every entry, so no cancellation or branch makes the term cheaper than in a run).
template <int dim, Part part>
void NematicBench(benchmark::State& state) {
  const TeamSize team(state);
  const Mesh<dim> mesh = paper_cell_mesh<dim>();
  const Vec<dim> center = paper_cell_center<dim>();
  const NematicParams constants;  // the paper's (params/parameters.hpp defaults)
  NematicTerm<dim> term(0, mesh, mesh.face_sets.at("outer"), constants,
                        jittered<dim>(NematicTerm<dim>::radial_director(mesh.nodes, center), 0.05, 4u));
  SystemState<dim> system = fixtures::single_body(mesh);
  system.bodies[0].x = jittered<dim>(mesh.nodes, 0.02e-6, 2u);
  system.bodies[0].v = random_field<dim>(mesh.nodes.size(), 1e-3, 3u);
  BodyForces<dim> forces = fixtures::zero_forces(system);
  // dt = 0: the same state every iteration (the director does not drift away from the
  // measured configuration); the arithmetic does not depend on dt.
  double dt = 0.0;
  if constexpr (part == Part::substeps) {
    // dt = (substeps - 1/2) x the substep size: advance() takes exactly `substeps` substeps
    // (x fixed, so the director relaxes stably at the substep size).
    term.set_max_substeps(8);
    double limit = std::numeric_limits<double>::infinity();
    for (const StepLimit& l : term.step_limits(system)) {
      if (l.mechanism == "director_diffusion_substepped") limit = l.dt / 8.0;  // K x fraction x limit
    }
    dt = (static_cast<double>(state.range(1)) - 0.5) * limit;
    term.add_forces(system, forces);
  }
  const auto start = Clock::now();
  const double cpu_start = thread_cpu_ns();
  for (auto _ : state) {
    if constexpr (part != Part::forces) term.advance(system, dt);
    if constexpr (part != Part::advance) term.add_forces(system, forces);
    benchmark::DoNotOptimize(forces[0].data());
    benchmark::DoNotOptimize(term.director().data());
    benchmark::ClobberMemory();
  }
  const double cpu_ns = thread_cpu_ns() - cpu_start;
  report_per_element(state, mesh.element_count(), Clock::now() - start, cpu_ns);
  if constexpr (part == Part::substeps) state.counters["substeps_taken"] = term.last_substeps();
}

BENCHMARK_TEMPLATE(NematicBench, 2, Part::forces)->Name("NematicForces<2>")->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(NematicBench, 2, Part::advance)->Name("NematicAdvance<2>")->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(NematicBench, 2, Part::step)->Name("NematicStep<2>")->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(NematicBench, 3, Part::forces)->Name("NematicForces<3>")->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(NematicBench, 3, Part::advance)->Name("NematicAdvance<3>")->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(NematicBench, 3, Part::step)->Name("NematicStep<3>")->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(NematicBench, 3, Part::substeps)
    ->Name("NematicSubsteps<3>")
    ->ArgNames({"threads", "substeps"})
    ->ArgsProduct({{1, 2}, {1, 2, 3, 4, 8}})
    ->UseRealTime();

}  // namespace
}  // namespace cellspread

BENCHMARK_MAIN();
