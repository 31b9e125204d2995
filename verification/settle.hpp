#pragma once
// Stepping a system to rest, for the verification cases that assert a static balance
// (laplace_pressure, axisymmetric_laplace_pressure): a sampled quantity (the mean pressure) has
// come to rest once it stays within a band of itself for a hold time. Header-only.

#include <algorithm>

namespace verification {

/// What "at rest" means: the sample, taken every `sample_every` steps, stays within
/// `band` x itself over `hold` (s); the run gives up at `max_time` (s).
struct RestCriterion {
  double band;
  double hold;
  double max_time;
  int sample_every;
};

/// Steps `integrator` (its state `state`) until `sample()` rests by `criterion`; returns the time
/// the resting window opened, s, or -1 if max_time came first.
template <class Integrator, class State, class Sample>
double step_to_rest(Integrator& integrator, const State& state, const RestCriterion& criterion, Sample&& sample) {
  double window_start = 0.0;
  double window_low = 0.0;
  double window_high = -1.0;  // empty window
  while (state.time < criterion.max_time) {
    integrator.step();
    if (state.step % criterion.sample_every != 0) continue;
    const double now = sample();
    if (window_high < window_low ||
        std::max(window_high, now) - std::min(window_low, now) > criterion.band * now) {
      window_start = state.time;
      window_low = window_high = now;
    } else {
      window_low = std::min(window_low, now);
      window_high = std::max(window_high, now);
      if (state.time - window_start >= criterion.hold) return window_start;
    }
  }
  return -1.0;
}

}  // namespace verification
