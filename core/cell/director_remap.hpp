#pragma once
// The director carried through an ALE rezone of the cell (cell/rezone.hpp).

#include "cell/nematic_term.hpp"
#include "mesh/mesh.hpp"

#include <span>

namespace cellspread {

/// Carries the director through an ALE rezone (cell/rezone.hpp). The rezone moves
/// interior nodes from x_old to x_new through the material, so a node's h must become the
/// field's value at its new place: h_a <- h_a + G_a (x_new,a - x_old,a), G_a the
/// volume-weighted mean over the node's elements of grad h at the element centre on the old
/// mesh (exact for a linear h). Without it h would drift with the mesh, not the material. The
/// moved nodes are interior (the anchored surface never moves), so the anchoring holds.
template <int dim>
void remap_director_after_rezone(NematicTerm<dim>& nematic, const Mesh<dim>& mesh, std::span<const Vec<dim>> x_old,
                                 std::span<const Vec<dim>> x_new);

}  // namespace cellspread
