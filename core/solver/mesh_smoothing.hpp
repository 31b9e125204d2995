#pragma once
// ALE rezone of the cell's fluid mesh (issue 4, item 5): a Lagrangian mesh of a spreading
// droplet shears where the contact line moves, its scaled Jacobians fall and the explicit
// step with them. Every N steps (mesh.cell_smoothing_every_steps) the time loop calls
// CellMeshSmoother::rezone between two steps:
//   1. smooth: each interior node (not on the "outer" surface, not fixed) moves a fraction w
//      (mesh.cell_smoothing_weight) of the way to the mean of its edge neighbours, all nodes
//      from the old positions at once (Jacobi), so the result does not depend on the thread
//      count. Surface nodes stay Lagrangian: the surface carries the tensions, adhesion and
//      contact line, and with it fixed the cell's total volume does not change. An element
//      the move would push below a scaled Jacobian of min(before, kFloor) gets its nodes back
//      (repeated until none is left), so a rezone never inverts or degrades an element that
//      far.
//   2. remap: the fluid's only state besides x and v is V0 per element (J_bar = V / V0 sets the
//      pressure kappa ln J_bar); CellFluidKernel::rezone keeps each element's J_bar with
//      V0 <- V(x_new) / J_bar, and the lumped masses rho int N_a dV0 are recomputed from the
//      new V0 into BodyState::mass. Total mass changes only by the J_bar variations between
//      elements (~1e-4 relative at most).
//   3. velocities stay with their nodes: the move per rezone is a small fraction of an
//      element, so this is first order in the move times the velocity gradient, and the
//      fluid is viscous (smooth v) and slow; interpolating v would need point location and is
//      itself diffusive. The half-step velocity v^(n+1/2) is simply the next drift's.
// All work buffers are sized at construction: a rezone allocates nothing.

#include "fem/bulk_kernels.hpp"
#include "solver/system.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace cellspread {

template <int dim>
class CellMeshSmoother {
 public:
  /// An element the smoothing would leave below min(its scaled Jacobian before, kFloor)
  /// keeps its nodes where they were.
  static constexpr double kFloor = 0.2;

  /// `mesh`: the cell's connectivity and its "outer" node set (positions unused); `fixed`: the
  /// body's Dirichlet bits (a node with any bit set does not move); weight in [0, 1]. Throws
  /// std::invalid_argument for a weight outside [0, 1] or sizes that do not match.
  CellMeshSmoother(const Mesh<dim>& mesh, const std::vector<std::uint8_t>& fixed, double weight);

  /// Step 1 alone: moves the interior nodes of x in place. Returns the number of nodes moved
  /// (interior nodes minus those held back by the quality guard).
  int smooth(std::span<Vec<dim>> x);

  /// Steps 1-3 on the cell body: smooth body.x, rezone the kernel, rewrite body.mass with
  /// density rho (kg/m^3). Returns the number of nodes moved.
  int rezone(BodyState<dim>& body, CellFluidKernel<dim>& kernel, double density);

  int interior_node_count() const { return static_cast<int>(interior_.size()); }
  double weight() const { return weight_; }

 private:
  double weight_;
  std::vector<int> interior_;           ///< nodes that move, increasing
  std::vector<int> neighbour_offsets_;  ///< CSR over interior_: interior_[i] has neighbours
  std::vector<int> neighbours_;         ///< neighbours_[offsets[i] .. offsets[i + 1]), sorted
  Mesh<dim> work_;                      ///< connectivity + candidate positions (scaled_jacobian)
  std::vector<Vec<dim>> previous_;      ///< positions before the move
  std::vector<double> quality_before_;  ///< scaled Jacobian per element before the move
  std::vector<std::uint8_t> bad_;       ///< per element: the candidate fails the guard
  std::vector<std::uint8_t> held_;      ///< per node: 1 = kept at its old position
};

extern template class CellMeshSmoother<2>;
extern template class CellMeshSmoother<3>;

}  // namespace cellspread
