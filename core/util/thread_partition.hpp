#pragma once
// One split of a body's mesh over the OpenMP team (owner computes), used by every hot loop of a
// step that touches the body: part t owns the contiguous nodes [node_begin[t], node_begin[t + 1])
// and computes every element that touches one of them (the elements on the border between two
// parts by both), each into the part's own buffers. Inside a pass a part then writes no cache
// line the other reads: its element pass writes its own slots, its gather reads only those, and
// the conjugate gradients' node loops write only its own node range; what crosses is the border
// nodes' values, read once per pass by the part that does not own them.
//
// Why: on a 2-vCPU VM a cache line written on one core and read on the other
// costs about as much as the arithmetic of an element. With the element loops split by element
// index and the gather by node index, 7.5-35 % of the cell's force slots crossed between cores on
// every operator apply, and two threads were no faster than one (BENCHMARKS.md, "Owner computes").
//
// The split changes who computes what, never how: each element's values depend on its nodes
// alone, each node sums its slots in element order, and every sum runs in a fixed order, so the
// results are bitwise the same for any team size.

#include <omp.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <vector>

namespace cellspread {

struct ThreadPartition {
  /// What part t computes: its elements and, for each node it owns, where the node's slots are.
  struct Part {
    std::vector<int> elements;      ///< every element touching an owned node, ascending
    std::vector<char> owns_element; ///< per entry of `elements`: 1 if this part owns it (its lowest node is here)
    std::vector<int> slot_offsets;  ///< owned node node_begin + i has local slots [slot_offsets[i], slot_offsets[i + 1])
    std::vector<int> local_slots;   ///< entry * nodes_per_element + corner, in element order per node
  };
  int threads = 0;            ///< parts; 0 before the first build
  std::vector<int> node_begin;  ///< threads + 1 entries: 0, ..., node count
  std::vector<Part> parts;
};

/// Splits the nodes into `threads` contiguous ranges (threads >= 1) so that the largest number of
/// elements any part computes (those touching its range) is as small as a greedy cut allows: a
/// bisection on that number, each range grown until one more node would exceed it.
template <std::size_t nodes_per_element>
ThreadPartition partition_mesh(const std::vector<std::array<int, nodes_per_element>>& elements, int node_count,
                               int threads) {
  const int element_count = static_cast<int>(elements.size());
  threads = std::max(1, std::min(threads, std::max(1, node_count)));
  // node -> elements (CSR, elements ascending)
  std::vector<int> offsets(static_cast<std::size_t>(node_count) + 1, 0);
  for (const auto& element : elements) {
    for (int node : element) ++offsets[static_cast<std::size_t>(node) + 1];
  }
  for (int n = 0; n < node_count; ++n) offsets[static_cast<std::size_t>(n) + 1] += offsets[static_cast<std::size_t>(n)];
  std::vector<int> slots(static_cast<std::size_t>(offsets.back()));
  {
    std::vector<int> filled(offsets.begin(), offsets.end() - 1);
    for (int e = 0; e < element_count; ++e) {
      for (std::size_t a = 0; a < nodes_per_element; ++a) {
        slots[static_cast<std::size_t>(filled[static_cast<std::size_t>(elements[static_cast<std::size_t>(e)][a])]++)] =
            e * static_cast<int>(nodes_per_element) + static_cast<int>(a);
      }
    }
  }
  // Cut the nodes greedily into ranges computing at most `limit` elements each; returns the
  // range starts (threads + 1 entries) or an empty vector if more than `threads` ranges are needed.
  std::vector<int> counted_in(static_cast<std::size_t>(element_count), -1);
  const auto cut = [&](int limit) {
    std::vector<int> begin{0};
    int touching = 0;
    std::fill(counted_in.begin(), counted_in.end(), -1);
    for (int n = 0; n < node_count; ++n) {
      int added = 0;
      for (int i = offsets[static_cast<std::size_t>(n)]; i < offsets[static_cast<std::size_t>(n) + 1]; ++i) {
        added += counted_in[static_cast<std::size_t>(slots[static_cast<std::size_t>(i)]) / nodes_per_element] !=
                 static_cast<int>(begin.size());
      }
      if (touching + added > limit && n > begin.back()) {
        if (static_cast<int>(begin.size()) == threads) return std::vector<int>{};
        begin.push_back(n);
        touching = 0;
      }
      for (int i = offsets[static_cast<std::size_t>(n)]; i < offsets[static_cast<std::size_t>(n) + 1]; ++i) {
        int& mark = counted_in[static_cast<std::size_t>(slots[static_cast<std::size_t>(i)]) / nodes_per_element];
        if (mark != static_cast<int>(begin.size())) {
          mark = static_cast<int>(begin.size());
          ++touching;
        }
      }
    }
    while (static_cast<int>(begin.size()) < threads) begin.push_back(node_count);
    begin.push_back(node_count);
    return begin;
  };
  int low = (element_count + threads - 1) / threads;
  int high = std::max(low, element_count);
  std::vector<int> best = cut(high);
  while (low < high) {
    const int middle = low + (high - low) / 2;
    std::vector<int> candidate = cut(middle);
    if (candidate.empty()) {
      low = middle + 1;
    } else {
      best = std::move(candidate);
      high = middle;
    }
  }
  ThreadPartition partition;
  partition.threads = threads;
  partition.node_begin = std::move(best);
  partition.parts.resize(static_cast<std::size_t>(threads));
  const auto part_of_node = [&](int node) {
    return static_cast<int>(std::upper_bound(partition.node_begin.begin() + 1, partition.node_begin.end() - 1, node) -
                            (partition.node_begin.begin() + 1));
  };
  std::vector<int> local_index(static_cast<std::size_t>(element_count), -1);
  for (int t = 0; t < threads; ++t) {
    ThreadPartition::Part& part = partition.parts[static_cast<std::size_t>(t)];
    const int first = partition.node_begin[static_cast<std::size_t>(t)];
    const int end = partition.node_begin[static_cast<std::size_t>(t) + 1];
    for (int n = first; n < end; ++n) {
      for (int i = offsets[static_cast<std::size_t>(n)]; i < offsets[static_cast<std::size_t>(n) + 1]; ++i) {
        part.elements.push_back(slots[static_cast<std::size_t>(i)] / static_cast<int>(nodes_per_element));
      }
    }
    std::sort(part.elements.begin(), part.elements.end());
    part.elements.erase(std::unique(part.elements.begin(), part.elements.end()), part.elements.end());
    part.owns_element.resize(part.elements.size());
    for (std::size_t k = 0; k < part.elements.size(); ++k) {
      const auto& nodes = elements[static_cast<std::size_t>(part.elements[k])];
      part.owns_element[k] = part_of_node(*std::min_element(nodes.begin(), nodes.end())) == t ? 1 : 0;
      local_index[static_cast<std::size_t>(part.elements[k])] = static_cast<int>(k);
    }
    part.slot_offsets.assign(static_cast<std::size_t>(end - first) + 1, 0);
    for (int n = first; n < end; ++n) {
      for (int i = offsets[static_cast<std::size_t>(n)]; i < offsets[static_cast<std::size_t>(n) + 1]; ++i) {
        const int slot = slots[static_cast<std::size_t>(i)];
        const int element = slot / static_cast<int>(nodes_per_element);
        part.local_slots.push_back(local_index[static_cast<std::size_t>(element)] * static_cast<int>(nodes_per_element) +
                                   slot % static_cast<int>(nodes_per_element));
      }
      part.slot_offsets[static_cast<std::size_t>(n - first) + 1] = static_cast<int>(part.local_slots.size());
    }
  }
  return partition;
}

/// Runs work(part) for every part, the parts in parallel over the team (a team smaller than the
/// partition, under OMP_DYNAMIC or nesting, still covers every part). work must not throw.
template <class Work>
void for_each_part(const ThreadPartition& partition, Work&& work) {
  if (partition.threads <= 1) {
    work(0);
    return;
  }
#pragma omp parallel num_threads(partition.threads)
  for (int part = omp_get_thread_num(); part < partition.threads; part += omp_get_num_threads()) work(part);
}

/// work(begin, end) for every part's node range, the parts in parallel: a plain loop inside
/// work stays a plain (vectorisable) loop.
template <class Work>
void for_each_node_range(const ThreadPartition& partition, Work&& work) {
  for_each_part(partition, [&](int part) {
    work(static_cast<std::size_t>(partition.node_begin[static_cast<std::size_t>(part)]),
         static_cast<std::size_t>(partition.node_begin[static_cast<std::size_t>(part) + 1]));
  });
}

/// first(part) for every part, then, once every part's first is done, second(part) for every
/// part: two passes in one parallel region with one barrier between them, for a pass that reads
/// what the first pass wrote on the other side of a part's border (a fork and join cost about
/// twice a barrier). first and second must not throw.
template <class First, class Second>
void for_each_part_twice(const ThreadPartition& partition, First&& first, Second&& second) {
  if (partition.threads <= 1) {
    first(0);
    second(0);
    return;
  }
#pragma omp parallel num_threads(partition.threads)
  {
    const int thread = omp_get_thread_num();
    const int team = omp_get_num_threads();
    for (int part = thread; part < partition.threads; part += team) first(part);
#pragma omp barrier
    for (int part = thread; part < partition.threads; part += team) second(part);
  }
}

}  // namespace cellspread
