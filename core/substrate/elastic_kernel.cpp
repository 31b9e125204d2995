#include "substrate/elastic_kernel.hpp"

#include "fem/element_assembly.hpp"

#include "fem/element_lanes.hpp"
#include "fem/nodal_block.hpp"
#include "fem/q1_modes.hpp"
#include "util/simd.hpp"

#include <Eigen/Dense>
#include <omp.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace cellspread {
using namespace assembly;
namespace {

/// The St. Venant-Kirchhoff force pass (SvkKernel::internal_forces, Eq. 30-31) on one batch of
/// four elements (SvkKernel::ForceBatch), each quantity four elements' values side by side
/// (util/simd.hpp), added into f for the nodes first <= node < last in element order; with
/// with_energy each owned element's stored energy goes to element_values[e]. Per element the
/// formulas are the scalar forms' (fem/q1_modes.hpp, substrate/svk_law.hpp): monomial
/// modes of u = x - X, per Gauss point H = (du/dxi) J0^-1, E = (H + H^T + H^T H) / 2,
/// W = lambda/2 tr(E)^2 + mu tr(E^2), S = lambda tr(E) 1 + 2 mu E, P = S + H S, reactions of
/// w det J0 P J0^-T; Eigen's small products may sum in another order, so they agree to round-off.
/// Without with_forces only the energy: SvkKernel::stored_energy calls it so, which keeps the
/// force pass's energy the energy pass's bit for bit.
template <int dim, bool with_forces, bool with_energy, class Batch>
CELLSPREAD_SIMD_CLONES void svk_batch_forces(const Batch& batch, std::span<const Vec<dim>> x, double lambda, double mu,
                                             int first, int last, std::span<Vec<dim>> f, double* element_values) {
  constexpr int corners = Batch::corners;
  constexpr int points = Batch::points;
  LaneModes<dim> modes;  // binary order
  for (int a = 0; a < corners; ++a) {
    const int i = binary_index<dim>(a);
    for (int c = 0; c < dim; ++c) {
      gather_lanes<dim>(batch, x, a, c, modes[i].component[c]);
      modes[i].component[c] -= batch.reference[i][c];
    }
  }
  monomial_analysis<dim>(modes);
  LaneModes<dim> reactions{};
  Lanes4 energy = {};
  for (int q = 0; q < points; ++q) {
    LaneTensor<dim> gradient;  // du/dxi: row = component, column = axis
    lane_reference_gradient<dim>(modes, q, gradient);
    const auto& J = batch.inverse_jacobian[q];
    Lanes4 H[dim][dim];
    for (int i = 0; i < dim; ++i) {
      for (int j = 0; j < dim; ++j) {
        Lanes4 sum = gradient.entry[i][0] * J[0][j];
        for (int k = 1; k < dim; ++k) sum += gradient.entry[i][k] * J[k][j];
        H[i][j] = sum;
      }
    }
    Lanes4 E[dim][dim];
    for (int i = 0; i < dim; ++i) {
      for (int j = 0; j < dim; ++j) {
        Lanes4 htH = H[0][i] * H[0][j];
        for (int k = 1; k < dim; ++k) htH += H[k][i] * H[k][j];
        E[i][j] = 0.5 * ((H[i][j] + H[j][i]) + htH);
      }
    }
    Lanes4 trace = E[0][0];
    for (int i = 1; i < dim; ++i) trace += E[i][i];
    if constexpr (with_energy) {
      Lanes4 trace_e2 = {};
      for (int i = 0; i < dim; ++i) {
        Lanes4 diagonal = E[i][0] * E[0][i];
        for (int k = 1; k < dim; ++k) diagonal += E[i][k] * E[k][i];
        trace_e2 = i == 0 ? diagonal : trace_e2 + diagonal;
      }
      energy += (0.5 * lambda * trace * trace + mu * trace_e2) * batch.weighted_volume[q];
    }
    if constexpr (!with_forces) continue;
    Lanes4 S[dim][dim];
    const Lanes4 pressure = lambda * trace;
    for (int i = 0; i < dim; ++i) {
      for (int j = 0; j < dim; ++j) S[i][j] = (2.0 * mu) * E[i][j];
      S[i][i] += pressure;
    }
    Lanes4 P[dim][dim];
    for (int i = 0; i < dim; ++i) {
      for (int j = 0; j < dim; ++j) {
        Lanes4 hs = H[i][0] * S[0][j];
        for (int k = 1; k < dim; ++k) hs += H[i][k] * S[k][j];
        P[i][j] = S[i][j] + hs;
      }
    }
    LaneTensor<dim> weighted;  // w det J0 P J0^-T
    for (int i = 0; i < dim; ++i) {
      for (int j = 0; j < dim; ++j) {
        Lanes4 sum = P[i][0] * J[j][0];
        for (int k = 1; k < dim; ++k) sum += P[i][k] * J[j][k];
        weighted.entry[i][j] = batch.weighted_volume[q] * sum;
      }
    }
    lane_accumulate_reactions<dim>(weighted, q, reactions);
  }
  if constexpr (!with_forces) {
    for (int l = 0; l < batch.count; ++l) {
      if (batch.owned[l]) element_values[batch.elements[l]] = energy[l];
    }
    return;
  }
  monomial_synthesis<dim>(reactions);
  for (int l = 0; l < batch.count; ++l) {
    if constexpr (with_energy) {
      if (batch.owned[l]) element_values[batch.elements[l]] = energy[l];
    }
    for (int a = 0; a < corners; ++a) {
      const int node = batch.nodes[l][a];
      if (node < first || node >= last) continue;
      const int i = binary_index<dim>(a);
      for (int c = 0; c < dim; ++c) f[node][c] += -reactions[i].component[c][l];
    }
  }
}

/// One conjugate-gradient apply of the implicit substrate bulk's operator on one batch of four
/// elements (SvkKernel::VolumetricBatch), added into f for the nodes first <= node < last:
/// d = G w (one dilatation rate per Gauss point), f = -G^T d, each quantity four elements' values
/// side by side (util/simd.hpp). The additions into f go in element order, the order gather_part
/// sums a node's slots in, so the result does not depend on how the nodes are split over threads.
template <int dim, class Batch>
CELLSPREAD_SIMD_CLONES void apply_volumetric_batch(const Batch& batch, std::span<const Vec<dim>> w, int first,
                                                   int last, std::span<Vec<dim>> f) {
  constexpr int corners = Batch::corners;
  constexpr int points = Batch::points;
  constexpr int columns = corners * dim;
  Lanes4 velocity[columns];
  for (int a = 0; a < corners; ++a) {
    for (int i = 0; i < dim; ++i) {
      gather_lanes<dim>(batch, w, a, i, velocity[dim * a + i]);
    }
  }
  Lanes4 dilatation[points];
  for (int q = 0; q < points; ++q) {
    Lanes4 sum = batch.operator_rows[q][0] * velocity[0];
    for (int c = 1; c < columns; ++c) sum += batch.operator_rows[q][c] * velocity[c];
    dilatation[q] = sum;
  }
  Lanes4 reaction[columns];
  for (int c = 0; c < columns; ++c) {
    Lanes4 sum = batch.operator_rows[0][c] * dilatation[0];
    for (int q = 1; q < points; ++q) sum += batch.operator_rows[q][c] * dilatation[q];
    reaction[c] = sum;
  }
  // Element by element (lane-major): a node two elements of the batch share receives them in
  // element order.
  for (int l = 0; l < batch.count; ++l) {
    for (int a = 0; a < corners; ++a) {
      const int node = batch.nodes[l][a];
      if (node < first || node >= last) continue;
      for (int i = 0; i < dim; ++i) f[node][i] -= reaction[dim * a + i][l];
    }
  }
}

/// Monomial coefficients U_k = sum_a psi_k(a) u_a (binary order) of the displacement
/// u = x - X of one element.
template <int dim>
CornerVectors<dim> displacement_modes(std::span<const Vec<dim>> x, const std::vector<Vec<dim>>& X,
                                      const typename Mesh<dim>::Element& element) {
  CornerVectors<dim> modes;
#pragma GCC unroll 8
  for (int a = 0; a < nodes_per_element<dim>; ++a) {
    modes[binary_index<dim>(a)] = x[element[a]] - X[element[a]];
  }
  monomial_analysis<dim>(modes);
  return modes;
}

}  // namespace

