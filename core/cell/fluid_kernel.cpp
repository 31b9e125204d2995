#include "cell/fluid_kernel.hpp"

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

/// The bulk part alone of apply_viscous_batch (CellFluidKernel::bulk_forces_prepared):
/// f_a -= zeta V tr(L) B_a, tr(L) = sum_a B_a . w_a, for the nodes first <= node < last, in
/// element order.
template <int dim, class Batch>
CELLSPREAD_SIMD_CLONES void apply_bulk_batch(const Batch& batch, std::span<const Vec<dim>> w, int first, int last,
                                             std::span<Vec<dim>> f) {
  constexpr int corners = Batch::corners;
  Lanes4 divergence = {};  // 1/s
  for (int a = 0; a < corners; ++a) {
    for (int i = 0; i < dim; ++i) {
      Lanes4 velocity;
      gather_lanes<dim>(batch, w, a, i, velocity);
      divergence += batch.gradients[a][i] * velocity;
    }
  }
  const Lanes4 pressure_volume = batch.bulk * divergence;  // zeta tr(L) V, N m
  for (int l = 0; l < batch.count; ++l) {
    for (int a = 0; a < corners; ++a) {
      const int node = batch.nodes[l][a];
      if (node < first || node >= last) continue;
      for (int i = 0; i < dim; ++i) f[node][i] -= pressure_volume[l] * batch.gradients[a][i][l];
    }
  }
}

/// One conjugate-gradient apply of the implicit viscosity's operator on one batch of four
/// elements (CellFluidKernel::ViscousBatch), added into f for the nodes first <= node < last:
///   L = sum_a w_a (x) B_a,  f_a = -(2 mu V sym(L) + zeta V tr(L) 1) B_a - sum_k gamma_a^k c_hg mu l q_k,
///   q_k = sum_b gamma_b^k w_b,
/// each quantity four elements' values side by side (util/simd.hpp). The additions into f go in
/// element order, the order gather_part sums a node's slots in, so the result does not depend on
/// how the nodes are split over threads.
template <int dim, class Batch>
CELLSPREAD_SIMD_CLONES void apply_viscous_batch(const Batch& batch, std::span<const Vec<dim>> w, bool with_bulk,
                                                int first, int last, std::span<Vec<dim>> f) {
  constexpr int corners = Batch::corners;
  constexpr int modes = Batch::modes;
  Lanes4 velocity[corners][dim];
  for (int a = 0; a < corners; ++a) {
    for (int i = 0; i < dim; ++i) {
      gather_lanes<dim>(batch, w, a, i, velocity[a][i]);
    }
  }
  Lanes4 L[dim][dim];  // velocity gradient, 1/s
  for (int i = 0; i < dim; ++i) {
    for (int j = 0; j < dim; ++j) {
      L[i][j] = velocity[0][i] * batch.gradients[0][j];
      for (int a = 1; a < corners; ++a) L[i][j] += velocity[a][i] * batch.gradients[a][j];
    }
  }
  Lanes4 stress[dim][dim];  // (2 mu sym(L) + zeta tr(L) 1) V, N m
  for (int i = 0; i < dim; ++i) {
    for (int j = 0; j < dim; ++j) stress[i][j] = batch.shear * (0.5 * (L[i][j] + L[j][i]));
  }
  if (with_bulk) {
    Lanes4 trace = L[0][0];
    for (int i = 1; i < dim; ++i) trace += L[i][i];
    for (int i = 0; i < dim; ++i) stress[i][i] += batch.bulk * trace;
  }
  Lanes4 hourglass_force[modes][dim];  // c_hg mu l q_k, N (N/m in 2D)
  for (int k = 0; k < modes; ++k) {
    for (int i = 0; i < dim; ++i) {
      Lanes4 q = batch.hourglass[k][0] * velocity[0][i];
      for (int a = 1; a < corners; ++a) q += batch.hourglass[k][a] * velocity[a][i];
      hourglass_force[k][i] = batch.hourglass_viscosity * q;
    }
  }
  Lanes4 force[corners][dim];
  for (int a = 0; a < corners; ++a) {
    for (int i = 0; i < dim; ++i) {
      Lanes4 sum = stress[i][0] * batch.gradients[a][0];
      for (int j = 1; j < dim; ++j) sum += stress[i][j] * batch.gradients[a][j];
      force[a][i] = -sum;
      for (int k = 0; k < modes; ++k) force[a][i] -= batch.hourglass[k][a] * hourglass_force[k][i];
    }
  }
  // Element by element (lane-major): a node two elements of the batch share receives them in
  // element order.
  for (int l = 0; l < batch.count; ++l) {
    for (int a = 0; a < corners; ++a) {
      const int node = batch.nodes[l][a];
      if (node < first || node >= last) continue;
      for (int i = 0; i < dim; ++i) f[node][i] += force[a][i][l];
    }
  }
}

}  // namespace

