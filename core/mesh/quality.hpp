#pragma once
// Element measures and shape quality of Q1 meshes: the volumes that mass lumping and the
// divergence checks use, the length that sets the explicit critical time steps, and the
// scaled Jacobian that flags inverted or badly distorted elements.

#include "mesh/mesh.hpp"

#include <array>
#include <cmath>

namespace cellspread {

/// Area of the bilinear quad p0 p1 p2 p3 (cyclic order) by 2x2 Gauss of |x_u x x_v|, with
///   x_u = a + v w,  x_v = b + u w,  a = p1 - p0,  b = p3 - p0,  w = p2 - p3 - p1 + p0.
/// Written this way w vanishes exactly for a parallelogram, so a unit square gives exactly 1.
inline double bilinear_face_area(const std::array<Vec<3>, 4>& p) {
  const Vec<3> a = p[1] - p[0];
  const Vec<3> b = p[3] - p[0];
  const Vec<3> w = (p[2] - p[3]) - (p[1] - p[0]);
  const double lo = 0.5 - 0.5 / std::sqrt(3.0);
  const double hi = 0.5 + 0.5 / std::sqrt(3.0);
  double area = 0.0;
  for (double u : {lo, hi}) {
    for (double v : {lo, hi}) area += 0.25 * (a + v * w).cross(b + u * w).norm();
  }
  return area;
}

/// Offset (0 or 1 per axis) of VTK corner `corner` on the unit reference square/cube:
/// quad4 (0,0) (1,0) (1,1) (0,1); hex8 the same at z = 0, then at z = 1.
template <int dim>
constexpr std::array<int, dim> reference_corner(int corner) {
  std::array<int, dim> offset{};
  const int in_square = corner % 4;
  offset[0] = (in_square == 1 || in_square == 2) ? 1 : 0;
  offset[1] = in_square >= 2 ? 1 : 0;
  if constexpr (dim == 3) offset[2] = corner / 4;
  return offset;
}

/// Inverse of reference_corner: the VTK corner at a reference offset.
template <int dim>
constexpr int vtk_corner(const std::array<int, dim>& offset) {
  const int in_square = offset[1] ? 3 - offset[0] : offset[0];
  if constexpr (dim == 3) return in_square + 4 * offset[2];
  return in_square;
}

/// Signed volume (area for dim = 2) of element e, m^3 (m^2), exact for the bilinear/trilinear
/// map: quad4 by the shoelace formula A = 1/2 sum_i (x_i y_{i+1} - x_{i+1} y_i); hex8 by the
/// divergence theorem over its six bilinear faces, V = 1/3 sum_f (c_f - x_0) . S_f with c_f
/// the mean of the face's corners and S_f = 1/2 d_1 x d_2 (diagonals), both exact for a
/// bilinear face. Negative if the element is inverted.
template <int dim>
double element_volume(const Mesh<dim>& mesh, int e);

/// Length of element e that limits the explicit time step, m:
///   hex8: V / max_f A_f (A_f the true area of the bilinear face by 2x2 Gauss),
///   quad4: A / max_i |edge_i|.
/// Equals h for a cube/square of side h.
template <int dim>
double characteristic_length(const Mesh<dim>& mesh, int e);

/// min over corners c of det[e_1, e_2, (e_3)] with e_i the unit vectors along the edges leaving
/// c, taken in right-handed order (along +xi, +eta, +zeta of the reference element; an edge
/// running towards -xi is counted with its sign flipped). 1 for a perfect cube/square, down to
/// 0 for a degenerate corner and negative for an inverted one.
template <int dim>
double scaled_jacobian(const Mesh<dim>& mesh, int e);

struct MeshQuality {
  double min_scaled_jacobian;
  double max_scaled_jacobian;
  double min_edge_length;            ///< shortest element edge, m
  double max_edge_length;            ///< longest element edge, m
  double min_characteristic_length;  ///< smallest characteristic_length over elements, m
  int smallest_element;              ///< element that has min_characteristic_length
  double total_volume;               ///< sum of element_volume, m^3 (m^2 in 2D)
};

/// Quality summary over all elements. Throws std::invalid_argument for a mesh without elements.
template <int dim>
MeshQuality mesh_quality(const Mesh<dim>& mesh);

}  // namespace cellspread