// ------------------------------------------------------------------------------------------
// SvkKernel

template <int dim>
SvkKernel<dim>::SvkKernel(const Mesh<dim>& reference, const SvkMaterial& material,
                          std::span<const double> stiffness_scales)
    : material_(material), elements_(reference.elements), reference_positions_(reference.nodes) {
  constexpr const char* who = "SvkKernel";
  check_connectivity(reference, who);
  if (!(material.mu > 0.0) || !(material.lambda + 2.0 * material.mu > 0.0)) {
    throw std::invalid_argument("SvkKernel: need mu > 0 and lambda + 2 mu > 0");
  }
  const int element_count = reference.element_count();
  if (!stiffness_scales.empty()) {
    if (stiffness_scales.size() != static_cast<std::size_t>(element_count)) {
      throw std::invalid_argument(describe_size_mismatch(who, "stiffness_scales", stiffness_scales.size(),
                                                         static_cast<std::size_t>(element_count)));
    }
    for (const double scale : stiffness_scales) {
      if (!(scale > 0.0) || !std::isfinite(scale)) throw std::invalid_argument("SvkKernel: stiffness scales must be finite and > 0");
    }
    stiffness_scales_.assign(stiffness_scales.begin(), stiffness_scales.end());
  }
  gauss_geometry_.resize(static_cast<std::size_t>(element_count) * Element::gauss_point_count);
  reference_volumes_.assign(element_count, 0.0);
  for (int e = 0; e < element_count; ++e) {
    // The element's modulus scale rides on its Gauss weights: its stresses, forces, energy and
    // volumetric operator all scale with it (substrate/modulus_profile.hpp); its volume does not.
    const double scale = stiffness_scales_.empty() ? 1.0 : stiffness_scales_[e];
    for (int q = 0; q < Element::gauss_point_count; ++q) {
      const auto point = reference_gauss_point(reference, e, q, who);
      gauss_geometry_[e * Element::gauss_point_count + q] = {point.jacobian.inverse(), scale * point.weighted_volume};
      reference_volumes_[e] += point.weighted_volume;
    }
  }
  nodal_reference_volumes_ = nodal_reference_volumes(reference, who);
  element_values_.assign(element_count, 0.0);
}

