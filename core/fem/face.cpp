#include "fem/face.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cellspread {

namespace {

struct GaussRule {
  std::array<double, kMaxFaceQuadratureOrder> points;
  std::array<double, kMaxFaceQuadratureOrder> weights;
};

/// The Gauss-Legendre rules on [-1, 1] of 1 to kMaxFaceQuadratureOrder points (nodes and weights
/// to 19 digits, as tabulated by GSL's gsl_integration_glfixed; tests/test_face.cpp checks them
/// against it and against the exact integrals of the monomials up to degree 2 n - 1).
const GaussRule& gauss_rule(int order) {
  static const std::array<GaussRule, kMaxFaceQuadratureOrder> rules = {{
      {{0.0}, {2.0}},
      {{-0.5773502691896257645, 0.5773502691896257645}, {1.0, 1.0}},
      {{-0.7745966692414833770, 0.0, 0.7745966692414833770}, {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0}},
      {{-0.8611363115940525752, -0.3399810435848562648, 0.3399810435848562648, 0.8611363115940525752},
       {0.3478548451374538574, 0.6521451548625461426, 0.6521451548625461426, 0.3478548451374538574}},
      {{-0.9061798459386639637, -0.5384693101056831077, 0.0, 0.5384693101056831077, 0.9061798459386639637},
       {0.2369268850561890849, 0.4786286704993664709, 0.5688888888888888884, 0.4786286704993664709,
        0.2369268850561890849}},
      {{-0.9324695142031520501, -0.6612093864662644815, -0.2386191860831969047, 0.2386191860831969047,
        0.6612093864662644815, 0.9324695142031520501},
       {0.1713244923791703567, 0.3607615730481386063, 0.4679139345726910371, 0.4679139345726910371,
        0.3607615730481386063, 0.1713244923791703567}},
      {{-0.9491079123427584863, -0.7415311855993944601, -0.4058451513773971842, 0.0, 0.4058451513773971842,
        0.7415311855993944601, 0.9491079123427584863},
       {0.1294849661688697029, 0.2797053914892766446, 0.3818300505051189231, 0.4179591836734694033,
        0.3818300505051189231, 0.2797053914892766446, 0.1294849661688697029}},
      {{-0.9602898564975362872, -0.7966664774136267280, -0.5255324099163289908, -0.1834346424956498078,
        0.1834346424956498078, 0.5255324099163289908, 0.7966664774136267280, 0.9602898564975362872},
       {0.1012285362903762587, 0.2223810344533744821, 0.3137066458778872691, 0.3626837833783619902,
        0.3626837833783619902, 0.3137066458778872691, 0.2223810344533744821, 0.1012285362903762587}},
  }};
  check_face_quadrature_order(order);
  return rules[order - 1];
}

}  // namespace

void check_face_quadrature_order(int order) {
  if (order < 1 || order > kMaxFaceQuadratureOrder) {
    throw std::invalid_argument("face quadrature order must be 1 to " + std::to_string(kMaxFaceQuadratureOrder));
  }
}

template <int dim>
FaceReferencePoint<dim> face_reference_point(int order, int q) {
  const GaussRule& rule = gauss_rule(order);
  FaceReferencePoint<dim> p{};
  if constexpr (dim == 2) {
    const double xi = rule.points[q];
    p.weight = rule.weights[q];
    p.shape = {0.5 * (1.0 - xi), 0.5 * (1.0 + xi)};
    p.d_xi = {-0.5, 0.5};
  } else {
    const int i = q % order, j = q / order;
    const double xi = rule.points[i], eta = rule.points[j];
    p.weight = rule.weights[i] * rule.weights[j];
    // Corners counter-clockwise: (-1,-1), (1,-1), (1,1), (-1,1).
    const double sx[4] = {-1, 1, 1, -1}, sy[4] = {-1, -1, 1, 1};
    for (int a = 0; a < 4; ++a) {
      p.shape[a] = 0.25 * (1 + sx[a] * xi) * (1 + sy[a] * eta);
      p.d_xi[a] = 0.25 * sx[a] * (1 + sy[a] * eta);
      p.d_eta[a] = 0.25 * sy[a] * (1 + sx[a] * xi);
    }
  }
  return p;
}

namespace {

template <int dim>
using ReferencePoint = FaceReferencePoint<dim>;

/// face_reference_point from a table built once (the rules of every order): the face-point
/// functions below run per face and point every step, the rule's shape functions need not.
template <int dim>
const ReferencePoint<dim>& reference_point(int order, int q) {
  static const auto table = [] {
    std::array<std::array<ReferencePoint<dim>, max_face_point_count<dim>()>, kMaxFaceQuadratureOrder> points{};
    for (int rule = 1; rule <= kMaxFaceQuadratureOrder; ++rule) {
      for (int point = 0; point < face_point_count<dim>(rule); ++point) {
        points[rule - 1][point] = face_reference_point<dim>(rule, point);
      }
    }
    return points;
  }();
  check_face_quadrature_order(order);
  return table[order - 1][q];
}

template <int dim>
Vec<dim> area_of(const FaceCorners<dim>& corners, const ReferencePoint<dim>& p, Vec<dim>& x_xi, Vec<dim>& x_eta) {
  x_xi.setZero();
  x_eta.setZero();
  for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) {
    x_xi += p.d_xi[a] * corners[a];
    if constexpr (dim == 3) x_eta += p.d_eta[a] * corners[a];
  }
  if constexpr (dim == 2) {
    return p.weight * Vec<2>(x_xi[1], -x_xi[0]);
  } else {
    return p.weight * x_xi.cross(x_eta);
  }
}

