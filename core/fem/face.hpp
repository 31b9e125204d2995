#pragma once
// Boundary faces of Q1 elements (a 2-node segment in 2D, a 4-node bilinear quad in 3D) and the
// quadrature every interface term uses: positions, area vectors and their derivatives with
// respect to the face's node positions.
//
// A face is parametrised over [-1, 1]^(dim-1) with the Q1 shape functions of its corners in
// the order of Mesh<dim>::Face. At a quadrature point with weight w the area vector is
//   2D: a = w (t_y, -t_x),          t = dx/dxi
//   3D: a = w (x_xi x x_eta)
// which has length w dA and points outward for an outward-oriented face. An energy
// sum_q gamma |a_q| is then the tension energy gamma A, and sum_q c . a_q the flux of c.

#include "mesh/mesh.hpp"

#include <array>
#include <vector>

namespace cellspread {

template <int dim>
using FaceCorners = std::array<Vec<dim>, Mesh<dim>::nodes_per_face>;

template <int dim>
using FaceGradient = std::array<Vec<dim>, Mesh<dim>::nodes_per_face>;

/// Number of points of the Gauss-Legendre rule of `order` points per direction on a face.
template <int dim>
constexpr int face_point_count(int order) {
  return dim == 2 ? order : order * order;
}

/// One quadrature point of a face.
template <int dim>
struct FacePoint {
  Vec<dim> x;                                          ///< position, m
  Vec<dim> area;                                       ///< area vector w n dA, m^2 (m in 2D)
  std::array<double, Mesh<dim>::nodes_per_face> shape; ///< shape functions at the point
};

/// The parent-domain data of quadrature point q: its Gauss weight, the corners' shape
/// functions and their parametric derivatives dN/dxi, dN/deta (d_eta unused in 2D). Terms
/// that need surface gradients (strains, rates) build tangents g_a = sum_i dN_i/dxi_a x_i.
template <int dim>
struct FaceReferencePoint {
  double weight;
  std::array<double, Mesh<dim>::nodes_per_face> shape;
  std::array<double, Mesh<dim>::nodes_per_face> d_xi;
  std::array<double, Mesh<dim>::nodes_per_face> d_eta;
};

/// Point q (0 <= q < face_point_count<dim>(order)) of the `order`-point Gauss rule per
/// direction, order in 1..4, in the parent domain.
template <int dim>
FaceReferencePoint<dim> face_reference_point(int order, int q);

/// Point q (0 <= q < face_point_count<dim>(order)) of the `order`-point Gauss rule per
/// direction, order in 1..4.
template <int dim>
FacePoint<dim> face_point(const FaceCorners<dim>& corners, int order, int q);

/// d (c . a_q) / d x_i for each corner i, with c held fixed: the derivative of a flux.
template <int dim>
FaceGradient<dim> area_flux_gradient(const FaceCorners<dim>& corners, int order, int q, const Vec<dim>& c);

/// d |a_q| / d x_i for each corner i: the derivative of the area carried by point q.
template <int dim>
FaceGradient<dim> area_length_gradient(const FaceCorners<dim>& corners, int order, int q);

/// The current positions of a face's corners.
template <int dim>
FaceCorners<dim> face_corners(const std::vector<Vec<dim>>& x, const typename Mesh<dim>::Face& face) {
  FaceCorners<dim> corners;
  for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) corners[a] = x[face[a]];
  return corners;
}

}  // namespace cellspread
