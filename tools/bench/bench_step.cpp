// Cost of one explicit step of the paper-resolution spreading scene with all physics (Fan & Li,
// Sec. 3.1: cell 4000 hex8 cube-sphere, substrate 2916 hex8; studies/presets/paper-calibrated.toml
// with the actin switch on from t = 0, so tensions, adhesion and the director all work), and
// of each term's parts on that scene's state, for 1 and 2 OpenMP threads.
//   FullStep           LeapfrogIntegrator::step() (drift, advance, forces, ledger, checks);
//                      counter heap_allocations_per_step: operator new calls inside the loop
//                      (must be 0);
//   TermForces/<term>  one term's add_forces;
//   TermEvaluate/<term> add_forces_and_evaluate, what the integrator calls each step (forces,
//                      energy and inversion check, fused where the term can);
//   TermEnergy/<term>  one term's energy();
//   TermInversion/<term>, TermAdvance/<term>: inverted_element(), advance().
// The scene is built once per thread count and advanced 20 steps first, so the measured state
// is a real one (contact forming, director moving). Wall-clock time, since the work is threaded.
#include "adhesion/adhesion_term.hpp"
#include "params/study.hpp"
#include "scene/dynamics.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <benchmark/benchmark.h>
#include <omp.h>

#include <atomic>
#include <cstdlib>
#include <map>
#include <memory>
#include <new>
#include <string>

namespace {

/// Heap allocations since program start (every operator new below counts here).
std::atomic<long long>& allocation_count() {
  static std::atomic<long long> count{0};
  return count;
}

}  // namespace

// Counting global allocator: the benchmark checks that a step allocates nothing.
void* operator new(std::size_t size) {
  allocation_count().fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace cellspread {
namespace {

/// The paper scene, started and advanced a few steps, with its integrator.
struct PaperScene {
  Scene<3> scene;
  std::unique_ptr<LeapfrogIntegrator<3>> integrator;
  int element_count = 0;
};

PaperScene& paper_scene(int threads) {
  // One scene per thread count, built on first use (function-local: no file-scope state).
  static std::map<int, std::unique_ptr<PaperScene>> scenes;
  auto& slot = scenes[threads];
  if (!slot) {
    omp_set_num_threads(threads);
    const auto study = load_study(std::string(CELLSPREAD_SOURCE_DIR) + "/studies/presets/paper-calibrated.toml",
                                  {"time.t_end=1e-6", "interface.actin_on_time=0"});
    slot = std::make_unique<PaperScene>();
    slot->scene = build_scene<3>(study.parameters);
    IntegratorOptions options;
    options.fixed_dt = study.parameters.time.dt;
    slot->integrator = std::make_unique<LeapfrogIntegrator<3>>(slot->scene.state, slot->scene.terms, options);
    slot->integrator->initialize();
    for (int n = 0; n < 20; ++n) slot->integrator->step();
    for (const auto& body : slot->scene.state.bodies) slot->element_count += body.reference.element_count();
  }
  return *slot;
}

void FullStep(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  PaperScene& paper = paper_scene(threads);
  omp_set_num_threads(threads);
  const long long allocations_before = allocation_count().load();
  for (auto _ : state) {
    paper.integrator->step();
    benchmark::ClobberMemory();
  }
  const long long allocations = allocation_count().load() - allocations_before;
  state.counters["heap_allocations_per_step"] = static_cast<double>(allocations) / state.iterations();
  // Rates inverted: seconds per (iterations / N), i.e. N x the time of one step.
  const auto per = benchmark::Counter::kIsRate | benchmark::Counter::kInvert;
  state.counters["ms_per_step"] = benchmark::Counter(1e-3 * state.iterations(), per);
  state.counters["paper_run_s"] = benchmark::Counter(state.iterations() / 128000.0, per);  // 128,000 steps
  state.counters["elements"] = paper.element_count;
  for (const auto& term : paper.scene.terms) {
    if (const auto* adhesion = dynamic_cast<const AdhesionTerm<3>*>(term.get())) {
      state.counters["adhesion_point_pairs"] = static_cast<double>(adhesion->point_pairs_in_range());
    }
  }
}

enum class Part { forces, evaluate, energy, inversion, advance };

template <Part part>
void TermPart(benchmark::State& state, int term_index) {
  const int threads = static_cast<int>(state.range(0));
  PaperScene& paper = paper_scene(threads);
  omp_set_num_threads(threads);
  ForceTerm<3>& term = *paper.scene.terms[term_index];
  SystemState<3>& system = paper.scene.state;
  BodyForces<3> forces = paper.integrator->forces();
  // Saved so the director (advance) stays at the measured state.
  const TermStateArrays saved = term.internal_state();
  double sink = 0.0;
  for (auto _ : state) {
    if constexpr (part == Part::forces) term.add_forces(system, forces);
    if constexpr (part == Part::evaluate) sink += term.add_forces_and_evaluate(system, forces).energy.stored;
    if constexpr (part == Part::energy) sink += term.energy(system).stored;
    if constexpr (part == Part::inversion) sink += term.inverted_element(system).has_value() ? 1.0 : 0.0;
    if constexpr (part == Part::advance) term.advance(system, 0.0);
    benchmark::DoNotOptimize(sink);
    benchmark::ClobberMemory();
  }
  term.restore_internal_state(saved);
  if constexpr (part == Part::forces || part == Part::evaluate) paper.integrator->step();  // forces again consistent with the state
  state.counters["us_per_call"] =
      benchmark::Counter(1e-6 * state.iterations(), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void register_all() {
  benchmark::RegisterBenchmark("FullStep", FullStep)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->Unit(
      benchmark::kMillisecond);
  PaperScene& probe = paper_scene(1);
  for (std::size_t t = 0; t < probe.scene.terms.size(); ++t) {
    const std::string name = probe.scene.terms[t]->name();
    const int index = static_cast<int>(t);
    const auto add = [&](const char* prefix, auto function) {
      benchmark::RegisterBenchmark((std::string(prefix) + "/" + name).c_str(), function, index)
          ->ArgName("threads")
          ->Arg(1)
          ->Arg(2)
          ->UseRealTime()
          ->Unit(benchmark::kMicrosecond);
    };
    add("TermForces", TermPart<Part::forces>);
    add("TermEvaluate", TermPart<Part::evaluate>);
    add("TermEnergy", TermPart<Part::energy>);
    add("TermInversion", TermPart<Part::inversion>);
    add("TermAdvance", TermPart<Part::advance>);
  }
}

}  // namespace
}  // namespace cellspread

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  cellspread::register_all();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
