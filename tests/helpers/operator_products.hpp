#pragma once
// The bilinear products of a linear operator's two applications, for checking that it is
// symmetric (u . K w = w . K u) and of one sign (w . K w): given k_w = K w and k_u = K u.

#include "mesh/mesh.hpp"

#include <cmath>
#include <vector>

namespace cellspread::fixtures {

struct OperatorProducts {
  double u_k_w = 0.0;      ///< u . K w
  double w_k_u = 0.0;      ///< w . K u
  double w_k_w = 0.0;      ///< w . K w
  double magnitude = 0.0;  ///< sum |u_i . (K w)_i|: the scale of u . K w's round-off
};

template <int dim>
OperatorProducts operator_products(const std::vector<Vec<dim>>& u, const std::vector<Vec<dim>>& w,
                                   const std::vector<Vec<dim>>& k_u, const std::vector<Vec<dim>>& k_w) {
  OperatorProducts p;
  for (std::size_t i = 0; i < u.size(); ++i) {
    p.u_k_w += u[i].dot(k_w[i]);
    p.w_k_u += w[i].dot(k_u[i]);
    p.w_k_w += w[i].dot(k_w[i]);
    p.magnitude += std::abs(u[i].dot(k_w[i]));
  }
  return p;
}

}  // namespace cellspread::fixtures