template <int dim>
Vec<dim> position_of(const FaceCorners<dim>& corners, const ReferencePoint<dim>& p) {
  Vec<dim> x = Vec<dim>::Zero();
  for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) x += p.shape[a] * corners[a];
  return x;
}

/// The revolved derivative from the planar one (file comment of face.hpp):
/// 2 pi [N_i planar_value e_r + r_q planar_gradient_i].
template <int dim>
FaceGradient<dim> revolve_gradient(const ReferencePoint<dim>& p, double radius, double planar_value,
                                   FaceGradient<dim> gradient) {
  constexpr double two_pi = 2.0 * std::numbers::pi;
  for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) {
    gradient[a] *= two_pi * radius;
    gradient[a][0] += two_pi * p.shape[a] * planar_value;
  }
  return gradient;
}

}  // namespace

template <int dim>
FacePoint<dim> face_point(const FaceCorners<dim>& corners, int order, int q, SurfaceGeometry geometry) {
  const ReferencePoint<dim>& p = reference_point<dim>(order, q);
  FacePoint<dim> point;
  Vec<dim> x_xi, x_eta;
  point.area = area_of<dim>(corners, p, x_xi, x_eta);
  point.x = position_of<dim>(corners, p);
  point.shape = p.shape;
  if (geometry == SurfaceGeometry::revolved) {
    check_surface_geometry<dim>(geometry);
    point.area *= 2.0 * std::numbers::pi * point.x[0];
  }
  return point;
}

namespace {

/// d (c . a) / d x_a at the point p whose tangents x_xi, x_eta area_of gave.
template <int dim>
FaceGradient<dim> flux_gradient_from_tangents(const ReferencePoint<dim>& p, const Vec<dim>& x_xi,
                                              const Vec<dim>& x_eta, const Vec<dim>& c) {
  FaceGradient<dim> gradient;
  for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) {
    if constexpr (dim == 2) {
      // c . a = w (c_x t_y - c_y t_x) with t = sum_a d_xi_a x_a.
      gradient[a] = p.weight * p.d_xi[a] * Vec<2>(-c[1], c[0]);
    } else {
      // c . (x_xi x x_eta): d/dx_a = d_xi_a (x_eta x c) + d_eta_a (c x x_xi).
      gradient[a] = p.weight * (p.d_xi[a] * x_eta.cross(c) + p.d_eta[a] * c.cross(x_xi));
    }
  }
  return gradient;
}

}  // namespace

template <int dim>
FaceGradient<dim> area_flux_gradient(const FaceCorners<dim>& corners, int order, int q, const Vec<dim>& c,
                                     SurfaceGeometry geometry) {
  const ReferencePoint<dim>& p = reference_point<dim>(order, q);
  Vec<dim> x_xi, x_eta;
  const Vec<dim> area = area_of<dim>(corners, p, x_xi, x_eta);
  const FaceGradient<dim> planar = flux_gradient_from_tangents<dim>(p, x_xi, x_eta, c);
  if (geometry == SurfaceGeometry::planar) return planar;
  check_surface_geometry<dim>(geometry);
  return revolve_gradient<dim>(p, position_of<dim>(corners, p)[0], c.dot(area), planar);
}

template <int dim>
FaceGradient<dim> area_length_gradient(const FaceCorners<dim>& corners, int order, int q, SurfaceGeometry geometry) {
  const ReferencePoint<dim>& p = reference_point<dim>(order, q);
  Vec<dim> x_xi, x_eta;
  const Vec<dim> area = area_of<dim>(corners, p, x_xi, x_eta);
  const double length = area.norm();
  // d|a| = n . da with n = a / |a|: the flux gradient with c = n.
  const FaceGradient<dim> planar =
      flux_gradient_from_tangents<dim>(p, x_xi, x_eta, length > 0.0 ? Vec<dim>(area / length) : Vec<dim>::Zero());
  if (geometry == SurfaceGeometry::planar) return planar;
  check_surface_geometry<dim>(geometry);
  return revolve_gradient<dim>(p, position_of<dim>(corners, p)[0], length, planar);
}

template FaceReferencePoint<2> face_reference_point<2>(int, int);
template FaceReferencePoint<3> face_reference_point<3>(int, int);
template FacePoint<2> face_point<2>(const FaceCorners<2>&, int, int, SurfaceGeometry);
template FacePoint<3> face_point<3>(const FaceCorners<3>&, int, int, SurfaceGeometry);
template FaceGradient<2> area_flux_gradient<2>(const FaceCorners<2>&, int, int, const Vec<2>&, SurfaceGeometry);
template FaceGradient<3> area_flux_gradient<3>(const FaceCorners<3>&, int, int, const Vec<3>&, SurfaceGeometry);
template FaceGradient<2> area_length_gradient<2>(const FaceCorners<2>&, int, int, SurfaceGeometry);
template FaceGradient<3> area_length_gradient<3>(const FaceCorners<3>&, int, int, SurfaceGeometry);

}  // namespace cellspread
