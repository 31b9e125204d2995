#pragma once
// Four Q1 elements side by side (util/simd.hpp): the lane forms of the modal helpers of
// fem/q1_modes.hpp and of a small tensor's determinant and inverse, for the batched element
// passes (cell/fluid_kernel.cpp, substrate/elastic_kernel.cpp, cell/director_update.cpp, cell/nematic_stress.cpp). A Batch is any type with
// `int nodes[4][corners]` (VTK corner order; an unused lane repeats lane 0's nodes). Each lane
// computes what the scalar form computes; against Eigen's small products and inverse, which may
// sum in another order, they agree to round-off.

#include "fem/q1_modes.hpp"
#include "util/simd.hpp"

#include <array>
#include <span>

namespace cellspread {

/// A dim x dim tensor of four elements side by side (row, column).
template <int dim>
struct LaneTensor {
  Lanes4 entry[dim][dim];
};

/// Monomial modes of a nodal field for four elements, binary order (fem/q1_modes.hpp).
template <int dim>
using LaneModes = std::array<LaneVector<dim>, nodes_per_element<dim>>;

/// Component i of the nodal vector v at corner a of a batch's four elements, side by side, into
/// lanes (lane l from batch.nodes[l][a]). An out-parameter: returning a 32-byte vector from a
/// function compiled for SSE2 changes the ABI (GCC -Wpsabi).
template <int dim, class Batch>
[[gnu::always_inline]] inline void gather_lanes(const Batch& batch, std::span<const Vec<dim>> v, int a, int i,
                                                Lanes4& lanes) {
  lanes = Lanes4{v[batch.nodes[0][a]][i], v[batch.nodes[1][a]][i], v[batch.nodes[2][a]][i], v[batch.nodes[3][a]][i]};
}

/// The monomial modes of the nodal field u on the batch's elements; with relative_to_corner_0
/// of u - u(corner 0) instead (positions: the transforms then subtract numbers of the element's
/// size, as position_modes in cell/nematic_stress.cpp).
template <int dim, bool relative_to_corner_0, class Batch>
[[gnu::always_inline]] inline void gather_modes(const Batch& batch, std::span<const Vec<dim>> u,
                                                LaneModes<dim>& modes) {
  for (int a = 0; a < nodes_per_element<dim>; ++a) {
    const int i = binary_index<dim>(a);
    for (int c = 0; c < dim; ++c) gather_lanes<dim>(batch, u, a, c, modes[i].component[c]);
  }
  if constexpr (relative_to_corner_0) {
    const LaneVector<dim> origin = modes[binary_index<dim>(0)];
    for (auto& mode : modes) mode = mode - origin;
  }
  monomial_analysis<dim>(modes);
}

/// du/dxi at Gauss point q from the modes (modal_reference_gradient): entry[c][d] = du_c/dxi_d.
template <int dim>
[[gnu::always_inline]] inline void lane_reference_gradient(const LaneModes<dim>& modes, int q,
                                                           LaneTensor<dim>& gradient) {
  for (int c = 0; c < dim; ++c) {
    for (int d = 0; d < dim; ++d) gradient.entry[c][d] = Lanes4{};
  }
#pragma GCC unroll 3
  for (int d = 0; d < dim; ++d) {
#pragma GCC unroll 8
    for (int k = 1; k < nodes_per_element<dim>; ++k) {
      if (!(k & (1 << d))) continue;
      for (int c = 0; c < dim; ++c) gradient.entry[c][d] += mode_slopes<dim>[q][d][k] * modes[k].component[c];
    }
  }
}

/// reactions_k += sum_d slope(q, d, k) G e_d (accumulate_modal_reactions).
template <int dim>
[[gnu::always_inline]] inline void lane_accumulate_reactions(const LaneTensor<dim>& G, int q,
                                                             LaneModes<dim>& reactions) {
#pragma GCC unroll 3
  for (int d = 0; d < dim; ++d) {
#pragma GCC unroll 8
    for (int k = 1; k < nodes_per_element<dim>; ++k) {
      if (!(k & (1 << d))) continue;
      for (int c = 0; c < dim; ++c) reactions[k].component[c] += mode_slopes<dim>[q][d][k] * G.entry[c][d];
    }
  }
}

/// A B^T, entry[i][j] = sum_k A_ik B_jk.
template <int dim>
[[gnu::always_inline]] inline void lane_product_transposed(const LaneTensor<dim>& a, const LaneTensor<dim>& b,
                                                           LaneTensor<dim>& product) {
  for (int i = 0; i < dim; ++i) {
    for (int j = 0; j < dim; ++j) {
      Lanes4 sum = a.entry[i][0] * b.entry[j][0];
      for (int k = 1; k < dim; ++k) sum += a.entry[i][k] * b.entry[j][k];
      product.entry[i][j] = sum;
    }
  }
}

/// A B, entry[i][j] = sum_k A_ik B_kj.
template <int dim>
[[gnu::always_inline]] inline void lane_product(const LaneTensor<dim>& a, const LaneTensor<dim>& b,
                                                LaneTensor<dim>& product) {
  for (int i = 0; i < dim; ++i) {
    for (int j = 0; j < dim; ++j) {
      Lanes4 sum = a.entry[i][0] * b.entry[0][j];
      for (int k = 1; k < dim; ++k) sum += a.entry[i][k] * b.entry[k][j];
      product.entry[i][j] = sum;
    }
  }
}

/// A *= factor, entry by entry.
template <int dim>
[[gnu::always_inline]] inline void lane_scale(LaneTensor<dim>& a, const Lanes4& factor) {
  for (int i = 0; i < dim; ++i) {
    for (int j = 0; j < dim; ++j) a.entry[i][j] *= factor;
  }
}

/// det J and J^-1 by cofactors (the adjugate over the determinant).
template <int dim>
[[gnu::always_inline]] inline void lane_inverse(const LaneTensor<dim>& J, LaneTensor<dim>& inverse,
                                                Lanes4& determinant) {
  const auto& m = J.entry;
  if constexpr (dim == 2) {
    determinant = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    const Lanes4 scale = 1.0 / determinant;
    inverse.entry[0][0] = m[1][1] * scale;
    inverse.entry[0][1] = -m[0][1] * scale;
    inverse.entry[1][0] = -m[1][0] * scale;
    inverse.entry[1][1] = m[0][0] * scale;
  } else {
    const Lanes4 c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    const Lanes4 c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    const Lanes4 c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    determinant = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    const Lanes4 scale = 1.0 / determinant;
    inverse.entry[0][0] = c00 * scale;
    inverse.entry[1][0] = c01 * scale;
    inverse.entry[2][0] = c02 * scale;
    inverse.entry[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * scale;
    inverse.entry[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * scale;
    inverse.entry[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * scale;
    inverse.entry[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * scale;
    inverse.entry[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * scale;
    inverse.entry[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * scale;
  }
}

}  // namespace cellspread
