#pragma once
// The Q1 isoparametric element, one template for both dimensions: quad4 for dim = 2, hex8 for
// dim = 3. Reference element [-1, 1]^dim, corners in VTK order (mesh/mesh.hpp):
//   quad4: (-1,-1) (1,-1) (1,1) (-1,1); hex8: the same at zeta = -1, then at zeta = +1.
//
// Plane strain in 2D: every tensor is the in-plane 2x2 block, the out-of-plane strain and
// rate of deformation are zero, and the body has a thickness of 1 m, so 2D "volumes" are areas
// (m^2 = m^3 per metre of depth), forces are N per metre of depth, masses kg per metre and
// energies J per metre.
//
// Monomial basis. Every Q1 field is a combination of the 2^dim monomials
//   psi_k(xi) = prod_{d in k} xi_d,   k a bit mask over the axes (bit d = xi_{d+1}),
// i.e. 1, xi, eta, xi eta (, zeta, xi zeta, eta zeta, xi eta zeta). Their values at the corners
// are +-1 and mutually orthogonal, sum_a psi_k(a) psi_m(a) = 2^dim delta_km, so the nodal
// values u_a of a field and its monomial coefficients c_k are related by
//   u_a = sum_k psi_k(a) c_k,   c_k = 2^-dim sum_a psi_k(a) u_a,
// and N_a(xi) = 2^-dim sum_k psi_k(a) psi_k(xi). The masks with two or more bits are the
// hourglass patterns (Flanagan & Belytschko's base vectors h): one in 2D, four in 3D.

#include "mesh/mesh.hpp"
#include "mesh/quality.hpp"

#include <Eigen/Core>

#include <array>
#include <bit>
#include <cmath>

namespace cellspread {

template <int dim>
struct Q1 {
  static_assert(dim == 2 || dim == 3, "Q1 is quad4 (dim = 2) or hex8 (dim = 3)");

  static constexpr int node_count = 1 << dim;         ///< corners per element
  static constexpr int gauss_point_count = 1 << dim;  ///< points of the 2 x ... x 2 Gauss rule
  static constexpr int mode_count = 1 << dim;         ///< monomials psi_k (and corners)

  using Point = Vec<dim>;                                       ///< reference point xi
  using Tensor = Eigen::Matrix<double, dim, dim>;               ///< a dim x dim tensor
  using NodalValues = Eigen::Matrix<double, node_count, 1>;     ///< one scalar per corner
  using NodalVectors = Eigen::Matrix<double, dim, node_count>;  ///< column a: vector of corner a
  using NodalGradients = NodalVectors;                          ///< column a: gradient of N_a

  /// Reference coordinate (+-1) of corner `a` along axis `d`, VTK order.
  static constexpr int corner_sign(int a, int d) { return 2 * reference_corner<dim>(a)[d] - 1; }

  /// Reference coordinates xi_a in {-1, 1}^dim of corner `a`.
  static Point corner(int a) {
    Point xi;
    for (int d = 0; d < dim; ++d) xi[d] = corner_sign(a, d);
    return xi;
  }

  /// psi_k(xi_a) = prod_{d in k} xi_{a,d} = +-1: monomial k at corner a (see the file comment).
  static constexpr int monomial_sign(int k, int a) {
    int sign = 1;
    for (int d = 0; d < dim; ++d) {
      if (k & (1 << d)) sign *= corner_sign(a, d);
    }
    return sign;
  }

  /// True for the hourglass patterns: monomials of degree >= 2 (xi eta, ..., xi eta zeta).
  static constexpr bool is_hourglass_mode(int k) { return std::popcount(static_cast<unsigned>(k)) >= 2; }
  /// How many of the modes are hourglass modes: all but the constant and the dim linear ones.
  static constexpr int hourglass_mode_count = (1 << dim) - dim - 1;

  /// N_a(xi) = prod_d (1 + xi_{a,d} xi_d) / 2.
  static NodalValues shape_functions(const Point& xi) {
    NodalValues values;
    for (int a = 0; a < node_count; ++a) {
      double value = 1.0;
      for (int d = 0; d < dim; ++d) value *= 0.5 * (1.0 + corner_sign(a, d) * xi[d]);
      values[a] = value;
    }
    return values;
  }

  /// dN_a/dxi_d at xi: column a is the reference gradient of N_a.
  static NodalGradients reference_gradients(const Point& xi) {
    NodalGradients gradients;
    for (int a = 0; a < node_count; ++a) {
      for (int d = 0; d < dim; ++d) {
        double value = 0.5 * corner_sign(a, d);
        for (int other = 0; other < dim; ++other) {
          if (other != d) value *= 0.5 * (1.0 + corner_sign(a, other) * xi[other]);
        }
        gradients(d, a) = value;
      }
    }
    return gradients;
  }

  /// Gauss point q of the 2^dim-point rule: xi_q = xi_a / sqrt(3) with a = q (VTK order), so
  /// point q is the one nearest corner q. Exact for polynomials of degree 3 in each variable.
  static Point gauss_point(int q) { return corner(q) / std::sqrt(3.0); }

  /// Weight of every point of the rule on [-1, 1]^dim (they sum to 2^dim, the reference volume).
  static constexpr double gauss_weight = 1.0;

  /// Isoparametric Jacobian J_ij = dx_i/dxi_j = sum_a x_{a,i} dN_a/dxi_j.
  static Tensor jacobian(const NodalVectors& corners, const NodalGradients& reference_gradient) {
    return corners * reference_gradient.transpose();
  }
};

}  // namespace cellspread
