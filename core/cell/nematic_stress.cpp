// NematicTerm, the nematic stress and its forces on the mesh (Fan & Li, Eq. 25 terms 3-5):
// sigma at the Gauss points from the nodal h and s, f_a = -int sigma grad N_a dV (batched and
// per element), add_forces and the work of the forces (energy). Declared in cell/nematic_term.hpp.

#include "cell/nematic_term.hpp"

#include "cell/nematic_kernels.hpp"
#include "fem/q1_modes.hpp"
#include "solver/deterministic_sum.hpp"

#include <Eigen/LU>

namespace cellspread {

using namespace nematic_detail;

namespace {

/// Monomial modes (binary order, fem/q1_modes.hpp) of the element's positions about its
/// corner 0 (the transforms then subtract numbers of the element's size).
template <int dim>
[[gnu::always_inline]] inline CornerVectors<dim> position_modes(std::span<const Vec<dim>> x, const typename Mesh<dim>::Element& element) {
  CornerVectors<dim> modes;
  const Vec<dim> origin = x[element[0]];
  for (int a = 0; a < corners<dim>; ++a) modes[binary_index<dim>(a)] = x[element[a]] - origin;
  monomial_analysis<dim>(modes);
  return modes;
}

/// Current geometry at one Gauss point: J^-1 = dxi/dx and w det J. The passes work in xi:
/// grad u = (du/dxi) J^-1 and sum_q G_q grad N_a(q) = sum_q (G_q J^-T) grad_xi N_a(q), so
/// the 2^dim current nodal gradients are never formed.
template <int dim>
struct CurrentGaussPoint {
  typename Q1<dim>::Tensor inverse_jacobian;
  double weighted_volume;
};

template <int dim>
[[gnu::always_inline]] inline CurrentGaussPoint<dim> current_gauss_point(const CornerVectors<dim>& positions, int q) {
  const typename Q1<dim>::Tensor jacobian = modal_reference_gradient<dim>(positions, q);
  return {jacobian.inverse(), jacobian.determinant() * Q1<dim>::gauss_weight};
}

/// Nodal vectors (VTK order, columns) from modal reactions after their synthesis.
template <int dim>
[[gnu::always_inline]] inline typename Q1<dim>::NodalVectors nodal_from_reactions(CornerVectors<dim>& reactions) {
  monomial_synthesis<dim>(reactions);
  typename Q1<dim>::NodalVectors nodal;
  for (int a = 0; a < corners<dim>; ++a) nodal.col(a) = reactions[binary_index<dim>(a)];
  return nodal;
}

/// The nematic stress's reactions on four elements side by side (NematicTerm::stress_pass, the
/// arithmetic of stress_forces_of per lane): at each Gauss point h_q = sum_a N_a h_a,
/// s_q = sum_a N_a s_a, sigma = nematic_stress(h_q, s_q) (Eq. 25 terms 3-5, the full asymmetric
/// tensor), f_a = -sum_q (w sigma J^-T) grad_xi N_a(q), into slot_vectors.
template <int dim, class Batch, class Geometry, class ShapeValues>
CELLSPREAD_SIMD_CLONES void director_stress_batch(const Batch& batch, std::span<const Vec<dim>> h,
                                                  std::span<const Vec<dim>> s, const ShapeValues& shape_values,
                                                  const Geometry& geometry, const NematicParams& constants,
                                                  Vec<dim>* slot_vectors) {
  constexpr int n = nodes_per_element<dim>;
  constexpr int points = Q1<dim>::gauss_point_count;
  Lanes4 corner_h[n][dim], corner_s[n][dim];
  for (int a = 0; a < n; ++a) {
    for (int c = 0; c < dim; ++c) {
      gather_lanes<dim>(batch, h, a, c, corner_h[a][c]);
      gather_lanes<dim>(batch, s, a, c, corner_s[a][c]);
    }
  }
  LaneModes<dim> reactions{};
  for (int q = 0; q < points; ++q) {
    Lanes4 h_q[dim], s_q[dim];
    for (int c = 0; c < dim; ++c) {
      h_q[c] = shape_values[q][0] * corner_h[0][c];
      s_q[c] = shape_values[q][0] * corner_s[0][c];
      for (int a = 1; a < n; ++a) {
        h_q[c] += shape_values[q][a] * corner_h[a][c];
        s_q[c] += shape_values[q][a] * corner_s[a][c];
      }
    }
    LaneTensor<dim> sigma, weighted;
    nematic_stress_entries<dim>(h_q, s_q, constants, sigma.entry);
    lane_product_transposed<dim>(sigma, geometry.inverse_jacobian[q], weighted);  // sigma J^-T
    lane_scale<dim>(weighted, -geometry.weighted_volume[q]);
    lane_accumulate_reactions<dim>(weighted, q, reactions);
  }
  store_reactions<dim>(batch, reactions, slot_vectors);
}

}  // namespace

template <int dim>
typename NematicTerm<dim>::NodalVectors NematicTerm<dim>::element_forces(std::span<const Vec<dim>> x,
                                                                         std::span<const Vec<dim>> h,
                                                                         std::span<const Vec<dim>> s,
                                                                         int element) const {
  const CornerVectors<dim> x_modes = position_modes<dim>(x, elements_[element]);
  return stress_forces_of(element, h, s, [&](int q) { return current_gauss_point<dim>(x_modes, q); });
}

template <int dim>
template <typename GeometryAt>
typename NematicTerm<dim>::NodalVectors NematicTerm<dim>::stress_forces_of(int element, std::span<const Vec<dim>> h,
                                                                           std::span<const Vec<dim>> s,
                                                                           const GeometryAt& geometry_at) const {
  const auto& nodes = elements_[element];
  const NodalVectors corners_h = gather_corners<dim>(h, nodes);
  const NodalVectors corners_s = gather_corners<dim>(s, nodes);
  CornerVectors<dim> reactions;
  for (auto& reaction : reactions) reaction.setZero();
  for (int q = 0; q < Element::gauss_point_count; ++q) {
    const CurrentGaussPoint<dim> g = geometry_at(q);
    const Vec<dim> h_q = corners_h * shape_values_[q];
    const Vec<dim> s_q = corners_s * shape_values_[q];
    const Tensor sigma = nematic_stress<dim>(h_q, s_q, constants_);
    // f_a,i = -int sigma_ij dN_a/dx_j (the full tensor, never sym(sigma))
    //       = -sum_q (w sigma J^-T) grad_xi N_a(q).
    accumulate_modal_reactions<dim>((-g.weighted_volume) * (sigma * g.inverse_jacobian.transpose()), q, reactions);
  }
  return nodal_from_reactions<dim>(reactions);
}

template <int dim>
void NematicTerm<dim>::nematic_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h,
                                      std::span<const Vec<dim>> s, std::span<Vec<dim>> f) {
  check_nodal(x, "positions");
  check_nodal(h, "director");
  check_nodal(s, "molecular field");
  check_nodal(std::span<const Vec<dim>>(f.data(), f.size()), "forces");
  stress_pass(x, h, s, f, false);
}

