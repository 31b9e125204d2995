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
//
// Revolved (an axisymmetric scene, dim 2, coordinates (r, z), r >= 0): the segment stands for
// the surface of revolution it sweeps about r = 0, and its point carries the ring of radius
// r_q = x_q . e_r,
//   a_rev = 2 pi r_q a,
// in the meridional plane (the ring's outward normal at azimuth 0), of length 2 pi r_q w dl:
// sum_q gamma |a_rev_q| is gamma times the frustum's area pi (r_a + r_b) l exactly for any
// order >= 1 (r is linear along the segment). Its derivatives add the ring's growth,
//   d(c . a_rev)/dx_i = 2 pi [N_i (c . a) e_r + r_q d(c . a)/dx_i],
//   d|a_rev|/dx_i     = 2 pi [N_i |a| e_r + r_q d|a|/dx_i],
// so every interface term written with these functions is axisymmetric by passing
// SurfaceGeometry::revolved: the energies are J of the whole revolved surface and the forces N
// on whole nodal rings.

#include "mesh/mesh.hpp"

#include <array>
#include <stdexcept>
#include <vector>

namespace cellspread {

/// How a face's area vectors are measured: as the face itself (3D, or a 2D plane-strain
/// segment per metre of depth) or, for dim 2 only, as the surface the segment sweeps about the
/// axis r = 0 (an axisymmetric scene). See the file comment.
enum class SurfaceGeometry { planar, revolved };

template <int dim>
using FaceCorners = std::array<Vec<dim>, Mesh<dim>::nodes_per_face>;

template <int dim>
using FaceGradient = std::array<Vec<dim>, Mesh<dim>::nodes_per_face>;

/// Number of points of the Gauss-Legendre rule of `order` points per direction on a face.
template <int dim>
constexpr int face_point_count(int order) {
  return dim == 2 ? order : order * order;
}

/// The face rules run from 1 to this many Gauss points per direction. The tensions, the friction
/// and the surface elasticity take 1 to 4 (their integrands vary on the scale of the face itself);
/// the adhesion all of them (its pair kernel varies on the scale of the gap, finer than a face: its
/// sliding corrugation falls with the order, AdhesionTerm.SlidingForceOfAFlatBlockIsTheQuadratures
/// Corrugation).
inline constexpr int kMaxFaceQuadratureOrder = 8;

template <int dim>
constexpr int max_face_point_count() {
  return face_point_count<dim>(kMaxFaceQuadratureOrder);
}

/// Throws std::invalid_argument unless 1 <= order <= kMaxFaceQuadratureOrder.
void check_face_quadrature_order(int order);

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
/// direction, order in 1..kMaxFaceQuadratureOrder, in the parent domain.
template <int dim>
FaceReferencePoint<dim> face_reference_point(int order, int q);

/// Point q (0 <= q < face_point_count<dim>(order)) of the `order`-point Gauss rule per
/// direction, order in 1..kMaxFaceQuadratureOrder. SurfaceGeometry::revolved (dim 2 only;
/// std::invalid_argument in 3D) gives the ring's area vector 2 pi r_q a.
template <int dim>
FacePoint<dim> face_point(const FaceCorners<dim>& corners, int order, int q,
                          SurfaceGeometry geometry = SurfaceGeometry::planar);

/// d (c . a_q) / d x_i for each corner i, with c held fixed: the derivative of a flux.
template <int dim>
FaceGradient<dim> area_flux_gradient(const FaceCorners<dim>& corners, int order, int q, const Vec<dim>& c,
                                     SurfaceGeometry geometry = SurfaceGeometry::planar);

/// d |a_q| / d x_i for each corner i: the derivative of the area carried by point q.
template <int dim>
FaceGradient<dim> area_length_gradient(const FaceCorners<dim>& corners, int order, int q,
                                       SurfaceGeometry geometry = SurfaceGeometry::planar);

/// Throws std::invalid_argument for SurfaceGeometry::revolved in 3D (a term's constructor check).
template <int dim>
void check_surface_geometry(SurfaceGeometry geometry) {
  if (dim == 3 && geometry == SurfaceGeometry::revolved) {
    throw std::invalid_argument("a revolved surface geometry needs a 2D (r, z) mesh");
  }
}

/// The current positions of a face's corners.
template <int dim>
FaceCorners<dim> face_corners(const std::vector<Vec<dim>>& x, const typename Mesh<dim>::Face& face) {
  FaceCorners<dim> corners;
  for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) corners[a] = x[face[a]];
  return corners;
}

}  // namespace cellspread
