#pragma once
// ALE rezone of the cell's fluid mesh: a Lagrangian mesh of a spreading
// droplet shears where the contact line moves, its scaled Jacobians fall and the explicit
// step with them. Every N steps (mesh.cell_smoothing_every_steps) the time loop calls
// CellMeshSmoother::rezone between two steps:
//   1. smooth: each interior node (not on the "outer" surface, not fixed) moves a fraction w
//      (mesh.cell_smoothing_weight) of the way to its target x*_i, all nodes from the old
//      positions at once (Jacobi), so the result does not depend on the thread count. The
//      target (mesh.cell_smoothing_target), with j over the edge neighbours of i:
//        neighbour_mean:  x*_i = mean_j x_j (plain Laplacian smoothing);
//        reference_shape: x*_i = mean_j x_j + F_i (X_i - mean_j X_j), X the reference (t = 0)
//          positions and F_i = (sum_j dx_j dX_j^T)(sum_j dX_j dX_j^T)^-1 (dx_j = x_j - x_i,
//          dX_j = X_j - X_i) the least-squares deformation gradient at i.
//      Why the second: the paper's cube-sphere is graded (core_fraction 0.358 maximises the
//      smallest element; its nodes are not at their neighbours' means), and the plain
//      Laplacian pulls it towards uniform spacing, which shrinks the smallest element and the
//      explicit step with it (6.3e-11 -> 1.7e-11 s within 0.008 t0 on the paper scene).
//      reference_shape keeps the grading: the reference mesh and every affine map x = A X + b
//      of it are fixed points (F_i = A, so x*_i = A X_i + b), and only the non-affine part of
//      the motion at the scale of a node's neighbours is smoothed away. A node whose reference
//      neighbours do not span dim dimensions (never on make_ball meshes) gets F_i = 0, i.e.
//      the neighbour mean. Measured on the paper scene (studies/fig7_9_spreading.toml, director
//      off, every 25 steps, w = 0.5): smallest critical step 5.9e-10 s at t = 0, 5.3e-10 at
//      0.05 t0, 3.0e-10 at 0.1 t0 (no collapse); worst scaled Jacobian 0.578 -> 0.459 (0.05 t0)
//      -> 0.286 (0.075 t0) -> 0.163 (0.1 t0). The worst elements are interior shell elements
//      above the contact region: the flattening there is smooth, locally affine, and this
//      target keeps a locally affine deformation by construction, so it does not stop that
//      decline (the Lagrangian run, director on, had 0.427 at 0.05 t0 and 0.235 at 0.075 t0).
//        reference_shape_repair: reference_shape, except at nodes of an element whose scaled
//          Jacobian is below kRepairBelow (0.35), which take the neighbour mean: the grading
//          is kept where the mesh is sound and the skew is repaired where it is not (the
//          neighbour mean raises the worst Jacobian; measured on the paper scene at 0.075 t0,
//          0.372 with neighbour_mean against 0.286 with reference_shape, but shrinks the
//          cube-sphere's corner elements, smallest edge 0.358 -> 0.107 um, where it acts
//          everywhere).
//      Surface nodes stay Lagrangian: the surface carries the tensions, adhesion and
//      contact line, and with it fixed the cell's total volume does not change. Except, with
//      mesh.cell_smoothing_contact_patch, the nodes of the flat contact patch (every face of
//      the node fully in contact): each moves w of the way to the mean of its surface edge
//      neighbours, projected on the tangent plane (the area-weighted normal of its faces),
//      so the patch keeps its plane while its faces even out. Why: on the paper's mesh the
//      worst elements at 0.08 t0 are outer-layer elements whose bottom faces lie in the
//      contact patch (r = 3.1 um, 0.34 um above the cell bottom, scaled Jacobian 0.35 and
//      falling with the interior rezone on): the patch spreads radially with the fluid and
//      its Lagrangian faces shear, which no interior move can undo. The contact line's own
//      nodes (a free face) stay Lagrangian: the measured contact line is theirs. CAUTION,
//      measured (quick 3D scene to 0.18 t0): the tension and adhesion energies jump at each
//      such move (largest energy residual 5.3e-12 J against 1.2e-13 J without) and the area
//      at 0.18 t0 moves by ~15 %: the patch is not flat enough on the soft substrate for an
//      in-plane move to be neutral. Off in every shipped study.
//      QUALITY GUARD: an element the move would push below a scaled Jacobian of
//      min(kFloor, the worst element sharing a node with it, itself included, before the move)
//      gets its nodes back (repeated until none is left), so a rezone never inverts an element
//      and never lowers the worst Jacobian of any element's neighbourhood (nor the mesh's).
//      Why the neighbourhood and not the element's own value (a guard min(before, kFloor)
//      would be simpler): that one forbids ANY loss on an element below kFloor, and on the
//      quick stiffness study's case III (studies/fig10_12_stiffness_quick.toml) it disabled the
//      rezone exactly where it was needed: interior element 222 (on a cube-sphere diagonal above
//      the contact patch) shares its four outer nodes with surface element 223, whose surface
//      nodes the rezone cannot move; the neighbour mean would lift 222 from 0.084 to 0.145
//      (and from 3.5e-6 to 0.131 one step before it inverted) at the cost of 223 going 0.0353
//      -> 0.0346, so 223's eight nodes were held, the holds cascaded (44 of 223 interior nodes
//      held) and 222 was left to the Lagrangian flow until it inverted at 0.453 t0. A trade of a
//      worse element's gain for a better one's small loss is now allowed down to the worse
//      one's value.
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

