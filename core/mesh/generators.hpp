#pragma once
// Structured Q1 meshes of the two bodies of Fan & Li's model: the cell (a ball, built as a
// cube-sphere) and the substrate (a cylinder slab, built as an O-grid disk extruded in z).
// Measured optimum (shell/ring grading 1; scan of mesh_quality's min_characteristic_length):
// the paper's cell (n = 10, L = 5, r = 5 um) peaks at core_fraction 0.358 with 0.276 um
// (0.123 um at 0.5); the substrate (m = 18, K = 9, T = 3, R = 20 um, H = 4.75 um) peaks at
// 0.428 with 0.691 um (0.518 um at 0.5). Min scaled Jacobian is 1/sqrt(3) (cell, at the
// inner cube's corners) and 1/sqrt(2) (substrate) whatever the fraction.
//
// Both generators share one blend: a point q on the boundary of the inner square/cube
// (relative to the centre) is pushed onto the circle/sphere of radius r through the layers
//   x_k = centre + (1 - t_k) q + t_k r q / |q|,   0 = t_0 < t_1 < ... < t_L = 1,
// so every layer is a straight-line interpolation between the inner cube and the sphere.

#include "mesh/mesh.hpp"

namespace cellspread {

/// The cell: a ball of radius `radius` meshed as a cube-sphere (dim = 3) or the analogous
/// square-disk O-grid (dim = 2).
///   dim = 3: n^3 + 6 n^2 L hex8, (n+1)^3 + L (6 n^2 + 2) nodes (n = 10, L = 5: 4000 and 4341);
///   dim = 2: n^2 + 4 n L quad4, (n+1)^2 + 4 n L nodes.
struct BallSpec {
  double radius;         ///< sphere/circle radius r, m; > 0
  int core_cells;        ///< n: cells along each edge of the inner cube/square; >= 1
  int shell_layers;      ///< L: element layers between the inner cube and the sphere; >= 1
  /// a / r with a the half-width of the inner cube/square, dimensionless;
  /// 0 < a/r < 1/sqrt(dim) so the cube's corners stay strictly inside the sphere.
  double core_fraction;
  /// Thickness of the outermost shell layer over the innermost one, dimensionless; > 0.
  /// Layer thicknesses form a geometric progression h_j = h_0 g^(j/(L-1)), j = 0..L-1,
  /// with g = shell_grading; 1 means uniform layers.
  double shell_grading;
};

/// Mesh of a ball centred at `center` (m). Core nodes come first, indexed
/// i + (n+1) (j + (n+1) k) on the uniform grid x = centre + a (2 i/n - 1, ...); then shell
/// layers k = 1..L, each holding one node per boundary node of the core grid (nodes on the
/// cube's edges and corners are shared between faces, never duplicated).
/// Face set and node set "outer": the sphere surface (6 n^2 quads, or 4 n segments in 2D),
/// oriented outward. Throws std::invalid_argument if the spec is out of range.
template <int dim>
Mesh<dim> make_ball(const BallSpec& spec, const Vec<dim>& center);

/// The substrate: a cylinder slab (dim = 3) or its plane-strain section (dim = 2).
///   dim = 3: axis along z through the origin, bottom z = 0, top z = thickness. Each of the
///     T + 1 horizontal node layers is a disk O-grid (an m x m core square of half-width
///     b = core_fraction * radius plus K rings blended onto the circle as for the ball), with
///     (m+1)^2 + 4 m K nodes; each of the T element layers has m^2 + 4 m K hex8
///     (m = 18, K = 9, T = 3: 2916 elements and 4036 nodes).
///   dim = 2: the rectangle x in [-radius, radius], y in [0, thickness], with m + 2 K uniform
///     cells along x and T along y; core_fraction and ring_grading shape nothing here but are
///     still validated so one spec serves both dimensions.
struct SlabSpec {
  double radius;         ///< cylinder radius R (half-width in 2D), m; > 0
  double thickness;      ///< slab thickness H, m; > 0
  int core_cells;        ///< m: cells along each edge of the core square; >= 1
  int ring_layers;       ///< K: element rings between the core square and the circle; >= 1
  int layers;            ///< T: element layers through the thickness, uniform; >= 1
  /// b / R with b the half-width of the core square, dimensionless; 0 < b/R < 1/sqrt(2).
  double core_fraction;
  /// Thickness of the outermost ring over the innermost one, dimensionless; > 0 (geometric
  /// progression in between, as BallSpec::shell_grading).
  double ring_grading;
};

/// Mesh of the substrate. Face sets and node sets "top" (z = H; y = H in 2D), "bottom"
/// (z = 0; y = 0) and "side" (the curved wall r = R; x = +-R in 2D), all oriented outward.
/// Throws std::invalid_argument if the spec is out of range.
template <int dim>
Mesh<dim> make_substrate(const SlabSpec& spec);

/// The meridional half (r, z), r >= 0, of a 2D mesh symmetric about x = 0 along whose line
/// x = 0 elements meet (make_ball<2> with even n centred on x = 0, make_substrate<2> with
/// m + 2 K even): the elements whose centroid lies at x > 0, their nodes renumbered in the
/// original order, nodes within 1e-12 of the largest |x| snapped to r = 0 exactly. Face sets
/// keep the faces of those nodes that do not lie on the axis (the body's outer boundary: the
/// cut along the axis is no surface), node sets are rebuilt from them, and node set "axis"
/// lists the nodes on r = 0. Throws std::invalid_argument if an element straddles x = 0 or
/// no node lies on it.
Mesh<2> meridional_half(const Mesh<2>& full);

/// The same mesh with its nodes renumbered in increasing coordinate along `axis` (0 = x), nodes
/// of equal coordinate in their old order; elements and faces keep their order and corner order,
/// node sets are renumbered and sorted. Why (the 3D scenes' bodies): the owner-computes split of
/// a step's loops over threads (util/thread_partition.hpp) cuts a body into contiguous node
/// ranges and computes the elements on each cut twice. The generators number layer by layer, so
/// a cut of make_substrate<3>'s nodes is a whole element layer (33 % of the paper substrate's
/// elements computed twice on two threads) and one of make_ball<3>'s a whole shell (16 %);
/// numbered along x each cut is a plane through the body (4.9 % and 8.6 %).
/// A node's sum over its elements runs in element order either way, so its forces are the same
/// numbers, only at another index. Throws std::invalid_argument if axis is not in [0, dim).
template <int dim>
Mesh<dim> numbered_along(const Mesh<dim>& mesh, int axis);

}  // namespace cellspread
