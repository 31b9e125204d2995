// Cost per element and step of the bulk force kernels on the paper-size meshes (Fan & Li,
// Sec. 3.1): SvkKernel on the substrate (m = 18, K = 9, T = 3, R = 20 um, H = 4.75 um,
// core_fraction 0.428; 2916 hex8) and CellFluidKernel with hourglass control on the cell
// (n = 10, L = 5, r = 5 um, core_fraction 0.358; 4000 hex8), and their 2D analogues, for 1 and
// 2 OpenMP threads. One iteration is one internal_forces call (element pass plus nodal
// gather); items = elements, so items_per_second is element-steps per second and the
// ns_per_element counter is its inverse in ns. Wall-clock time, since the work is threaded;
// on a loaded machine the 2-thread rows suffer most (a descheduled thread stalls the barrier).
#include "cell/fluid_kernel.hpp"
#include "mesh/generators.hpp"
#include "substrate/elastic_kernel.hpp"

#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <random>
#include <vector>

namespace cellspread {
namespace {

template <int dim>
Mesh<dim> paper_substrate_mesh() {
  return make_substrate<dim>({20e-6, 4.75e-6, 18, 9, 3, 0.428, 1.0});
}

template <int dim>
Mesh<dim> paper_cell_mesh() {
  Vec<dim> center = Vec<dim>::Zero();
  center[dim - 1] = 10e-6;
  return make_ball<dim>({5e-6, 10, 5, 0.358, 1.0}, center);
}

/// A deformed, moving state: every node displaced and given a velocity at random, so no
/// branch or cancellation makes the kernels cheaper than in a run.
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

/// Wall-clock time of the timed loop, read by report_per_element.
using Clock = std::chrono::steady_clock;

/// Sets items = elements per iteration (so items_per_second is element-steps per second) and
/// ns_per_element = wall time of the loop / (iterations x elements).
void report_per_element(benchmark::State& state, int element_count, Clock::duration loop_time) {
  const double element_steps = static_cast<double>(state.iterations()) * element_count;
  state.SetItemsProcessed(static_cast<int64_t>(element_steps));
  state.counters["elements"] = element_count;
  state.counters["ns_per_element"] = std::chrono::duration<double, std::nano>(loop_time).count() / element_steps;
}

/// The OpenMP team size state.range(0) for one benchmark, the previous one restored after (the
/// kernels build their thread split for the team they first see, so it is set before them).
class TeamSize {
 public:
  explicit TeamSize(const benchmark::State& state) : previous_(omp_get_max_threads()) {
    omp_set_num_threads(static_cast<int>(state.range(0)));
  }
  ~TeamSize() { omp_set_num_threads(previous_); }
  TeamSize(const TeamSize&) = delete;
  TeamSize& operator=(const TeamSize&) = delete;

 private:
  int previous_;
};

/// Times `pass` (one kernel call writing f) over the benchmark's iterations and reports it per
/// element (report_per_element).
template <int dim, typename Pass>
void time_per_element(benchmark::State& state, int element_count, std::vector<Vec<dim>>& f, Pass&& pass) {
  const auto start = Clock::now();
  for (auto _ : state) {
    pass();
    benchmark::DoNotOptimize(f.data());
    benchmark::ClobberMemory();
  }
  report_per_element(state, element_count, Clock::now() - start);
}

template <int dim>
void SvkKernelForces(benchmark::State& state) {
  const TeamSize team(state);
  const Mesh<dim> mesh = paper_substrate_mesh<dim>();
  SvkKernel<dim> kernel(mesh, svk_from_young_poisson(220e3, 0.493));
  const auto x = jittered<dim>(mesh.nodes, 0.05e-6, 1u);
  std::vector<Vec<dim>> f(x.size());
  time_per_element<dim>(state, mesh.element_count(), f, [&] { kernel.internal_forces(x, f); });
}

template <int dim>
void CellFluidKernelForces(benchmark::State& state) {
  const TeamSize team(state);
  const Mesh<dim> mesh = paper_cell_mesh<dim>();
  CellFluidKernel<dim> kernel(mesh, CellFluid{2.2e8, 1.0e-2}, 0.1);
  const auto x = jittered<dim>(mesh.nodes, 0.02e-6, 2u);
  const auto v = jittered<dim>(std::vector<Vec<dim>>(x.size(), Vec<dim>::Zero()), 1e-3, 3u);
  std::vector<Vec<dim>> f(x.size());
  time_per_element<dim>(state, mesh.element_count(), f, [&] { kernel.internal_forces(x, v, f); });
}

/// The implicit kick's operator apply (one conjugate-gradient iteration's element pass plus
/// nodal gather): viscous_forces_prepared after one prepare_viscous_operator, with the bulk's
/// Newmark tangent in the cache as in the fast settings (weight 1e-9 s).
template <int dim>
void CellFluidViscousApply(benchmark::State& state) {
  const TeamSize team(state);
  const Mesh<dim> mesh = paper_cell_mesh<dim>();
  CellFluidKernel<dim> kernel(mesh, CellFluid{1.71875e6, 1.0e-2}, 0.1);
  const auto x = jittered<dim>(mesh.nodes, 0.02e-6, 2u);
  const auto w = jittered<dim>(std::vector<Vec<dim>>(x.size(), Vec<dim>::Zero()), 1e-3, 3u);
  std::vector<Vec<dim>> diagonal(x.size());
  kernel.prepare_viscous_operator(x, diagonal, 1e-9);
  std::vector<Vec<dim>> f(x.size());
  time_per_element<dim>(state, mesh.element_count(), f, [&] { kernel.viscous_forces_prepared(w, f); });
}

/// The implicit substrate bulk's operator apply (time.implicit_substrate_bulk: one CG iteration
/// of the substrate's kick): volumetric_forces_prepared after one prepare_volumetric_operator at
/// a deformed state, weight theta dt of the fast settings' steps (1e-8 s).
template <int dim>
void SvkVolumetricApply(benchmark::State& state) {
  const TeamSize team(state);
  const Mesh<dim> mesh = paper_substrate_mesh<dim>();
  SvkKernel<dim> kernel(mesh, svk_from_young_poisson(220e3, 0.493));
  const auto x = jittered<dim>(mesh.nodes, 0.02e-6, 4u);
  const auto w = jittered<dim>(std::vector<Vec<dim>>(x.size(), Vec<dim>::Zero()), 1e-3, 5u);
  std::vector<Vec<dim>> diagonal(x.size());
  kernel.prepare_volumetric_operator(x, 1e-8, diagonal);
  std::vector<Vec<dim>> f(x.size());
  time_per_element<dim>(state, mesh.element_count(), f, [&] { kernel.volumetric_forces_prepared(w, f); });
}

BENCHMARK_TEMPLATE(SvkKernelForces, 2)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(SvkKernelForces, 3)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(CellFluidKernelForces, 2)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(CellFluidKernelForces, 3)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(CellFluidViscousApply, 3)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK_TEMPLATE(SvkVolumetricApply, 3)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();

}  // namespace
}  // namespace cellspread

BENCHMARK_MAIN();