// ------------------------------------------------------------------------------------------
// CellFluidKernel

template <int dim>
CellFluidKernel<dim>::CellFluidKernel(const Mesh<dim>& reference, const CellFluid& fluid, double hourglass_coefficient)
    : fluid_(fluid),
      hourglass_coefficient_(hourglass_coefficient),
      node_count_(reference.node_count()),
      elements_(reference.elements) {
  constexpr const char* who = "CellFluidKernel";
  check_connectivity(reference, who);
  if (!(fluid.bulk_modulus >= 0.0) || !(fluid.viscosity >= 0.0) || !(hourglass_coefficient >= 0.0)) {
    throw std::invalid_argument("CellFluidKernel: kappa, mu and c_hg must be >= 0");
  }
  const int element_count = reference.element_count();
  reference_volumes_.resize(element_count);
  hourglass_viscosity_.resize(element_count);
  reference_corner_jacobians_.resize(element_count);
  for (int e = 0; e < element_count; ++e) {
    double volume = 0.0;
    for (int q = 0; q < Element::gauss_point_count; ++q) volume += reference_gauss_point(reference, e, q, who).weighted_volume;
    reference_volumes_[e] = volume;
    // The length that turns mu q (N/m) into a force: l = V0^(1/3) in 3D, none in 2D.
    const double length = dim == 3 ? std::cbrt(volume) : 1.0;
    hourglass_viscosity_[e] = hourglass_coefficient * fluid.viscosity * length;
    const auto corners = gather_vtk<dim>(std::span<const Vec<dim>>(reference.nodes), reference.elements[e]);
    for (int a = 0; a < Element::node_count; ++a) {
      const double determinant = corner_edge_determinant<dim>(corners, a);
      if (!(determinant != 0.0)) {
        throw std::invalid_argument(std::string(who).append(": a reference element has a degenerate corner"));
      }
      reference_corner_jacobians_[e][a] = determinant;
    }
  }
  nodal_reference_volumes_ = nodal_reference_volumes(reference, who);
  adjacency_ = build_adjacency(reference);
  element_values_.assign(element_count, 0.0);
  element_dissipation_.assign(element_count, 0.0);
  element_slot_values_.assign(static_cast<std::size_t>(element_count) * Element::node_count, 0.0);
}

template <int dim>
void CellFluidKernel<dim>::check_positions(std::span<const Vec<dim>> x) const {
  const auto expected = static_cast<std::size_t>(node_count_);
  if (x.size() != expected) throw std::invalid_argument(describe_size_mismatch("CellFluidKernel", "x", x.size(), expected));
}

template <int dim>
void CellFluidKernel<dim>::check_state(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v) const {
  check_positions(x);
  const auto expected = static_cast<std::size_t>(node_count_);
  if (v.size() != expected) throw std::invalid_argument(describe_size_mismatch("CellFluidKernel", "v", v.size(), expected));
}

namespace {

/// Register layout of the cell kernel: 2D vectors as they are; 3D vectors padded to four
/// entries (the 4th zero) so every vector and tensor operation runs on SSE2 pairs.
template <int dim>
struct FluidLanes {
  static constexpr int size = dim == 3 ? 4 : 2;
  using Vector = Eigen::Matrix<double, size, 1>;
  using Tensor = Eigen::Matrix<double, size, size>;
  using Modes = std::array<Vector, nodes_per_element<dim>>;
};

/// Everything one-point integration needs of an element at (x, v), in monomial form (binary
/// order, unnormalised coefficients A_k = sum_a psi_k(a) x_a and C_k = sum_a psi_k(a) v_a).
/// g_k vanishes for the constant mode k = 0 and the full product k = n - 1 (volume_gradient_
/// modes), so the loops below skip them; only hourglass k carry a q_k.
template <int dim>
struct FluidElementState {
  using Lanes = FluidLanes<dim>;
  typename Lanes::Modes position_modes;         ///< A_k, m
  typename Lanes::Modes velocity_modes;         ///< C_k, m/s
  typename Lanes::Modes volume_gradient_modes;  ///< g_k = dV/da_k, m^(dim-1)
  double volume;                                ///< V, m^3
  typename Lanes::Tensor velocity_gradient;     ///< L_bar = (1/V) sum_a v_a (x) b_a, 1/s
  /// Hourglass velocities q_k = sum_a gamma_a^k v_a = C_k - L_bar A_k (m/s), set for the
  /// hourglass modes k only.
  typename Lanes::Modes hourglass_velocities;

