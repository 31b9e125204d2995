#pragma once
// The Q1 quad in the meridional half-plane of an axisymmetric body: coordinates (r, z), r >= 0
// the distance from the axis (the first coordinate) and z the axial one (the second), the body
// the quad's revolution about r = 0 with no swirl. The element math of every axisymmetric
// term: the hoop components and the weight 2 pi R of the revolved volume.
//
// Total Lagrangian, reference (R, Z), current (r, z) = x(R, Z). The deformation gradient is
//   F = [[dr/dR, dr/dZ, 0], [dz/dR, dz/dZ, 0], [0, 0, r / R]]
// (the hoop stretch of the ring of radius R is r / R). The element's reference volume element
// is dV0 = 2 pi R det J0 dxi, R = sum_a N_a R_a at the point. For a stored energy W(F) per
// reference volume the element's energy is E = sum_q W(F_q) dV0_q and the nodal forces its
// minus gradient,
//   f_a,r = - sum_q (P_rR dN_a/dR + P_rZ dN_a/dZ + P_thth N_a / R) dV0_q,
//   f_a,z = - sum_q (P_zR dN_a/dR + P_zZ dN_a/dZ) dV0_q,
// with P = dW/dF the first Piola-Kirchhoff stress: exact derivatives of the quadrature's energy
// (tests/test_axisymmetric.cpp checks them by central differences). With the weight 2 pi R, E
// is in joules of the whole revolved element and f in newtons on a whole nodal ring.
// Nodes on the axis (R = 0) carry no hoop term at a Gauss point (R_q > 0 inside the element)
// and are held radially by the scene.

#include "fem/q1.hpp"

#include <Eigen/Core>
#include <Eigen/LU>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

namespace cellspread {

/// The reference geometry of one axisymmetric Gauss point: the shape values, their reference
/// gradients d/dR, d/dZ (columns), the reference radius R and the weight 2 pi R det J0 w.
struct AxisymmetricGaussPoint {
  Q1<2>::NodalValues shape;
  Q1<2>::NodalGradients gradients;  ///< column a: (dN_a/dR, dN_a/dZ)
  double radius;                    ///< R at the point, m (> 0 inside an element off the axis)
  double weighted_volume;           ///< 2 pi R det J0 w, m^3 of the revolved body
};

/// Point q of the 2 x 2 Gauss rule on the element whose reference corners are `reference`.
inline AxisymmetricGaussPoint axisymmetric_gauss_point(const Q1<2>::NodalVectors& reference, int q) {
  const Q1<2>::Point xi = Q1<2>::gauss_point(q);
  const Q1<2>::NodalGradients reference_gradients = Q1<2>::reference_gradients(xi);
  const Q1<2>::Tensor jacobian = Q1<2>::jacobian(reference, reference_gradients);
  AxisymmetricGaussPoint point;
  point.shape = Q1<2>::shape_functions(xi);
  point.gradients = jacobian.inverse().transpose() * reference_gradients;
  point.radius = reference.row(0).dot(point.shape.transpose());
  point.weighted_volume = 2.0 * std::numbers::pi * point.radius * jacobian.determinant() * Q1<2>::gauss_weight;
  return point;
}

/// F at the point (3 x 3, hoop last) from the current corners.
inline Eigen::Matrix3d axisymmetric_deformation_gradient(const AxisymmetricGaussPoint& point,
                                                         const Q1<2>::NodalVectors& current) {
  const Eigen::Matrix2d meridional = current * point.gradients.transpose();
  Eigen::Matrix3d f = Eigen::Matrix3d::Zero();
  f.topLeftCorner<2, 2>() = meridional;
  f(2, 2) = current.row(0).dot(point.shape.transpose()) / point.radius;
  return f;
}

/// The element's stored energy (J, the revolved ring) and its nodal forces f = -dE/dx (N, on
/// the nodal rings; columns in corner order) for a law whose `stress(F, energy)` returns the
/// first Piola-Kirchhoff stress P (Pa) and sets W (J per reference m^3).
template <class Law>
double axisymmetric_element_forces(const Law& law, const Q1<2>::NodalVectors& reference,
                                   const Q1<2>::NodalVectors& current, Q1<2>::NodalVectors& forces) {
  std::array<AxisymmetricGaussPoint, Q1<2>::gauss_point_count> points;
  for (int q = 0; q < Q1<2>::gauss_point_count; ++q) points[q] = axisymmetric_gauss_point(reference, q);
  double smallest_jacobian = 0.0;
  return axisymmetric_element_forces(law, points, current, forces, smallest_jacobian);
}

/// The same from the element's Gauss points computed once (they are the reference's: total
/// Lagrangian), and the smallest det F over the points into `smallest_jacobian` (an inversion
/// check from the same pass).
template <class Law>
double axisymmetric_element_forces(const Law& law,
                                   const std::array<AxisymmetricGaussPoint, Q1<2>::gauss_point_count>& points,
                                   const Q1<2>::NodalVectors& current, Q1<2>::NodalVectors& forces,
                                   double& smallest_jacobian) {
  forces.setZero();
  double energy = 0.0;
  smallest_jacobian = std::numeric_limits<double>::infinity();
  for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
    const AxisymmetricGaussPoint& point = points[q];
    const Eigen::Matrix3d f = axisymmetric_deformation_gradient(point, current);
    const double jacobian = f.determinant();
    // NaN wins (a blown-up state must fail the check), then the smallest.
    if (!std::isnan(smallest_jacobian) && (std::isnan(jacobian) || jacobian < smallest_jacobian)) {
      smallest_jacobian = jacobian;
    }
    double density = 0.0;
    const Eigen::Matrix3d stress = law.stress(f, density);
    energy += density * point.weighted_volume;
    const Eigen::Matrix2d meridional = stress.topLeftCorner<2, 2>();
    const double hoop = stress(2, 2);
    // dE/dx_a = sum_q (P : dF/dx_a) dV0: the meridional block against grad N_a, the hoop
    // stress against dF_thth/dr_a = N_a / R.
    Q1<2>::NodalVectors gradient = meridional * point.gradients;
    gradient.row(0) += (hoop / point.radius) * point.shape.transpose();
    forces -= point.weighted_volume * gradient;
  }
  return energy;
}

}  // namespace cellspread