template <int dim>
void SvkKernel<dim>::check_positions(std::span<const Vec<dim>> x) const {
  if (x.size() != reference_positions_.size()) {
    throw std::invalid_argument(describe_size_mismatch("SvkKernel", "x", x.size(), reference_positions_.size()));
  }
}

template <int dim>
typename SvkKernel<dim>::Tensor SvkKernel<dim>::displacement_gradient(std::span<const Vec<dim>> x, int element,
                                                                       int gauss_point) const {
  const auto modes = displacement_modes<dim>(x, reference_positions_, elements_[element]);
  const auto& geometry = gauss_geometry_[element * Element::gauss_point_count + gauss_point];
  return modal_reference_gradient<dim>(modes, gauss_point) * geometry.inverse_jacobian;
}

template <int dim>
typename SvkKernel<dim>::Tensor SvkKernel<dim>::deformation_gradient(std::span<const Vec<dim>> x, int element,
                                                                      int gauss_point) const {
  check_positions(x);
  return Tensor::Identity() + displacement_gradient(x, element, gauss_point);
}

template <int dim>
typename SvkKernel<dim>::Tensor SvkKernel<dim>::second_piola_kirchhoff_stress(std::span<const Vec<dim>> x,
                                                                               int element, int gauss_point) const {
  check_positions(x);
  const Tensor H = displacement_gradient(x, element, gauss_point);
  const double scale = stiffness_scales_.empty() ? 1.0 : stiffness_scales_[element];
  return scale * visit_substrate_law(material_.law, [&]<class Law>() -> Tensor {
    if constexpr (std::is_same_v<Law, StVenantKirchhoff>) {
      return second_piola_kirchhoff<dim>(material_, green_lagrange_strain<dim>(H));
    } else {
      double unused = 0.0;
      const Tensor F = H + Tensor::Identity();
      return F.inverse() * Law::template point<dim, false>(material_, H, unused);  // S = F^-1 P
    }
  });
}

