#pragma once
// Running a computation on an OpenMP team of a given size, for the thread-count independence
// tests. Header-only.

#include <omp.h>

namespace cellspread::fixtures {

/// compute() with the OpenMP team size set to `threads`, the previous size restored after; its
/// result.
template <typename Compute>
auto with_threads(int threads, Compute&& compute) {
  const int previous = omp_get_max_threads();
  omp_set_num_threads(threads);
  auto result = compute();
  omp_set_num_threads(previous);
  return result;
}

}  // namespace cellspread::fixtures