  /// d = sym(L_bar), 1/s (Eq. 27).
  typename Q1<dim>::Tensor rate_of_deformation() const {
    const typename Q1<dim>::Tensor L = velocity_gradient.template topLeftCorner<dim, dim>();
    return 0.5 * (L + L.transpose());
  }
};

template <int dim>
typename FluidLanes<dim>::Vector to_lanes(const Vec<dim>& value) {
  typename FluidLanes<dim>::Vector lanes = FluidLanes<dim>::Vector::Zero();
  lanes.template head<dim>() = value;
  return lanes;
}

template <int dim>
[[gnu::always_inline]] inline FluidElementState<dim> fluid_element_state(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v,
                                           const typename Mesh<dim>::Element& element) {
  constexpr int n = nodes_per_element<dim>;
  FluidElementState<dim> state;
  // Positions relative to corner 0: the transforms then subtract numbers of the element's
  // size, not of the distance from the origin.
  const Vec<dim> origin = x[element[0]];
#pragma GCC unroll 8
  for (int a = 0; a < n; ++a) {
    state.position_modes[binary_index<dim>(a)] = to_lanes<dim>(x[element[a]] - origin);
    state.velocity_modes[binary_index<dim>(a)] = to_lanes<dim>(v[element[a]]);
  }
  monomial_analysis<dim>(state.position_modes);
  monomial_analysis<dim>(state.velocity_modes);
  state.volume = volume_gradient_modes<dim>(state.position_modes, state.volume_gradient_modes);
  // sum_a v_a (x) b_a = sum_k c_k (x) g_k (orthogonality of psi), c_k = C_k / n.
  typename FluidLanes<dim>::Tensor moment = FluidLanes<dim>::Tensor::Zero();
#pragma GCC unroll 8
  for (int k = 1; k < n - 1; ++k) moment.noalias() += state.velocity_modes[k] * state.volume_gradient_modes[k].transpose();
  state.velocity_gradient = moment * (1.0 / (n * state.volume));
  // gamma^k . v = h.v - L_bar (h.x) with h = psi_k, h.v = C_k, h.x = A_k.
#pragma GCC unroll 8
  for (int k = 3; k < n; ++k) {
    if (Q1<dim>::is_hourglass_mode(k)) {
      state.hourglass_velocities[k] = state.velocity_modes[k] - state.velocity_gradient * state.position_modes[k];
    }
  }
  return state;
}

/// Nodal forces of one element (binary order) from its state, see cell/fluid_kernel.hpp:
///   f_a = -sigma b_a - C sum_k gamma_a^k q_k,  gamma_a^k = psi_k(a) - (A_k . b_a) / V,
/// which regroups as f_a = sum_k psi_k(a) r_k with
///   r_k = -(1/n) (sigma - C M / V) g_k - C q_k,  M = sum_k q_k (x) A_k,
/// so one synthesis pass gives all corners. sigma = 0 gives the hourglass part alone.
template <int dim>
[[gnu::always_inline]] inline typename FluidLanes<dim>::Modes fluid_element_forces(const FluidElementState<dim>& state,
                                                     const typename Q1<dim>::Tensor& sigma,
                                                     double hourglass_viscosity) {
  constexpr int n = nodes_per_element<dim>;
  using Tensor = typename FluidLanes<dim>::Tensor;
  Tensor hourglass_moment = Tensor::Zero();
#pragma GCC unroll 8
  for (int k = 3; k < n; ++k) {
    if (Q1<dim>::is_hourglass_mode(k)) {
      hourglass_moment.noalias() += state.hourglass_velocities[k] * state.position_modes[k].transpose();
    }
  }
  Tensor effective_stress = (-hourglass_viscosity / state.volume) * hourglass_moment;
  effective_stress.template topLeftCorner<dim, dim>() += sigma;
  effective_stress *= -1.0 / n;
  typename FluidLanes<dim>::Modes forces;
  forces[0].setZero();
#pragma GCC unroll 8
  for (int k = 1; k < n - 1; ++k) {
    forces[k].noalias() = effective_stress * state.volume_gradient_modes[k];
    if (Q1<dim>::is_hourglass_mode(k)) forces[k] -= hourglass_viscosity * state.hourglass_velocities[k];
  }
  forces[n - 1] = -hourglass_viscosity * state.hourglass_velocities[n - 1];
  monomial_synthesis<dim>(forces);
  return forces;
}

template <int dim>
double hourglass_velocity_squared(const FluidElementState<dim>& state) {
  double sum = 0.0;
  for (int k = 3; k < nodes_per_element<dim>; ++k) {
    if (Q1<dim>::is_hourglass_mode(k)) sum += state.hourglass_velocities[k].squaredNorm();
  }
  return sum;
}

}  // namespace

namespace {

/// Smallest det J(corner) / det J0(corner) of one element (a NaN wins), for min_jacobian and
/// the fused force pass alike.
template <int dim>
double worst_corner_ratio(const CornerVectors<dim>& corners, const std::array<double, nodes_per_element<dim>>& reference) {
  double worst = std::numeric_limits<double>::infinity();
  for (int a = 0; a < nodes_per_element<dim>; ++a) {
    const double ratio = corner_edge_determinant<dim>(corners, a) / reference[a];
    worst = std::isnan(ratio) ? ratio : std::min(worst, ratio);
    if (std::isnan(worst)) break;
  }
  return worst;
}

}  // namespace