template <int dim>
void SvkKernel<dim>::internal_forces(std::span<const Vec<dim>> x, std::span<Vec<dim>> f) {
  force_pass<false>(x, f);
}

template <int dim>
double SvkKernel<dim>::internal_forces_and_energy(std::span<const Vec<dim>> x, std::span<Vec<dim>> f) {
  return force_pass<true>(x, f);
}

template <int dim>
template <bool with_energy>
double SvkKernel<dim>::force_pass(std::span<const Vec<dim>> x, std::span<Vec<dim>> f) {
  check_positions(x);
  if (f.size() != x.size()) throw std::invalid_argument(describe_size_mismatch("SvkKernel", "f", f.size(), x.size()));
  const ThreadPartition& partition = thread_partition();
  if (material_.law != substrate_law_index_of<StVenantKirchhoff>()) {
    return visit_substrate_law(material_.law, [&]<class Law>() { return law_force_pass<Law, with_energy>(x, f); });
  }
  for_each_part(partition, [&](int part) {
    const int first = partition.node_begin[static_cast<std::size_t>(part)];
    const int last = partition.node_begin[static_cast<std::size_t>(part) + 1];
    for (int node = first; node < last; ++node) f[node] = Vec<dim>::Zero();
    for (const ForceBatch& batch : force_batches_[static_cast<std::size_t>(part)]) {
      svk_batch_forces<dim, true, with_energy>(batch, x, material_.lambda, material_.mu, first, last, f,
                                               element_values_.data());
    }
  });
  if constexpr (with_energy) return ordered_sum(element_values_);
  return 0.0;
}

template <int dim>
template <class Law, bool with_energy>
double SvkKernel<dim>::law_force_pass(std::span<const Vec<dim>> x, std::span<Vec<dim>> f) {
  const ThreadPartition& partition = thread_partition();
  for_each_part(partition, [&](int part) {
    const ThreadPartition::Part& owned = partition.parts[static_cast<std::size_t>(part)];
    Vec<dim>* slots = part_forces_[static_cast<std::size_t>(part)].data();
    for (std::size_t local = 0; local < owned.elements.size(); ++local, slots += Element::node_count) {
      const int e = owned.elements[local];
      // Displacement and forces in monomial form (fem/q1.hpp): du/dxi at a Gauss point is a
      // combination of 2^(dim-1) mode vectors per axis instead of all 2^dim nodes, and one
      // synthesis at the end returns the nodal forces.
      const auto modes = displacement_modes<dim>(x, reference_positions_, elements_[e]);
      CornerVectors<dim> reactions;
      for (auto& reaction : reactions) reaction.setZero();
      double energy = 0.0;
#pragma GCC unroll 8
      for (int q = 0; q < Element::gauss_point_count; ++q) {
        const auto& geometry = gauss_geometry_[e * Element::gauss_point_count + q];
        const Tensor H = modal_reference_gradient<dim>(modes, q) * geometry.inverse_jacobian;
        double density = 0.0;
        const Tensor P = Law::template point<dim, with_energy>(material_, H, density);
        // The same W as law_stored_energy forms: the energy is bit for bit its.
        if constexpr (with_energy) energy += density * geometry.weighted_volume;
        // f_a = -P grad_X N_a w det J0 = -(w det J0 P J0^-T) grad_xi N_a
        const Tensor weighted = geometry.weighted_volume * (P * geometry.inverse_jacobian.transpose());
        accumulate_modal_reactions<dim>(weighted, q, reactions);
      }
      monomial_synthesis<dim>(reactions);
#pragma GCC unroll 8
      for (int a = 0; a < Element::node_count; ++a) {
        slots[a] = -reactions[binary_index<dim>(a)];
      }
      if constexpr (with_energy) {
        if (owned.owns_element[local]) element_values_[e] = energy;
      }
    }
    gather_part<dim>(partition, part, part_forces_[static_cast<std::size_t>(part)], f);
  });
  if constexpr (with_energy) return ordered_sum(element_values_);
  return 0.0;
}

