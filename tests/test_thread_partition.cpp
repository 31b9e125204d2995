// The owner-computes partition (util/thread_partition.hpp) and the partitioned deterministic sum.

#include "mesh/generators.hpp"
#include "solver/deterministic_sum.hpp"
#include "util/thread_partition.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace cellspread {
namespace {

// The paper's meshes: the cell (cube-sphere, 4000 hex8) and the substrate (2916 hex8).
Mesh<3> paper_cell() { return make_ball<3>({5e-6, 10, 5, 0.358, 1.0}, Vec<3>(0.0, 0.0, 10e-6)); }
Mesh<3> paper_substrate() { return make_substrate<3>({20e-6, 4.75e-6, 18, 9, 3, 0.428, 1.0}); }

// Every node is owned by one part; a part lists exactly the elements touching its nodes; every
// element is owned by one part; each owned node's local slots are its global (element, corner)
// slots in element order.
void expect_valid(const Mesh<3>& mesh, const ThreadPartition& partition, int threads) {
  ASSERT_EQ(partition.threads, threads);
  ASSERT_EQ(partition.node_begin.size(), static_cast<std::size_t>(threads) + 1);
  EXPECT_EQ(partition.node_begin.front(), 0);
  EXPECT_EQ(partition.node_begin.back(), mesh.node_count());
  std::vector<int> owners(static_cast<std::size_t>(mesh.element_count()), 0);
  for (int t = 0; t < threads; ++t) {
    const ThreadPartition::Part& part = partition.parts[static_cast<std::size_t>(t)];
    const int first = partition.node_begin[static_cast<std::size_t>(t)];
    const int end = partition.node_begin[static_cast<std::size_t>(t) + 1];
    ASSERT_LE(first, end);
    std::vector<int> expected;
    for (int e = 0; e < mesh.element_count(); ++e) {
      for (int node : mesh.elements[static_cast<std::size_t>(e)]) {
        if (node >= first && node < end) {
          expected.push_back(e);
          break;
        }
      }
    }
    ASSERT_EQ(part.elements, expected) << "part " << t;
    ASSERT_EQ(part.owns_element.size(), part.elements.size());
    for (std::size_t k = 0; k < part.elements.size(); ++k) owners[static_cast<std::size_t>(part.elements[k])] += part.owns_element[k];
    ASSERT_EQ(part.slot_offsets.size(), static_cast<std::size_t>(end - first) + 1);
    for (int n = first; n < end; ++n) {
      std::vector<int> global;
      for (int e = 0; e < mesh.element_count(); ++e) {
        for (int a = 0; a < 8; ++a) {
          if (mesh.elements[static_cast<std::size_t>(e)][static_cast<std::size_t>(a)] == n) global.push_back(e * 8 + a);
        }
      }
      std::vector<int> mapped;
      for (int s = part.slot_offsets[static_cast<std::size_t>(n - first)];
           s < part.slot_offsets[static_cast<std::size_t>(n - first) + 1]; ++s) {
        const int local = part.local_slots[static_cast<std::size_t>(s)];
        mapped.push_back(part.elements[static_cast<std::size_t>(local / 8)] * 8 + local % 8);
      }
      ASSERT_EQ(mapped, global) << "node " << n;
    }
  }
  for (int e = 0; e < mesh.element_count(); ++e) ASSERT_EQ(owners[static_cast<std::size_t>(e)], 1) << "element " << e;
}

TEST(ThreadPartition, CoversThePaperMeshesOnceForOneToFourParts) {
  for (const Mesh<3>& mesh : {paper_cell(), paper_substrate()}) {
    for (int threads = 1; threads <= 4; ++threads) {
      expect_valid(mesh, partition_mesh(mesh.elements, mesh.node_count(), threads), threads);
    }
  }
}

// The cut balances the elements each part computes: on the cell, for two parts, the largest
// computes 2,320 of the 4,000 elements (58 %: the 640 elements of the border shell are computed by
// both, since the nodes are numbered core first, then shell by shell). The bound 65 % is where two
// threads would fall under 1.5x on the element passes; one part computes them all.
TEST(ThreadPartition, BalancesTheElementsEachPartComputes) {
  const Mesh<3> cell = paper_cell();
  const auto one = partition_mesh(cell.elements, cell.node_count(), 1);
  EXPECT_EQ(one.parts[0].elements.size(), static_cast<std::size_t>(cell.element_count()));
  const auto two = partition_mesh(cell.elements, cell.node_count(), 2);
  const std::size_t largest = std::max(two.parts[0].elements.size(), two.parts[1].elements.size());
  EXPECT_LE(static_cast<double>(largest), 0.65 * cell.element_count());
  EXPECT_GE(static_cast<double>(largest), 0.5 * cell.element_count());
}

// Numbered along x (what the 3D scenes run on: scene/initial_geometry.cpp), a two-part cut is a
// plane through the body. Elements computed by both parts, measured: the cell 342 of 4,000, the
// substrate 144 of 2,916 (numbered layer by layer: 640 and 972, a whole shell and a whole element
// layer). The bound, 10 % of each body's elements (each of two threads then computes at most 5 %
// more than half): a plane crosses about one element in 20 of the cube-sphere (its diameter is
// 20 elements) and one in 36 of the substrate, and the cut plane does not follow element faces.
TEST(ThreadPartition, NumberedAlongXTheCutIsAPlane) {
  const auto computed_twice = [](const Mesh<3>& mesh) {
    const auto two = partition_mesh(mesh.elements, mesh.node_count(), 2);
    return static_cast<int>(two.parts[0].elements.size() + two.parts[1].elements.size()) - mesh.element_count();
  };
  const Mesh<3> cell = paper_cell();
  const Mesh<3> substrate = paper_substrate();
  const Mesh<3> cell_along_x = numbered_along(cell, 0);
  const Mesh<3> substrate_along_x = numbered_along(substrate, 0);
  EXPECT_EQ(computed_twice(cell), 640);
  EXPECT_EQ(computed_twice(substrate), 972);
  EXPECT_LE(computed_twice(cell_along_x), cell.element_count() / 10);
  EXPECT_LE(computed_twice(substrate_along_x), substrate.element_count() / 10);
  for (const Mesh<3>* mesh : {&cell_along_x, &substrate_along_x}) {
    for (int threads = 1; threads <= 4; ++threads) {
      expect_valid(*mesh, partition_mesh(mesh->elements, mesh->node_count(), threads), threads);
    }
  }
}

// The renumbering is a relabelling: every element has the same corner positions, every face set
// the same faces, every node set the same positions, and x never decreases with the index.
TEST(ThreadPartition, NumberingAlongXRelabelsOnly) {
  const Mesh<3> substrate = paper_substrate();
  const Mesh<3> along_x = numbered_along(substrate, 0);
  ASSERT_EQ(along_x.node_count(), substrate.node_count());
  ASSERT_EQ(along_x.element_count(), substrate.element_count());
  for (int n = 1; n < along_x.node_count(); ++n) {
    ASSERT_LE(along_x.nodes[static_cast<std::size_t>(n) - 1].x(), along_x.nodes[static_cast<std::size_t>(n)].x());
  }
  for (std::size_t e = 0; e < substrate.elements.size(); ++e) {
    for (std::size_t a = 0; a < 8; ++a) {
      ASSERT_EQ(along_x.nodes[static_cast<std::size_t>(along_x.elements[e][a])],
                substrate.nodes[static_cast<std::size_t>(substrate.elements[e][a])]);
    }
  }
  for (const auto& [name, faces] : substrate.face_sets) {
    const auto& renumbered = along_x.face_sets.at(name);
    ASSERT_EQ(renumbered.size(), faces.size()) << name;
    for (std::size_t f = 0; f < faces.size(); ++f) {
      for (std::size_t a = 0; a < 4; ++a) {
        ASSERT_EQ(along_x.nodes[static_cast<std::size_t>(renumbered[f][a])],
                  substrate.nodes[static_cast<std::size_t>(faces[f][a])]);
      }
    }
  }
  for (const auto& [name, nodes] : substrate.node_sets) {
    const auto& renumbered = along_x.node_sets.at(name);
    ASSERT_TRUE(std::is_sorted(renumbered.begin(), renumbered.end())) << name;
    ASSERT_EQ(renumbered, face_set_nodes<3>(along_x.face_sets.at(name))) << name;
    ASSERT_EQ(renumbered.size(), nodes.size()) << name;
  }
  EXPECT_THROW(numbered_along(substrate, 3), std::invalid_argument);
}

TEST(ThreadPartition, PartitionedSumIsBitwiseThePlainOne) {
  const Mesh<3> cell = paper_cell();
  std::vector<double> values(static_cast<std::size_t>(cell.node_count()));
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = std::sin(1.0 + 0.37 * static_cast<double>(i)) * 1e-3;
  const auto term = [&](std::size_t i) { return values[i]; };
  const double plain = deterministic_sum(values.size(), term);
  for (int threads = 1; threads <= 4; ++threads) {
    const auto partition = partition_mesh(cell.elements, cell.node_count(), threads);
    EXPECT_EQ(deterministic_sum(values.size(), partition, term), plain) << threads << " parts";
  }
  // A partition of another node count is ignored (the plain sum of the shorter range).
  const auto partition = partition_mesh(cell.elements, cell.node_count(), 2);
  EXPECT_EQ(deterministic_sum(values.size() - 1, partition, term), deterministic_sum(values.size() - 1, term));
}

}  // namespace
}  // namespace cellspread