#include "cell/rezonable_fluid.hpp"
#include "solver/system.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace cellspread {

/// Where a smoothing pass moves an interior node (see the header comment).
enum class SmoothingTarget { NeighbourMean, ReferenceShape, ReferenceShapeRepair };

/// "neighbour_mean" or "reference_shape" (mesh.cell_smoothing_target); throws
/// std::invalid_argument for any other name.
SmoothingTarget smoothing_target_from_name(const std::string& name);

template <int dim>
class CellMeshSmoother {
 public:
  /// An element the smoothing would leave below min(kFloor, the worst scaled Jacobian before
  /// the move among the elements sharing a node with it) keeps its nodes where they were.
  static constexpr double kFloor = 0.2;

  /// `mesh`: the cell's connectivity, its "outer" node set and its reference positions (used by
  /// SmoothingTarget::ReferenceShape only); `fixed`: the body's Dirichlet bits (a node with any
  /// bit set does not move); weight in [0, 1]. Throws std::invalid_argument for a weight
  /// outside [0, 1] or sizes that do not match.
  CellMeshSmoother(const Mesh<dim>& mesh, const std::vector<std::uint8_t>& fixed, double weight,
                   SmoothingTarget target = SmoothingTarget::NeighbourMean);

  /// Lets the surface nodes of the contact patch slide (see the header comment): `faces` the
  /// cell's outer faces (outward), in the order of the contact weights smooth() is given.
  void slide_contact_patch(std::vector<typename Mesh<dim>::Face> faces);

  /// Step 1 alone: moves the interior nodes of x in place, and, after slide_contact_patch, the
  /// patch nodes whose every face has a contact weight >= kSlidingContactWeight
  /// (face_contact_weights: one per face given there; empty: none slides). Returns the number
  /// of nodes moved (candidates minus those held back by the quality guard).
  int smooth(std::span<Vec<dim>> x, std::span<const double> face_contact_weights = {});

  /// Steps 1-3 on the cell body: smooth body.x, rezone the fluid, rewrite body.mass from it.
  /// Returns the number of nodes moved.
  int rezone(BodyState<dim>& body, RezonableFluid<dim>& fluid, std::span<const double> face_contact_weights = {});

  /// ReferenceShapeRepair: a node with an element below this scaled Jacobian takes the
  /// neighbour mean, every other node the reference shape.
  static constexpr double kRepairBelow = 0.35;
  /// A patch node slides only while all its faces are this far in contact (1 = fully).
  static constexpr double kSlidingContactWeight = 0.999;
  /// Patch nodes that slid at the last smooth().
  int slid_node_count() const { return slid_; }

  int interior_node_count() const { return static_cast<int>(interior_.size()); }
  double weight() const { return weight_; }
  SmoothingTarget target() const { return target_; }

 private:
  double weight_;
  SmoothingTarget target_;
  std::vector<int> interior_;           ///< nodes that move, increasing
  std::vector<int> neighbour_offsets_;  ///< CSR over interior_: interior_[i] has neighbours
  std::vector<int> neighbours_;         ///< neighbours_[offsets[i] .. offsets[i + 1]), sorted
  /// ReferenceShape only (empty otherwise), one per neighbours_ entry: x*_i - x_i =
  /// sum_j c_ij (x_j - x_i) with c_ij = 1/n_i + dX_j . G_i^-1 (X_i - mean_j X_j),
  /// G_i = sum_j dX_j dX_j^T, which is the target of the header comment written out
  /// (F_i (X_i - mean X) = sum_j dx_j dX_j^T G_i^-1 (X_i - mean X)); fixed by X alone.
  std::vector<double> coefficients_;
  std::vector<int> node_element_offsets_;  ///< CSR over interior_: the elements of each node
  std::vector<int> node_elements_;
  /// Sliding contact patch (empty unless slide_contact_patch): the candidate surface nodes
  /// (not fixed), CSR lists of their surface edge neighbours and of their faces.
  std::vector<typename Mesh<dim>::Face> faces_;
  std::vector<int> surface_;
  std::vector<int> surface_neighbour_offsets_, surface_neighbours_;
  std::vector<int> surface_face_offsets_, surface_faces_;
  std::vector<std::uint8_t> slides_;    ///< per surface_ entry: slides in this smooth()
  int slid_ = 0;
  std::vector<std::uint8_t> fixed_;     ///< per node: any Dirichlet bit
  Mesh<dim> work_;                      ///< connectivity + candidate positions (scaled_jacobian)
  std::vector<Vec<dim>> previous_;      ///< positions before the move
  std::vector<double> quality_before_;  ///< scaled Jacobian per element before the move
  /// CSR per element: the elements sharing a node with it (itself included), sorted.
  std::vector<int> element_neighbour_offsets_, element_neighbours_;
  std::vector<double> guard_floor_;     ///< per element: min(kFloor, worst quality_before_ around it)
  std::vector<std::uint8_t> bad_;       ///< per element: the candidate fails the guard
  std::vector<std::uint8_t> held_;      ///< per node: 1 = kept at its old position
};

extern template class CellMeshSmoother<2>;
extern template class CellMeshSmoother<3>;

}  // namespace cellspread