template <int dim>
double SvkKernel<dim>::stored_energy(std::span<const Vec<dim>> x) {
  check_positions(x);
  if (material_.law != substrate_law_index_of<StVenantKirchhoff>()) {
    return visit_substrate_law(material_.law, [&]<class Law>() { return law_stored_energy<Law>(x); });
  }
  const ThreadPartition& partition = thread_partition();
  for_each_part(partition, [&](int part) {
    for (const ForceBatch& batch : force_batches_[static_cast<std::size_t>(part)]) {
      svk_batch_forces<dim, false, true>(batch, x, material_.lambda, material_.mu, 0, 0, {}, element_values_.data());
    }
  });
  return ordered_sum(element_values_);
}

template <int dim>
template <class Law>
double SvkKernel<dim>::law_stored_energy(std::span<const Vec<dim>> x) {
  const int element_count = this->element_count();
#pragma omp parallel for schedule(static) if (element_count > kParallelElements)
  for (int e = 0; e < element_count; ++e) {
    double energy = 0.0;
    const auto modes = displacement_modes<dim>(x, reference_positions_, elements_[e]);
    for (int q = 0; q < Element::gauss_point_count; ++q) {
      const auto& geometry = gauss_geometry_[e * Element::gauss_point_count + q];
      const Tensor H = modal_reference_gradient<dim>(modes, q) * geometry.inverse_jacobian;
      double density = 0.0;
      (void)Law::template point<dim, true>(material_, H, density);
      energy += density * geometry.weighted_volume;
    }
    element_values_[e] = energy;
  }
  return ordered_sum(element_values_);
}

template <int dim>
std::vector<double> SvkKernel<dim>::lumped_masses(double density) const {
  return scaled(nodal_reference_volumes_, density, "SvkKernel::lumped_masses");
}

template <int dim>
CriticalTimeStep SvkKernel<dim>::critical_time_step(std::span<const Vec<dim>> x, double density) const {
  if (!(density > 0.0)) throw std::invalid_argument("SvkKernel::critical_time_step: density must be > 0");
  return smallest_transit_time(x, svk_wave_speed(material_, density));
}

template <int dim>
CriticalTimeStep SvkKernel<dim>::critical_time_step_without_volumetric(std::span<const Vec<dim>> x,
                                                                      double density) const {
  if (!(density > 0.0)) {
    throw std::invalid_argument("SvkKernel::critical_time_step_without_volumetric: density must be > 0");
  }
  return smallest_transit_time(x, std::sqrt(2.0 * material_.mu / density));
}

template <int dim>
CriticalTimeStep SvkKernel<dim>::smallest_transit_time(std::span<const Vec<dim>> x, double wave_speed) const {
  check_positions(x);
  // An element of modulus s_e E carries its waves sqrt(s_e) faster.
  const auto minimum = parallel_element_minimum(element_count(), [&](int e) {
    const double speed = stiffness_scales_.empty() ? wave_speed : wave_speed * std::sqrt(stiffness_scales_[e]);
    return characteristic_length_of<dim>(gather_vtk<dim>(x, elements_[e])) / speed;
  });
  return {minimum.value, minimum.element};
}