template <int dim>
template <FluidForceParts parts>
void CellFluidKernel<dim>::compute_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v,
                                          std::span<Vec<dim>> f, FluidEvaluation* evaluation) {
  check_state(x, v);
  if (f.size() != x.size()) {
    throw std::invalid_argument(describe_size_mismatch("CellFluidKernel", "f", f.size(), x.size()));
  }
  const bool evaluate = evaluation != nullptr;
  ElementMinimum mean_minimum;
  ElementMinimum corner_minimum;
  const ThreadPartition& partition = thread_partition();
  for_each_part(partition, [&](int part) {
    const ThreadPartition::Part& elements = partition.parts[static_cast<std::size_t>(part)];
    std::vector<Vec<dim>>& part_forces = part_forces_[static_cast<std::size_t>(part)];
    ElementMinimum local_mean;
    ElementMinimum local_corner;
    for (std::size_t local = 0; local < elements.elements.size(); ++local) {
      const int e = elements.elements[local];
      const auto state = fluid_element_state<dim>(x, v, elements_[e]);
      const double mean_jacobian = state.volume / reference_volumes_[e];
      Tensor sigma = Tensor::Zero();
      if constexpr (parts == FluidForceParts::all) {
        sigma = cell_fluid_cauchy<dim>(fluid_, mean_jacobian, state.rate_of_deformation());
      } else if constexpr (parts == FluidForceParts::volumetric) {
        sigma.diagonal().array() = fluid_.bulk_modulus * std::log(mean_jacobian);
      } else if constexpr (parts == FluidForceParts::viscous) {
        sigma = (2.0 * fluid_.viscosity) * state.rate_of_deformation();
      }
      constexpr bool with_hourglass = parts != FluidForceParts::volumetric;
      const auto forces = fluid_element_forces<dim>(state, sigma, with_hourglass ? hourglass_viscosity_[e] : 0.0);
#pragma GCC unroll 8
      for (int a = 0; a < Element::node_count; ++a) {
        part_forces[local * Element::node_count + a] = forces[binary_index<dim>(a)].template head<dim>();
      }
      if (evaluate && elements.owns_element[local]) {
        // The ledger's terms and the inversion check from the state the forces used, with the
        // formulas of volumetric_energy, dissipation_rate and min_jacobian.
        element_values_[e] = volumetric_energy_density(fluid_.bulk_modulus, mean_jacobian) * reference_volumes_[e];
        element_dissipation_[e] =
            with_hourglass && parts != FluidForceParts::hourglass_only
                ? viscous_dissipation_density<dim>(fluid_.viscosity, state.rate_of_deformation()) * state.volume +
                      hourglass_viscosity_[e] * hourglass_velocity_squared(state)
                : 0.0;
        local_mean.offer(mean_jacobian, e);
        local_corner.offer(worst_corner_ratio<dim>(gather_vtk<dim>(x, elements_[e]), reference_corner_jacobians_[e]), e);
      }
    }
    if (evaluate) {
#pragma omp critical(cellspread_fluid_evaluation)
      {
        mean_minimum.offer(local_mean.value, local_mean.element);
        corner_minimum.offer(local_corner.value, local_corner.element);
      }
    }
    gather_part<dim>(partition, part, part_forces, f);
  });
  if (evaluate) {
    evaluation->volumetric_energy = ordered_sum(element_values_);
    evaluation->dissipation_rate = ordered_sum(element_dissipation_);
    evaluation->jacobian = {mean_minimum.value, mean_minimum.element, corner_minimum.value, corner_minimum.element};
  }
}

template <int dim>
void CellFluidKernel<dim>::internal_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v,
                                           std::span<Vec<dim>> f) {
  compute_forces<FluidForceParts::all>(x, v, f, nullptr);
}

template <int dim>
FluidEvaluation CellFluidKernel<dim>::internal_forces_and_energy(std::span<const Vec<dim>> x,
                                                                 std::span<const Vec<dim>> v, std::span<Vec<dim>> f) {
  FluidEvaluation evaluation{};
  compute_forces<FluidForceParts::all>(x, v, f, &evaluation);
  return evaluation;
}

template <int dim>
FluidEvaluation CellFluidKernel<dim>::internal_forces_and_energy(std::span<const Vec<dim>> x,
                                                                 std::span<const Vec<dim>> v, std::span<Vec<dim>> f,
                                                                 FluidForceParts parts) {
  FluidEvaluation evaluation{};
  switch (parts) {
    case FluidForceParts::all: compute_forces<FluidForceParts::all>(x, v, f, &evaluation); break;
    case FluidForceParts::hourglass_only: compute_forces<FluidForceParts::hourglass_only>(x, v, f, &evaluation); break;
    case FluidForceParts::volumetric: compute_forces<FluidForceParts::volumetric>(x, v, f, &evaluation); break;
    case FluidForceParts::viscous: compute_forces<FluidForceParts::viscous>(x, v, f, &evaluation); break;
  }
  return evaluation;
}

