#pragma once
// Monomial (modal) form of Q1 element fields, shared by the kernels that integrate at the
// 2^dim Gauss points (cell/fluid_kernel.cpp, substrate/elastic_kernel.cpp, cell/director_update.cpp, cell/nematic_stress.cpp). With the unnormalised
// coefficients U_k = sum_a psi_k(a) u_a of a nodal field u (binary corner order, fem/q1.hpp),
// du/dxi at a Gauss point is a sum of 2^(dim-1) mode vectors per axis instead of 2^dim nodal
// ones, and nodal reactions G grad_xi N_a summed over the points come back from one synthesis
// per element: about half the flops of the nodal form.

#include "fem/q1.hpp"

#include <array>
#include <numbers>

namespace cellspread {

template <int dim>
constexpr int nodes_per_element = Q1<dim>::node_count;

template <int dim>
using CornerVectors = std::array<Vec<dim>, nodes_per_element<dim>>;

/// Index of VTK corner a in binary (tensor-product) order, i = sum_d offset_d 2^d. The monomial
/// transforms below work in binary order so each axis is one butterfly pass.
template <int dim>
constexpr int binary_index(int corner) {
  const auto offset = reference_corner<dim>(corner);
  int index = 0;
  for (int d = 0; d < dim; ++d) index |= offset[d] << d;
  return index;
}

/// In place, binary order: nodal values u_a -> unnormalised monomial coefficients
/// sum_a psi_k(a) u_a (fem/q1.hpp). One butterfly per axis: (u(-1), u(+1)) -> (sum, difference).
/// Value: Vec<dim>, or the padded SIMD lanes of the cell kernel (FluidLanes).
template <int dim, typename Value>
[[gnu::always_inline]] inline void monomial_analysis(std::array<Value, nodes_per_element<dim>>& values) {
#pragma GCC unroll 3
  for (int d = 0; d < dim; ++d) {
    const int bit = 1 << d;
#pragma GCC unroll 8
    for (int i = 0; i < nodes_per_element<dim>; ++i) {
      if (i & bit) continue;
      const Value minus_side = values[i];
      const Value plus_side = values[i | bit];
      values[i] = plus_side + minus_side;
      values[i | bit] = plus_side - minus_side;
    }
  }
}

/// In place, binary order: coefficients r_k -> nodal values sum_k psi_k(a) r_k (the inverse of
/// monomial_analysis up to the factor 2^dim).
template <int dim, typename Value>
[[gnu::always_inline]] inline void monomial_synthesis(std::array<Value, nodes_per_element<dim>>& values) {
#pragma GCC unroll 3
  for (int d = 0; d < dim; ++d) {
    const int bit = 1 << d;
#pragma GCC unroll 8
    for (int i = 0; i < nodes_per_element<dim>; ++i) {
      if (i & bit) continue;
      const Value even = values[i];
      const Value odd = values[i | bit];
      values[i] = even - odd;
      values[i | bit] = even + odd;
    }
  }
}

/// dpsi_k/dxi_d at Gauss point q (xi_q = xi_corner(q) / sqrt(3)), divided by 2^dim:
/// prod over the other axes e of mask k of xi_{q,e}, zero when k does not contain d. With
/// U_k = sum_a psi_k(a) u_a this gives du/dxi_d (xi_q) = sum_k slope(q, d, k) U_k, since
/// N_a = 2^-dim sum_k psi_k(a) psi_k(xi) (fem/q1.hpp).
template <int dim>
constexpr std::array<std::array<std::array<double, nodes_per_element<dim>>, dim>, nodes_per_element<dim>>
make_mode_slopes() {
  std::array<std::array<std::array<double, nodes_per_element<dim>>, dim>, nodes_per_element<dim>> slopes{};
  for (int q = 0; q < nodes_per_element<dim>; ++q) {
    for (int d = 0; d < dim; ++d) {
      for (int k = 0; k < nodes_per_element<dim>; ++k) {
        double slope = 0.0;
        if (k & (1 << d)) {
          slope = 1.0 / nodes_per_element<dim>;
          for (int e = 0; e < dim; ++e) {
            if (e != d && (k & (1 << e))) slope *= Q1<dim>::corner_sign(q, e) * std::numbers::inv_sqrt3;
          }
        }
        slopes[q][d][k] = slope;
      }
    }
  }
  return slopes;
}

template <int dim>
constexpr auto mode_slopes = make_mode_slopes<dim>();

/// du/dxi at Gauss point q from the monomial modes of u: column d = sum_{k contains d} slope U_k,
/// 2^(dim-1) vector terms per column instead of 2^dim nodal ones.
template <int dim>
[[gnu::always_inline]] inline typename Q1<dim>::Tensor modal_reference_gradient(const CornerVectors<dim>& modes,
                                                                               int q) {
  typename Q1<dim>::Tensor gradient = Q1<dim>::Tensor::Zero();
#pragma GCC unroll 3
  for (int d = 0; d < dim; ++d) {
#pragma GCC unroll 8
    for (int k = 1; k < nodes_per_element<dim>; ++k) {
      if (k & (1 << d)) gradient.col(d) += mode_slopes<dim>[q][d][k] * modes[k];
    }
  }
  return gradient;
}

/// The transpose of modal_reference_gradient: reactions_k += sum_d slope(q, d, k) G e_d, so
/// that monomial_synthesis of the reactions gives the nodal vectors G grad_xi N_a(xi_q).
template <int dim>
[[gnu::always_inline]] inline void accumulate_modal_reactions(const typename Q1<dim>::Tensor& G, int q,
                                                              CornerVectors<dim>& reactions) {
#pragma GCC unroll 3
  for (int d = 0; d < dim; ++d) {
#pragma GCC unroll 8
    for (int k = 1; k < nodes_per_element<dim>; ++k) {
      if (k & (1 << d)) reactions[k] += mode_slopes<dim>[q][d][k] * G.col(d);
    }
  }
}

}  // namespace cellspread
