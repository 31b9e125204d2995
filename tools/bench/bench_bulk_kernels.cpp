// Cost per element and step of the bulk force kernels on the paper-size meshes (Fan & Li,
// Sec. 3.1): SvkKernel on the substrate (m = 18, K = 9, T = 3, R = 20 um, H = 4.75 um,
// core_fraction 0.428; 2916 hex8) and CellFluidKernel with hourglass control on the cell
// (n = 10, L = 5, r = 5 um, core_fraction 0.358; 4000 hex8), and their 2D analogues, for 1 and
// 2 OpenMP threads. One iteration is one internal_forces call (element pass plus nodal
// gather); items = elements, so items_per_second is element-steps per second and the
// ns_per_element counter is its inverse in ns. Wall-clock time, since the work is threaded;
// on a loaded machine the 2-thread rows suffer most (a descheduled thread stalls the barrier).
#include "bench_fixtures.hpp"
#include "cell/fluid_kernel.hpp"
#include "substrate/elastic_kernel.hpp"

#include <benchmark/benchmark.h>

#include <vector>

namespace cellspread {
namespace {

using bench::KernelBench;
using bench::paper_cell_mesh;
using bench::paper_substrate_mesh;
using bench::random_field;

template <int dim>
void SvkKernelForces(benchmark::State& state) {
  KernelBench<dim> fixture(state, paper_substrate_mesh<dim>(), 0.05e-6, 1u);
  SvkKernel<dim> kernel(fixture.mesh, svk_from_young_poisson(220e3, 0.493));
  fixture.time(state, [&] { kernel.internal_forces(fixture.x, fixture.f); });
}

template <int dim>
void CellFluidKernelForces(benchmark::State& state) {
  KernelBench<dim> fixture(state, paper_cell_mesh<dim>(), 0.02e-6, 2u);
  CellFluidKernel<dim> kernel(fixture.mesh, CellFluid{2.2e8, 1.0e-2}, 0.1);
  const auto v = random_field<dim>(fixture.x.size(), 1e-3, 3u);
  fixture.time(state, [&] { kernel.internal_forces(fixture.x, v, fixture.f); });
}

/// The implicit kick's operator apply (one conjugate-gradient iteration's element pass plus
/// nodal gather): viscous_forces_prepared after one prepare_viscous_operator, with the bulk's
/// Newmark tangent in the cache as in the fast settings (weight 1e-9 s).
template <int dim>
void CellFluidViscousApply(benchmark::State& state) {
  KernelBench<dim> fixture(state, paper_cell_mesh<dim>(), 0.02e-6, 2u);
  CellFluidKernel<dim> kernel(fixture.mesh, CellFluid{1.71875e6, 1.0e-2}, 0.1);
  const auto w = random_field<dim>(fixture.x.size(), 1e-3, 3u);
  std::vector<Vec<dim>> diagonal(fixture.x.size());
  kernel.prepare_viscous_operator(fixture.x, diagonal, 1e-9);
  fixture.time(state, [&] { kernel.viscous_forces_prepared(w, fixture.f); });
}

/// The implicit substrate bulk's operator apply (time.implicit_substrate_bulk: one CG iteration
/// of the substrate's kick): volumetric_forces_prepared after one prepare_volumetric_operator at
/// a deformed state, weight theta dt of the fast settings' steps (1e-8 s).
template <int dim>
void SvkVolumetricApply(benchmark::State& state) {
  KernelBench<dim> fixture(state, paper_substrate_mesh<dim>(), 0.02e-6, 4u);
  SvkKernel<dim> kernel(fixture.mesh, svk_from_young_poisson(220e3, 0.493));
  const auto w = random_field<dim>(fixture.x.size(), 1e-3, 5u);
  std::vector<Vec<dim>> diagonal(fixture.x.size());
  kernel.prepare_volumetric_operator(fixture.x, 1e-8, diagonal);
  fixture.time(state, [&] { kernel.volumetric_forces_prepared(w, fixture.f); });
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
