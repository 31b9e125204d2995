#pragma once
// A flat-bottomed block over a slab, for the tests and verification programs of the contact's
// interface terms (tensions, friction): the block 4 um along x (3 um along y in 3D), its bottom
// `gap` above the slab's top, the slab 15 um in radius (half-width in 2D) and 3 um thick with its
// top at z = 3 um. The block's six (four) sides also form its "outer" face set. Header-only.

#include "mesh/box.hpp"
#include "mesh/generators.hpp"

#include <array>

namespace cellspread::fixtures {

template <int dim>
struct BlockOnSlab {
  Mesh<dim> block;
  Mesh<dim> slab;
  Vec<dim> lower;  ///< the block's corners, m
  Vec<dim> upper;
  static constexpr double slab_top = 3e-6;  ///< m
};

/// The block `height` high with `cells_x` elements along x (4 along the others), its bottom at
/// slab_top + gap (m).
template <int dim>
BlockOnSlab<dim> block_on_slab(double gap, double height, int cells_x = 4) {
  BlockOnSlab<dim> scene;
  scene.lower = Vec<dim>::Constant(-1.5e-6);
  scene.upper = Vec<dim>::Constant(1.5e-6);
  scene.lower[0] = -2e-6;
  scene.upper[0] = 2e-6;
  scene.lower[dim - 1] = BlockOnSlab<dim>::slab_top + gap;
  scene.upper[dim - 1] = BlockOnSlab<dim>::slab_top + gap + height;
  std::array<int, dim> cells;
  cells.fill(4);
  cells[0] = cells_x;
  scene.block = make_box<dim>(scene.lower, scene.upper, cells);
  auto& outer = scene.block.face_sets["outer"];
  for (const char* side : {"x-", "x+", "y-", "y+", "z-", "z+"}) {
    const auto found = scene.block.face_sets.find(side);
    if (found != scene.block.face_sets.end()) outer.insert(outer.end(), found->second.begin(), found->second.end());
  }
  scene.slab = make_substrate<dim>(SlabSpec{15e-6, BlockOnSlab<dim>::slab_top, 4, 2, 1, 0.4, 1.0});
  return scene;
}

}  // namespace cellspread::fixtures