template <int dim>
void NematicTerm<dim>::stress_pass(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h,
                                   std::span<const Vec<dim>> s, std::span<Vec<dim>> f, bool geometry_cached) {
  if (geometry_cached) {
    // The laplacian pass's J^-1 and w at these positions, four elements side by side.
    const int batches = static_cast<int>(batches_.size());
#pragma omp parallel for schedule(static) if (element_count() > kParallelElements)
    for (int b = 0; b < batches; ++b) {
      director_stress_batch<dim>(batches_[b], h, s, shape_values_, batch_geometry_[b], constants_,
                                 slot_vectors_.data());
    }
  } else {
    const int count = element_count();
#pragma omp parallel for schedule(static) if (count > kParallelElements)
    for (int e = 0; e < count; ++e) {
      const NodalVectors forces = element_forces(x, h, s, e);
      for (int a = 0; a < corners<dim>; ++a) slot_vectors_[e * corners<dim> + a] = forces.col(a);
    }
  }
  gather_slot_vectors(f);
}

template <int dim>
void NematicTerm<dim>::nematic_forces(std::span<const Vec<dim>> x, std::span<Vec<dim>> f) {
  check_nodal(std::span<const Vec<dim>>(f.data(), f.size()), "forces");
  molecular_field_into(x, h_);  // leaves the Gauss geometry of x in the buffers
  stress_pass(x, h_, molecular_, f, true);
}

template <int dim>
void NematicTerm<dim>::add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) {
  const std::vector<Vec<dim>>& x = state.bodies[body_].x;
  nematic_forces(x, forces_);
  laplacian_cached_ = true;  // K h and M at (x^n, h^n): what the next advance() needs
  std::vector<Vec<dim>>& total = forces[body_];
  for (std::size_t n = 0; n < total.size(); ++n) total[n] += forces_[n];
  if (has_previous_) {
    work_ += 0.5 * deterministic_sum(x.size(), [&](std::size_t n) {
      return (previous_forces_[n] + forces_[n]).dot(x[n] - previous_positions_[n]);
    });
  }
  previous_forces_ = forces_;
  previous_positions_ = x;
  has_previous_ = true;
}

template <int dim>
TermEnergy NematicTerm<dim>::energy(const SystemState<dim>&) const {
  return TermEnergy{0.0, 0.0, work_};
}

template class NematicTerm<2>;
template class NematicTerm<3>;

}  // namespace cellspread