template <int dim>
void CellFluidKernel<dim>::viscous_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> w,
                                          std::span<Vec<dim>> f) {
  compute_forces<FluidForceParts::viscous>(x, w, f, nullptr);
}

template <int dim>
void CellFluidKernel<dim>::prepare_viscous_operator(std::span<const Vec<dim>> x, std::span<Vec<dim>> diagonal,
                                                    double bulk_weight, std::span<Vec<dim>> off_diagonal) {
  check_positions(x);
  if (diagonal.size() != x.size()) {
    throw std::invalid_argument(describe_size_mismatch("CellFluidKernel", "diagonal", diagonal.size(), x.size()));
  }
  if (!(bulk_weight >= 0.0) || !std::isfinite(bulk_weight)) {
    throw std::invalid_argument("CellFluidKernel::prepare_viscous_operator: bulk_weight must be finite and >= 0");
  }
  const bool with_bulk = bulk_weight > 0.0;
  viscous_cache_has_bulk_ = with_bulk;
  constexpr int n = Element::node_count;
  const ThreadPartition& partition = thread_partition();
  const bool with_blocks =
      prepare_off_diagonal_slots<dim>(part_forces_, part_off_diagonals_, off_diagonal, x.size(), "CellFluidKernel");
  constexpr int lanes = ViscousBatch::lanes;
  viscous_cache_.resize(partition.parts.size());
  for (std::size_t t = 0; t < partition.parts.size(); ++t) {
    viscous_cache_[t].resize((partition.parts[t].elements.size() + lanes - 1) / lanes);
  }
  for_each_part(partition, [&](int part) {
    const ThreadPartition::Part& owned = partition.parts[static_cast<std::size_t>(part)];
    Vec<dim>* slots = part_forces_[static_cast<std::size_t>(part)].data();
    Vec<dim>* off_slots = with_blocks ? part_off_diagonals_[static_cast<std::size_t>(part)].data() : nullptr;
    std::vector<ViscousBatch>& batches = viscous_cache_[static_cast<std::size_t>(part)];
    // Every used lane's entries are written below; only the last batch can have unused ones.
    if (!batches.empty()) batches.back() = ViscousBatch{};
    for (std::size_t local = 0; local < owned.elements.size(); ++local, slots += n) {
      const int e = owned.elements[local];
      // A_k, g_k and V from the positions; b_a = (1/n) sum_k psi_k(a) g_k (g_0 = g_(n-1) = 0).
      typename FluidLanes<dim>::Modes position_modes;
      const Vec<dim> origin = x[elements_[e][0]];
      for (int a = 0; a < n; ++a) position_modes[binary_index<dim>(a)] = to_lanes<dim>(x[elements_[e][a]] - origin);
      monomial_analysis<dim>(position_modes);
      typename FluidLanes<dim>::Modes corner_gradients;  // -> b_a, binary order
      const double volume = volume_gradient_modes<dim>(position_modes, corner_gradients);
      for (auto& mode : corner_gradients) mode *= 1.0 / n;
      corner_gradients[0].setZero();
      corner_gradients[n - 1].setZero();
      monomial_synthesis<dim>(corner_gradients);
      ViscousBatch& batch = batches[local / lanes];
      const int lane = static_cast<int>(local % lanes);
      batch.count = lane + 1;
      batch.shear[lane] = 2.0 * fluid_.viscosity * volume;
      batch.hourglass_viscosity[lane] = hourglass_viscosity_[e];
      // d(V kappa ln J_bar) = kappa (1 + ln J_bar) dV at fixed V0: the material tangent. Below
      // J_bar = 1/e it would turn negative (the pressure's own softening); 0 keeps C + w_K K
      // positive semidefinite there (an element that compressed is caught as inverted long before).
      const double bulk = with_bulk ? bulk_weight * fluid_.bulk_modulus *
                                          std::max(0.0, 1.0 + std::log(volume / reference_volumes_[e])) * volume
                                    : 0.0;
      batch.bulk[lane] = bulk;
      for (int a = 0; a < n; ++a) {
        const int i = binary_index<dim>(a);
        const Vec<dim> B = corner_gradients[i].template head<dim>() / volume;  // B_bar_a, 1/m
        for (int d = 0; d < dim; ++d) batch.gradients[a][d][lane] = B[d];
        batch.nodes[lane][a] = elements_[e][a];
        double hourglass = 0.0;  // sum_k (gamma_a^k)^2, gamma_a^k = psi_k(a) - A_k . B_a
        int mode = 0;
        for (int k = 3; k < n; ++k) {
          if (!Q1<dim>::is_hourglass_mode(k)) continue;
          const double psi = (std::popcount(static_cast<unsigned>(k & ~i)) % 2 == 0) ? 1.0 : -1.0;
          const double gamma = psi - position_modes[k].template head<dim>().dot(B);
          batch.hourglass[mode++][a][lane] = gamma;
          hourglass += gamma * gamma;
        }
        const double shear = fluid_.viscosity * volume;
        Vec<dim> entry = Vec<dim>::Constant(shear * B.squaredNorm() + hourglass_viscosity_[e] * hourglass);
        entry += (shear + bulk) * B.cwiseProduct(B);
        slots[a] = entry;
        if (with_blocks) off_slots[a] = (shear + bulk) * outer_off_diagonal<dim>(B);
      }
      if (with_blocks) off_slots += n;
    }
    // Unused lanes read lane 0's nodes (valid indices) with all-zero coefficients.
    for (ViscousBatch& batch : batches) {
      for (int lane = batch.count; lane < lanes; ++lane) {
        for (int a = 0; a < n; ++a) batch.nodes[lane][a] = batch.nodes[0][a];
      }
    }
    gather_part<dim>(partition, part, part_forces_[static_cast<std::size_t>(part)], diagonal);
    if (with_blocks) gather_part<dim>(partition, part, part_off_diagonals_[static_cast<std::size_t>(part)], off_diagonal);
  });
  viscous_cache_ready_ = true;
}

