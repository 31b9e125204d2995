#pragma once
// Shared set-up of the Google Benchmark programs: the paper-size meshes (Fan & Li, Sec. 3.1),
// the OpenMP team of a benchmark's first argument, random states (tests/helpers/jitter.hpp),
// and the per-element report (items = elements, so items_per_second is element-steps per
// second and ns_per_element its inverse in ns, from the wall-clock time of the timed loop).
// Header-only.

#include "helpers/jitter.hpp"
#include "mesh/generators.hpp"

#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <cstdint>
#include <ctime>
#include <optional>
#include <utility>
#include <vector>

namespace cellspread::bench {

using fixtures::jittered;
using fixtures::random_field;

/// The paper's substrate: m = 18, K = 9, T = 3, R = 20 um, H = 4.75 um, core_fraction 0.428
/// (2916 hex8 in 3D).
template <int dim>
Mesh<dim> paper_substrate_mesh() {
  return make_substrate<dim>({20e-6, 4.75e-6, 18, 9, 3, 0.428, 1.0});
}

/// Centre of the paper's cell: 10 um up the last axis.
template <int dim>
Vec<dim> paper_cell_center() {
  Vec<dim> center = Vec<dim>::Zero();
  center[dim - 1] = 10e-6;
  return center;
}

/// The paper's cell: cube-sphere n = 10, L = 5, r = 5 um, core_fraction 0.358 of the calibrated
/// preset (4000 hex8 / 4341 nodes in 3D), at paper_cell_center.
template <int dim>
Mesh<dim> paper_cell_mesh() {
  return make_ball<dim>({5e-6, 10, 5, 0.358, 1.0}, paper_cell_center<dim>());
}

/// Wall-clock time of the timed loop, read by report_per_element.
using Clock = std::chrono::steady_clock;

/// CPU time of the calling thread, ns.
inline double thread_cpu_ns() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e9 * static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec);
}

/// Sets items = elements per iteration (so items_per_second is element-steps per second),
/// ns_per_element = wall time of the loop / (iterations x elements) and, when the CPU time of
/// the measuring thread `cpu_ns` is given, cpu_ns_per_element likewise.
inline void report_per_element(benchmark::State& state, int element_count, Clock::duration loop_time,
                               std::optional<double> cpu_ns = std::nullopt) {
  const double element_steps = static_cast<double>(state.iterations()) * element_count;
  state.SetItemsProcessed(static_cast<int64_t>(element_steps));
  state.counters["elements"] = element_count;
  state.counters["ns_per_element"] = std::chrono::duration<double, std::nano>(loop_time).count() / element_steps;
  if (cpu_ns) state.counters["cpu_ns_per_element"] = *cpu_ns / element_steps;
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

/// What a kernel benchmark needs besides its kernel: the team (first, so that the kernel built
/// after sees it), the mesh, a deformed state x (every node displaced at random by up to
/// `amplitude`, seed `seed`: no branch or cancellation makes the kernel cheaper than in a run)
/// and the force buffer f.
template <int dim>
struct KernelBench {
  KernelBench(const benchmark::State& state, Mesh<dim> the_mesh, double amplitude, unsigned seed)
      : team(state), mesh(std::move(the_mesh)), x(jittered<dim>(mesh.nodes, amplitude, seed)), f(x.size()) {}

  /// Times `pass` (one kernel call writing f) over the benchmark's iterations and reports it
  /// per element (report_per_element).
  template <typename Pass>
  void time(benchmark::State& state, Pass&& pass) {
    const auto start = Clock::now();
    for (auto _ : state) {
      pass();
      benchmark::DoNotOptimize(f.data());
      benchmark::ClobberMemory();
    }
    report_per_element(state, mesh.element_count(), Clock::now() - start);
  }

  const TeamSize team;
  const Mesh<dim> mesh;
  const std::vector<Vec<dim>> x;
  std::vector<Vec<dim>> f;
};

}  // namespace cellspread::bench
