#pragma once
// Sums over nodes or elements whose result does not depend on the number of OpenMP threads:
// fixed blocks of kBlock items are summed in order (in parallel across blocks), then the block
// sums are added in order. Floating-point addition is not associative, so an ordinary
// `reduction(+:...)` would change the last bits with the thread count.

#include <array>
#include <cstddef>
#include <vector>

namespace cellspread {

template <class Term>
double deterministic_sum(std::size_t count, Term&& term) {
  constexpr std::size_t kBlock = 256;
  const std::size_t blocks = (count + kBlock - 1) / kBlock;
  if (blocks <= 1) {
    double sum = 0.0;
    for (std::size_t i = 0; i < count; ++i) sum += term(i);
    return sum;
  }
  // Up to 64 blocks (16,384 items: every body of the paper's scene) the partial sums live on
  // the stack, so the per-step energy sums allocate nothing.
  constexpr std::size_t kStackBlocks = 64;
  std::array<double, kStackBlocks> stack_partial{};
  std::vector<double> heap_partial(blocks > kStackBlocks ? blocks : 0, 0.0);
  double* partial = blocks > kStackBlocks ? heap_partial.data() : stack_partial.data();
  // In parallel only above 128 blocks (32,768 items): below, the team's barrier, with the
  // partial sums' cache lines crossing cores, costs more than the sum (solver/system.hpp).
#pragma omp parallel for schedule(static) if (blocks > 128)
  for (std::size_t b = 0; b < blocks; ++b) {
    double sum = 0.0;
    const std::size_t end = (b + 1) * kBlock < count ? (b + 1) * kBlock : count;
    for (std::size_t i = b * kBlock; i < end; ++i) sum += term(i);
    partial[b] = sum;
  }
  double total = 0.0;
  for (std::size_t b = 0; b < blocks; ++b) total += partial[b];
  return total;
}

}  // namespace cellspread