template <int dim>
void CellFluidKernel<dim>::viscous_forces_prepared(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) {
  if (!viscous_cache_ready_) {
    throw std::logic_error("CellFluidKernel::viscous_forces_prepared: call prepare_viscous_operator first");
  }
  if (w.size() != static_cast<std::size_t>(node_count_) || f.size() != w.size()) {
    throw std::invalid_argument(describe_size_mismatch("CellFluidKernel", "w or f", w.size(), node_count_));
  }
  const bool with_bulk = viscous_cache_has_bulk_;
  const ThreadPartition& partition = partition_;  // as prepared: a rebuild would have cleared viscous_cache_ready_
  for_each_part(partition, [&](int part) {
    const int first = partition.node_begin[static_cast<std::size_t>(part)];
    const int last = partition.node_begin[static_cast<std::size_t>(part) + 1];
    for (int node = first; node < last; ++node) f[node] = Vec<dim>::Zero();
    for (const ViscousBatch& batch : viscous_cache_[static_cast<std::size_t>(part)]) {
      apply_viscous_batch<dim>(batch, w, with_bulk, first, last, f);
    }
  });
}

template <int dim>
void CellFluidKernel<dim>::bulk_forces_prepared(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) {
  if (!viscous_cache_ready_) {
    throw std::logic_error("CellFluidKernel::bulk_forces_prepared: call prepare_viscous_operator first");
  }
  if (w.size() != static_cast<std::size_t>(node_count_) || f.size() != w.size()) {
    throw std::invalid_argument(describe_size_mismatch("CellFluidKernel", "w or f", w.size(), node_count_));
  }
  if (!viscous_cache_has_bulk_) {
    std::fill(f.begin(), f.end(), Vec<dim>::Zero());
    return;
  }
  const ThreadPartition& partition = partition_;
  for_each_part(partition, [&](int part) {
    const int first = partition.node_begin[static_cast<std::size_t>(part)];
    const int last = partition.node_begin[static_cast<std::size_t>(part) + 1];
    for (int node = first; node < last; ++node) f[node] = Vec<dim>::Zero();
    for (const ViscousBatch& batch : viscous_cache_[static_cast<std::size_t>(part)]) {
      apply_bulk_batch<dim>(batch, w, first, last, f);
    }
  });
}

template <int dim>
void CellFluidKernel<dim>::hourglass_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v,
                                            std::span<Vec<dim>> f) {
  compute_forces<FluidForceParts::hourglass_only>(x, v, f, nullptr);
}

template <int dim>
double CellFluidKernel<dim>::volumetric_energy(std::span<const Vec<dim>> x) {
  check_positions(x);
  const int element_count = this->element_count();
#pragma omp parallel for schedule(static) if (element_count > kParallelElements)
  for (int e = 0; e < element_count; ++e) {
    CornerVectors<dim> modes;
    const Vec<dim> origin = x[elements_[e][0]];
    for (int a = 0; a < Element::node_count; ++a) modes[binary_index<dim>(a)] = x[elements_[e][a]] - origin;
    monomial_analysis<dim>(modes);
    CornerVectors<dim> unused_gradient;
    const double volume = volume_gradient_modes<dim>(modes, unused_gradient);
    element_values_[e] = volumetric_energy_density(fluid_.bulk_modulus, volume / reference_volumes_[e]) * reference_volumes_[e];
  }
  return ordered_sum(element_values_);
}

