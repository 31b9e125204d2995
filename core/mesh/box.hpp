#pragma once
// A structured box of Q1 elements: the mesh of bars, blocks and patches that verification
// cases and small scenes use.

#include "mesh/mesh.hpp"

#include <array>

namespace cellspread {

/// The box [lower, upper] with cells[d] uniform elements along axis d. Node (i, j[, k]) has
/// index i + (nx + 1) (j + (ny + 1) k). Face and node sets "x-", "x+", "y-", "y+" (and "z-",
/// "z+" in 3D) on the six (four) sides, outward. Throws std::invalid_argument for cells < 1 or
/// an empty box.
template <int dim>
Mesh<dim> make_box(const Vec<dim>& lower, const Vec<dim>& upper, const std::array<int, dim>& cells);

}  // namespace cellspread
