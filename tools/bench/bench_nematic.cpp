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
#include "cell/nematic_term.hpp"
#include "mesh/generators.hpp"

#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <limits>
#include <ctime>
#include <random>
#include <vector>

namespace cellspread {
namespace {

template <int dim>
Mesh<dim> paper_cell_mesh() {
  Vec<dim> center = Vec<dim>::Zero();
  center[dim - 1] = 10e-6;
  return make_ball<dim>({5e-6, 10, 5, 0.358, 1.0}, center);
}

/// Random perturbation of every entry, so no cancellation or branch makes the term cheaper
/// than in a run.
template <int dim>
std::vector<Vec<dim>> jittered(const std::vector<Vec<dim>>& base, double amplitude, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> jitter(-amplitude, amplitude);
  std::vector<Vec<dim>> values = base;
  for (auto& value : values) {
    for (int d = 0; d < dim; ++d) value[d] += jitter(random);
  }
  return values;
}

using Clock = std::chrono::steady_clock;

/// CPU time of the calling thread, ns.
double thread_cpu_ns() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e9 * static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec);
}

void report_per_element(benchmark::State& state, int element_count, Clock::duration loop_time, double cpu_ns) {
  const double element_steps = static_cast<double>(state.iterations()) * element_count;
  state.SetItemsProcessed(static_cast<int64_t>(element_steps));
  state.counters["elements"] = element_count;
  state.counters["ns_per_element"] = std::chrono::duration<double, std::nano>(loop_time).count() / element_steps;
  state.counters["cpu_ns_per_element"] = cpu_ns / element_steps;
}

enum class Part { forces, advance, step, substeps };

template <int dim, Part part>
void NematicBench(benchmark::State& state) {
  const int previous_threads = omp_get_max_threads();
  omp_set_num_threads(static_cast<int>(state.range(0)));
  const Mesh<dim> mesh = paper_cell_mesh<dim>();
  Vec<dim> center = Vec<dim>::Zero();
  center[dim - 1] = 10e-6;
  const NematicConstants constants{5.0e-8, 2.0, 2.0, 1.0e-4, 1.0e-4, 1.0e-5, 1.0};  // the paper's
  NematicTerm<dim> term(0, mesh, mesh.face_sets.at("outer"), constants,
                        jittered<dim>(NematicTerm<dim>::radial_director(mesh.nodes, center), 0.05, 4u));
  SystemState<dim> system;
  BodyState<dim> body;
  body.name = "cell";
  body.reference = mesh;
  body.x = jittered<dim>(mesh.nodes, 0.02e-6, 2u);
  body.v = jittered<dim>(std::vector<Vec<dim>>(mesh.nodes.size(), Vec<dim>::Zero()), 1e-3, 3u);
  system.bodies.push_back(body);
  BodyForces<dim> forces(1, std::vector<Vec<dim>>(mesh.nodes.size(), Vec<dim>::Zero()));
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
  omp_set_num_threads(previous_threads);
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
