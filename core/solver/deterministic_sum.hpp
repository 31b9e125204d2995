#pragma once
// Sums over nodes or elements whose result does not depend on the number of OpenMP threads:
// fixed blocks of kBlock items are summed in order (in parallel across blocks), then the block
// sums are added in order. Floating-point addition is not associative, so an ordinary
// `reduction(+:...)` would change the last bits with the thread count.

#include "util/thread_partition.hpp"

#include <array>
#include <cstddef>
#include <optional>
#include <vector>

namespace cellspread {

namespace deterministic_sum_detail {

inline constexpr std::size_t kBlock = 256;

/// The items of block b, summed in order.
template <class Term>
double block_sum(std::size_t b, std::size_t count, Term& term) {
  double sum = 0.0;
  const std::size_t end = (b + 1) * kBlock < count ? (b + 1) * kBlock : count;
  for (std::size_t i = b * kBlock; i < end; ++i) sum += term(i);
  return sum;
}

/// One block: the items in order. More: fill_partials(partial, blocks) sets every
/// partial[b] = block_sum(b, ...) (in parallel as it likes), then the partials are added in order.
template <class Term, class FillPartials>
double sum_of_blocks(std::size_t count, Term& term, FillPartials&& fill_partials) {
  const std::size_t blocks = (count + kBlock - 1) / kBlock;
  if (blocks <= 1) return block_sum(0, count, term);
  // Up to 64 blocks (16,384 items: every body of the paper's scene) the partial sums live on
  // the stack, so the per-step energy sums allocate nothing.
  constexpr std::size_t kStackBlocks = 64;
  std::array<double, kStackBlocks> stack_partial{};
  std::vector<double> heap_partial(blocks > kStackBlocks ? blocks : 0, 0.0);
  double* partial = blocks > kStackBlocks ? heap_partial.data() : stack_partial.data();
  fill_partials(partial, blocks);
  double total = 0.0;
  for (std::size_t b = 0; b < blocks; ++b) total += partial[b];
  return total;
}

}  // namespace deterministic_sum_detail

template <class Term>
double deterministic_sum(std::size_t count, Term&& term) {
  using namespace deterministic_sum_detail;
  return sum_of_blocks(count, term, [&](double* partial, std::size_t blocks) {
    // In parallel only above 128 blocks (32,768 items): below, the team's barrier, with the
    // partial sums' cache lines crossing cores, costs more than the sum (solver/system.hpp).
#pragma omp parallel for schedule(static) if (blocks > 128)
    for (std::size_t b = 0; b < blocks; ++b) partial[b] = block_sum(b, count, term);
  });
}

/// deterministic_sum over a node partition, in pieces, for a sum fused with the loop that writes
/// its terms (solver/implicit_kick.cpp): add_part(part, term) sums the blocks whose first
/// item lies in the part's node range (util/thread_partition.hpp), and once every part has,
/// total() adds the blocks in order. The same blocks in the same order as deterministic_sum, so
/// the same value. The partition must cover exactly `count` items.
class PartitionedSum {
 public:
  PartitionedSum(std::size_t count, const ThreadPartition& partition)
      : count_(count),
        blocks_((count + deterministic_sum_detail::kBlock - 1) / deterministic_sum_detail::kBlock),
        partition_(partition),
        heap_partial_(blocks_ > kStackBlocks ? blocks_ : 0, 0.0),
        partial_(blocks_ > kStackBlocks ? heap_partial_.data() : stack_partial_.data()) {}
  PartitionedSum(const PartitionedSum&) = delete;  // partial_ may point into the object
  PartitionedSum& operator=(const PartitionedSum&) = delete;

  template <class Term>
  void add_part(int part, Term&& term) {
    using deterministic_sum_detail::kBlock;
    const auto first_block = [](int node) { return (static_cast<std::size_t>(node) + kBlock - 1) / kBlock; };
    const std::size_t end_block = first_block(partition_.node_begin[static_cast<std::size_t>(part) + 1]);
    for (std::size_t b = first_block(partition_.node_begin[static_cast<std::size_t>(part)]); b < end_block; ++b) {
      partial_[b] = deterministic_sum_detail::block_sum(b, count_, term);
    }
  }

  double total() const {
    if (blocks_ == 0) return 0.0;
    if (blocks_ == 1) return partial_[0];  // deterministic_sum's single block, not 0.0 + it
    double total = 0.0;
    for (std::size_t b = 0; b < blocks_; ++b) total += partial_[b];
    return total;
  }

 private:
  static constexpr std::size_t kStackBlocks = 64;
  std::size_t count_;
  std::size_t blocks_;
  const ThreadPartition& partition_;
  std::array<double, kStackBlocks> stack_partial_{};
  std::vector<double> heap_partial_;
  double* partial_;
};

/// first(part) for every part of `partition`, then, once every part's first is done, the sum of
/// each term over the `count` items, all in one parallel region (util/thread_partition.hpp,
/// for_each_part_twice): for a node loop that writes what the sums read (the conjugate
/// gradients' updates). Each sum equals deterministic_sum(count, term). The partition must cover
/// exactly `count` items.
template <class First, class... Terms>
std::array<double, sizeof...(Terms)> loop_then_sums(std::size_t count, const ThreadPartition& partition, First&& first,
                                                    Terms&&... terms) {
  std::array<std::optional<PartitionedSum>, sizeof...(Terms)> sums;
  for (auto& sum : sums) sum.emplace(count, partition);
  for_each_part_twice(partition, first, [&](int part) {
    std::size_t k = 0;
    (sums[k++]->add_part(part, terms), ...);
  });
  std::array<double, sizeof...(Terms)> totals{};
  for (std::size_t k = 0; k < sums.size(); ++k) totals[k] = sums[k]->total();
  return totals;
}

/// deterministic_sum(count, term), each block summed by the part of `partition` whose node range
/// holds the block's first item, so that a part reads the nodes it wrote: the same value. A
/// partition of another size is ignored.
template <class Term>
double deterministic_sum(std::size_t count, const ThreadPartition& partition, Term&& term) {
  if (partition.threads <= 1 || static_cast<std::size_t>(partition.node_begin.back()) != count) {
    return deterministic_sum(count, term);
  }
  PartitionedSum sum(count, partition);
  for_each_part(partition, [&](int part) { sum.add_part(part, term); });
  return sum.total();
}

}  // namespace cellspread