template <int dim>
double CellFluidKernel<dim>::dissipation_rate(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v) {
  check_state(x, v);
  const int element_count = this->element_count();
#pragma omp parallel for schedule(static) if (element_count > kParallelElements)
  for (int e = 0; e < element_count; ++e) {
    const auto state = fluid_element_state<dim>(x, v, elements_[e]);
    element_values_[e] = viscous_dissipation_density<dim>(fluid_.viscosity, state.rate_of_deformation()) * state.volume +
                         hourglass_viscosity_[e] * hourglass_velocity_squared(state);
  }
  return ordered_sum(element_values_);
}

template <int dim>
std::vector<double> CellFluidKernel<dim>::lumped_masses(double density) const {
  return scaled(nodal_reference_volumes_, density, "CellFluidKernel::lumped_masses");
}

template <int dim>
FluidTimeSteps CellFluidKernel<dim>::critical_time_step(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v,
                                                        double density) const {
  check_state(x, v);
  if (!(density > 0.0)) throw std::invalid_argument("CellFluidKernel::critical_time_step: density must be > 0");
  constexpr double infinity = std::numeric_limits<double>::infinity();
  const double sound_speed = cell_fluid_sound_speed(fluid_, density);
  const double kinematic_viscosity = fluid_.viscosity / density;  // m^2/s
  const double acoustic_factor = sound_speed > 0.0 ? 1.0 / sound_speed : infinity;
  const double viscous_factor = kinematic_viscosity > 0.0 ? 1.0 / (2.0 * dim * kinematic_viscosity) : infinity;
  // dt_acoustic = l / c and dt_viscous = l^2 / (2 dim nu) are both increasing in l for l > 0,
  // so the smallest l sets both; an inverted element (l <= 0) sets both too.
  const auto smallest = parallel_element_minimum(element_count(), [&](int e) {
    return characteristic_length_of<dim>(gather_vtk<dim>(x, elements_[e]));
  });
  const double length = smallest.value;
  const double acoustic = length > 0.0 ? length * acoustic_factor : length;
  const double viscous = length > 0.0 ? length * length * viscous_factor : length;
  return {{acoustic, smallest.element}, {viscous, smallest.element}};
}

template <int dim>
JacobianCheck CellFluidKernel<dim>::min_jacobian(std::span<const Vec<dim>> x) const {
  check_positions(x);
  const auto mean = parallel_element_minimum(element_count(), [&](int e) {
    CornerVectors<dim> modes;
    const Vec<dim> origin = x[elements_[e][0]];
    for (int a = 0; a < Element::node_count; ++a) modes[binary_index<dim>(a)] = x[elements_[e][a]] - origin;
    monomial_analysis<dim>(modes);
    CornerVectors<dim> unused_gradient;
    return volume_gradient_modes<dim>(modes, unused_gradient) / reference_volumes_[e];
  });
  const auto corner = parallel_element_minimum(element_count(), [&](int e) {
    return worst_corner_ratio<dim>(gather_vtk<dim>(x, elements_[e]), reference_corner_jacobians_[e]);
  });
  return {mean.value, mean.element, corner.value, corner.element};
}

namespace {

/// Signed volume of one element as min_jacobian takes it (monomial modes about corner 0).
template <int dim>
double fluid_element_volume(std::span<const Vec<dim>> x, const typename Mesh<dim>::Element& element) {
  CornerVectors<dim> modes;
  const Vec<dim> origin = x[element[0]];
  for (int a = 0; a < nodes_per_element<dim>; ++a) modes[binary_index<dim>(a)] = x[element[a]] - origin;
  monomial_analysis<dim>(modes);
  CornerVectors<dim> unused_gradient;
  return volume_gradient_modes<dim>(modes, unused_gradient);
}

}  // namespace