template <int dim>
void SvkKernel<dim>::prepare_volumetric_operator(std::span<const Vec<dim>> x, double weight,
                                                 std::span<Vec<dim>> diagonal, std::span<Vec<dim>> off_diagonal) {
  check_positions(x);
  if (diagonal.size() != x.size()) {
    throw std::invalid_argument(describe_size_mismatch("SvkKernel", "diagonal", diagonal.size(), x.size()));
  }
  if (!(weight >= 0.0) || !std::isfinite(weight)) {
    throw std::invalid_argument("SvkKernel::prepare_volumetric_operator: weight must be finite and >= 0");
  }
  if (!(material_.lambda > 0.0)) {
    throw std::invalid_argument("SvkKernel::prepare_volumetric_operator: needs lambda > 0 (a Poisson ratio > 0)");
  }
  constexpr int n = Element::node_count;
  constexpr int points = Element::gauss_point_count;
  // grad_xi N_a at each Gauss point (VTK corner order), the same for every element.
  static const std::array<typename Element::NodalGradients, points> shape_gradients = [] {
    std::array<typename Element::NodalGradients, points> table;
    for (int q = 0; q < points; ++q) table[q] = Element::reference_gradients(Element::gauss_point(q));
    return table;
  }();
  const ThreadPartition& partition = thread_partition();
  const bool with_blocks =
      prepare_off_diagonal_slots<dim>(part_forces_, part_off_diagonals_, off_diagonal, x.size(), "SvkKernel");
  constexpr int lanes = VolumetricBatch::lanes;
  volumetric_cache_.resize(partition.parts.size());
  for (std::size_t t = 0; t < partition.parts.size(); ++t) {
    volumetric_cache_[t].resize((partition.parts[t].elements.size() + lanes - 1) / lanes);
  }
  for_each_part(partition, [&](int part) {
    const ThreadPartition::Part& owned = partition.parts[static_cast<std::size_t>(part)];
    Vec<dim>* slots = part_forces_[static_cast<std::size_t>(part)].data();
    Vec<dim>* off_slots = with_blocks ? part_off_diagonals_[static_cast<std::size_t>(part)].data() : nullptr;
    std::vector<VolumetricBatch>& batches = volumetric_cache_[static_cast<std::size_t>(part)];
    // Every used lane's entries are written below; only the last batch can have unused ones.
    if (!batches.empty()) batches.back() = VolumetricBatch{};
    for (std::size_t local = 0; local < owned.elements.size(); ++local, slots += n) {
      const int e = owned.elements[local];
      const auto modes = displacement_modes<dim>(x, reference_positions_, elements_[e]);
      VolumetricBatch& batch = batches[local / lanes];
      const int lane = static_cast<int>(local % lanes);
      batch.count = lane + 1;
      for (int a = 0; a < n; ++a) batch.nodes[lane][a] = elements_[e][a];
      for (int a = 0; a < n; ++a) slots[a].setZero();
      if (with_blocks) {
        for (int a = 0; a < n; ++a) off_slots[a].setZero();
      }
      for (int q = 0; q < points; ++q) {
        const auto& geometry = gauss_geometry_[e * points + q];
        const Tensor F = Tensor::Identity() + modal_reference_gradient<dim>(modes, q) * geometry.inverse_jacobian;
        const Tensor D = volumetric_rate_direction<dim>(material_.law, F);  // F (SVK) or F^-T (neo-Hookean)
        const Tensor S = std::sqrt(weight * material_.lambda * geometry.weighted_volume) *
                         (D * geometry.inverse_jacobian.transpose());
        for (int a = 0; a < n; ++a) {
          const Vec<dim> B = S * shape_gradients[q].col(a);  // sqrt(w_K lambda w det J0) D grad_X N_a
          for (int i = 0; i < dim; ++i) batch.operator_rows[q][dim * a + i][lane] = B[i];
          slots[a] += B.cwiseProduct(B);
          if (with_blocks) off_slots[a] += outer_off_diagonal<dim>(B);
        }
      }
      if (with_blocks) off_slots += n;
    }
    // Unused lanes read lane 0's nodes (valid indices) with an all-zero G.
    for (VolumetricBatch& batch : batches) {
      for (int lane = batch.count; lane < lanes; ++lane) {
        for (int a = 0; a < n; ++a) batch.nodes[lane][a] = batch.nodes[0][a];
      }
    }
    gather_part<dim>(partition, part, part_forces_[static_cast<std::size_t>(part)], diagonal);
    if (with_blocks) gather_part<dim>(partition, part, part_off_diagonals_[static_cast<std::size_t>(part)], off_diagonal);
  });
  volumetric_cache_ready_ = true;
}

