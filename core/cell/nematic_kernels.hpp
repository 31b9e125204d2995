#pragma once
// Internal to cell/nematic_stress.cpp, cell/director_update.cpp and cell/dipole_fields.cpp (the
// three files of NematicTerm, cell/nematic_term.hpp; Fan & Li Eq. 25-29, 43-46): the element
// helpers more than one of them uses. Not part of the library's interface.

#include "fem/element_lanes.hpp"
#include "fem/q1.hpp"
#include "fem/q1_modes.hpp"
#include "mesh/mesh.hpp"

#include <Eigen/LU>

#include <span>

namespace cellspread::nematic_detail {

// Below these sizes a loop runs on one thread (as fem/element_assembly.hpp): forking a team costs
// microseconds, more than a few hundred element updates.
inline constexpr int kParallelElements = 512;

template <int dim>
inline constexpr int corners = Q1<dim>::node_count;

template <int dim>
typename Q1<dim>::NodalVectors gather_corners(std::span<const Vec<dim>> nodal,
                                              const typename Mesh<dim>::Element& element) {
  typename Q1<dim>::NodalVectors values;
  for (int a = 0; a < corners<dim>; ++a) values.col(a) = nodal[element[a]];
  return values;
}

/// Current gradients grad N_a (columns) and weight w det J at one Gauss point.
template <int dim>
struct GaussGeometry {
  typename Q1<dim>::NodalGradients gradients;
  double weighted_volume;
};

template <int dim>
GaussGeometry<dim> gauss_geometry(const typename Q1<dim>::NodalVectors& x,
                                  const typename Q1<dim>::NodalGradients& reference_gradients) {
  const typename Q1<dim>::Tensor jacobian = Q1<dim>::jacobian(x, reference_gradients);
  GaussGeometry<dim> geometry;
  geometry.weighted_volume = jacobian.determinant() * Q1<dim>::gauss_weight;
  geometry.gradients = jacobian.inverse().transpose() * reference_gradients;
  return geometry;
}

/// The nodal vectors of a batch's modal reactions (their synthesis) into slot_vectors, element
/// e's corner a at e 2^dim + a, for the lanes in use.
template <int dim, class Batch>
[[gnu::always_inline]] inline void store_reactions(const Batch& batch, LaneModes<dim>& reactions,
                                                   Vec<dim>* slot_vectors) {
  constexpr int n = nodes_per_element<dim>;
  monomial_synthesis<dim>(reactions);
  for (int l = 0; l < batch.count; ++l) {
    const int slot = (batch.first + l) * n;
    for (int a = 0; a < n; ++a) {
      const int i = binary_index<dim>(a);
      for (int c = 0; c < dim; ++c) slot_vectors[slot + a][c] = reactions[i].component[c][l];
    }
  }
}

}  // namespace cellspread::nematic_detail