template <int dim>
void CellFluidKernel<dim>::rezone(std::span<const Vec<dim>> x_old, std::span<const Vec<dim>> x_new) {
  check_positions(x_old);
  check_positions(x_new);
  const int element_count = this->element_count();
  // Pass 1, nothing changed yet: the new V0 into element_values_, and a bad element found.
  int bad_element = -1;
#pragma omp parallel for schedule(static) if (element_count > kParallelElements) reduction(max : bad_element)
  for (int e = 0; e < element_count; ++e) {
    const double old_volume = fluid_element_volume<dim>(x_old, elements_[e]);
    const double new_volume = fluid_element_volume<dim>(x_new, elements_[e]);
    const double mean_jacobian = old_volume / reference_volumes_[e];
    element_values_[e] = new_volume / mean_jacobian;
    if (!(old_volume > 0.0) || !(new_volume > 0.0) || !std::isfinite(element_values_[e])) bad_element = e;
  }
  if (bad_element >= 0) {
    throw std::invalid_argument(std::string("CellFluidKernel::rezone: element ")
                                    .append(std::to_string(bad_element))
                                    .append(" has V <= 0 before or after the move"));
  }
  // Pass 2: V0 and what follows from it, per element.
#pragma omp parallel for schedule(static) if (element_count > kParallelElements)
  for (int e = 0; e < element_count; ++e) {
    const double new_volume = fluid_element_volume<dim>(x_new, elements_[e]);
    const double reference_volume = element_values_[e];
    const double scale = reference_volume / new_volume;  // 1 / J_bar_e
    reference_volumes_[e] = reference_volume;
    const double length = dim == 3 ? std::cbrt(reference_volume) : 1.0;
    hourglass_viscosity_[e] = hourglass_coefficient_ * fluid_.viscosity * length;
    const auto corners = gather_vtk<dim>(x_new, elements_[e]);
    typename Q1<dim>::NodalVectors nodal;
    for (int a = 0; a < Element::node_count; ++a) {
      reference_corner_jacobians_[e][a] = scale * corner_edge_determinant<dim>(corners, a);
      nodal.col(a) = x_new[elements_[e][a]];
    }
    // int N_a dV0 over the rezoned element, dV0 = dV(x_new) / J_bar, by the 2^dim-point rule.
    std::array<double, Element::node_count> slot{};
    for (int q = 0; q < Element::gauss_point_count; ++q) {
      const auto jacobian = Q1<dim>::jacobian(nodal, Q1<dim>::reference_gradients(Q1<dim>::gauss_point(q)));
      const double weighted_volume = scale * Q1<dim>::gauss_weight * jacobian.determinant();
      const auto shape = Q1<dim>::shape_functions(Q1<dim>::gauss_point(q));
      for (int a = 0; a < Element::node_count; ++a) slot[a] += shape[a] * weighted_volume;
    }
    for (int a = 0; a < Element::node_count; ++a) element_slot_values_[e * Element::node_count + a] = slot[a];
  }
  // Gather per node in element order (deterministic).
#pragma omp parallel for schedule(static) if (node_count_ > kParallelNodes)
  for (int n = 0; n < node_count_; ++n) {
    double sum = 0.0;
    for (int i = adjacency_.offsets[n]; i < adjacency_.offsets[n + 1]; ++i) sum += element_slot_values_[adjacency_.slots[i]];
    nodal_reference_volumes_[n] = sum;
  }
}

template <int dim>
void CellFluidKernel<dim>::lumped_masses_into(double density, std::span<double> masses) const {
  if (!(density > 0.0) || !std::isfinite(density)) {
    throw std::invalid_argument("CellFluidKernel::lumped_masses_into: density must be finite and > 0");
  }
  if (masses.size() != nodal_reference_volumes_.size()) {
    throw std::invalid_argument(describe_size_mismatch("CellFluidKernel::lumped_masses_into", "masses", masses.size(),
                                                       nodal_reference_volumes_.size()));
  }
  for (std::size_t i = 0; i < masses.size(); ++i) masses[i] = density * nodal_reference_volumes_[i];
}

template <int dim>
std::vector<std::pair<std::string, std::vector<double>>> CellFluidKernel<dim>::rezone_state() const {
  std::vector<double> corners;
  corners.reserve(reference_corner_jacobians_.size() * Element::node_count);
  for (const auto& element : reference_corner_jacobians_) corners.insert(corners.end(), element.begin(), element.end());
  return {{"reference_volumes_m3", reference_volumes_},
          {"hourglass_viscosity", hourglass_viscosity_},
          {"reference_corner_jacobians", std::move(corners)},
          {"nodal_reference_volumes_m3", nodal_reference_volumes_}};
}

template <int dim>
void CellFluidKernel<dim>::restore_rezone_state(const std::vector<std::pair<std::string, std::vector<double>>>& arrays) {
  const auto find = [&](const std::string& name, std::size_t size) -> const std::vector<double>& {
    for (const auto& [key, values] : arrays) {
      if (key != name) continue;
      if (values.size() != size) {
        throw std::invalid_argument("CellFluidKernel::restore_rezone_state: " + name + " has " +
                                    std::to_string(values.size()) + " entries, expected " + std::to_string(size));
      }
      return values;
    }
    throw std::invalid_argument("CellFluidKernel::restore_rezone_state: no array " + name);
  };
  const std::size_t elements = elements_.size();
  reference_volumes_ = find("reference_volumes_m3", elements);
  hourglass_viscosity_ = find("hourglass_viscosity", elements);
  const std::vector<double>& corners = find("reference_corner_jacobians", elements * Element::node_count);
  for (std::size_t e = 0; e < elements; ++e) {
    for (int a = 0; a < Element::node_count; ++a) reference_corner_jacobians_[e][a] = corners[e * Element::node_count + a];
  }
  nodal_reference_volumes_ = find("nodal_reference_volumes_m3", nodal_reference_volumes_.size());
}

template <int dim>
const ThreadPartition& CellFluidKernel<dim>::thread_partition() {
  if (refresh_partition<dim>(partition_, part_forces_, elements_, node_count_)) viscous_cache_ready_ = false;
  return partition_;
}

template class CellFluidKernel<2>;
template class CellFluidKernel<3>;

}  // namespace cellspread