template <int dim>
void SvkKernel<dim>::volumetric_forces_prepared(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) {
  if (!volumetric_cache_ready_) {
    throw std::logic_error("SvkKernel::volumetric_forces_prepared: call prepare_volumetric_operator first");
  }
  if (w.size() != reference_positions_.size() || f.size() != w.size()) {
    throw std::invalid_argument(describe_size_mismatch("SvkKernel", "w or f", w.size(), reference_positions_.size()));
  }
  const ThreadPartition& partition = partition_;  // as prepared: a rebuild clears volumetric_cache_ready_
  for_each_part(partition, [&](int part) {
    const int first = partition.node_begin[static_cast<std::size_t>(part)];
    const int last = partition.node_begin[static_cast<std::size_t>(part) + 1];
    for (int node = first; node < last; ++node) f[node] = Vec<dim>::Zero();
    for (const VolumetricBatch& batch : volumetric_cache_[static_cast<std::size_t>(part)]) {
      apply_volumetric_batch<dim>(batch, w, first, last, f);
    }
  });
}


template <int dim>
const ThreadPartition& SvkKernel<dim>::thread_partition() {
  if (refresh_partition<dim>(partition_, part_forces_, elements_, node_count()) || force_batches_.empty()) {
    volumetric_cache_ready_ = false;
    build_force_batches();
  }
  return partition_;
}

template <int dim>
void SvkKernel<dim>::build_force_batches() {
  constexpr int lanes = ForceBatch::lanes;
  constexpr int n = Element::node_count;
  constexpr int points = Element::gauss_point_count;
  force_batches_.assign(partition_.parts.size(), {});
  for (std::size_t t = 0; t < partition_.parts.size(); ++t) {
    const ThreadPartition::Part& owned = partition_.parts[t];
    std::vector<ForceBatch>& batches = force_batches_[t];
    batches.assign((owned.elements.size() + lanes - 1) / lanes, ForceBatch{});
    for (std::size_t local = 0; local < owned.elements.size(); ++local) {
      const int e = owned.elements[local];
      ForceBatch& batch = batches[local / lanes];
      const int lane = static_cast<int>(local % lanes);
      batch.count = lane + 1;
      batch.elements[lane] = e;
      batch.owned[lane] = owned.owns_element[local] != 0;
      for (int a = 0; a < n; ++a) {
        batch.nodes[lane][a] = elements_[e][a];
        for (int d = 0; d < dim; ++d) batch.reference[binary_index<dim>(a)][d][lane] = reference_positions_[elements_[e][a]][d];
      }
      for (int q = 0; q < points; ++q) {
        const GaussPointGeometry& geometry = gauss_geometry_[e * points + q];
        batch.weighted_volume[q][lane] = geometry.weighted_volume;
        for (int i = 0; i < dim; ++i) {
          for (int j = 0; j < dim; ++j) batch.inverse_jacobian[q][i][j][lane] = geometry.inverse_jacobian(i, j);
        }
      }
    }
    for (ForceBatch& batch : batches) {
      for (int lane = batch.count; lane < lanes; ++lane) {
        batch.elements[lane] = batch.elements[0];
        batch.owned[lane] = false;
        for (int a = 0; a < n; ++a) batch.nodes[lane][a] = batch.nodes[0][a];
      }
    }
  }
}

template class SvkKernel<2>;
template class SvkKernel<3>;

}  // namespace cellspread
