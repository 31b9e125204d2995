#include "fem/bulk_kernels.hpp"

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
namespace {

// Below these sizes a loop runs on one thread: forking a team costs microseconds, and a
// descheduled thread stalls the barrier of a loop that would take less.
constexpr int kParallelElements = 512;
constexpr int kParallelNodes = 4096;
// The hot loops (the fluid's force passes, its implicit operator and products, the SVK force
// pass, each with its gather) follow the kernel's owner-computes partition
// (util/thread_partition.hpp): each part computes the elements around its nodes into its own
// buffers and gathers its own nodes from them, so inside a pass no thread writes a cache line the
// other reads, and the conjugate gradients' node loops use the same node ranges. The other loops
// (diagnostics, rezone, limits) keep schedule(static) halves.

// Note on [[gnu::always_inline]] below: GCC 12 declines to inline these element routines, and
// forcing it was measured to cut the hex8 cell kernel from 137 to 117 ns and the substrate
// kernel from 465 to 333 ns per element-step (tools/bench/bench_bulk_kernels.cpp); it lets
// the unrolled loops fold the constant monomial tables into the arithmetic.

/// Element volume V and its gradient with respect to the monomial coefficients of x.
/// Input: A_k = sum_a psi_k(a) x_a (unnormalised), binary order. Output: g_k = dV/da_k with
/// a_k = A_k / 2^dim, so that b_a = dV/dx_a = 2^-dim sum_k psi_k(a) g_k. Returns V.
/// Derivation: with x(xi) = sum_k a_k psi_k(xi), V = int det(dx/dxi) dxi over [-1, 1]^dim.
///   2D: dx/dxi = a1 + a12 eta, dx/deta = a2 + a12 xi, so V = 4 (a1 ^ a2) (the a12 terms are
///       odd in xi or eta and integrate to zero).
///   3D: expanding the triple product of dx/dxi = a1 + a12 eta + a13 zeta + a123 eta zeta and
///       its two cyclic partners, only even monomials survive (int xi^2 = 2/3, int 1 = 2):
///         V = 8 [a1, a2, a3] + 8/3 ([a1, a12, a13] + [a12, a2, a23] + [a13, a23, a3]),
///       [p, q, r] = p . (q x r); a123 drops out. g_k follows term by term.
/// Both are homogeneous of degree dim in the a_k, so V = (1/dim) sum_k a_k . g_k (Euler).
/// Value is Vec<dim>, or in 3D also a Vector4d whose 4th entry is zero (the SIMD lane layout
/// of the cell kernel; cross3 keeps the 4th entry zero).
template <int dim, typename Value>
[[gnu::always_inline]] inline double volume_gradient_modes(const std::array<Value, nodes_per_element<dim>>& A,
                                                           std::array<Value, nodes_per_element<dim>>& g) {
  if constexpr (dim == 2) {
    g[0].setZero();
    g[1] = Value(A[2].y(), -A[2].x());
    g[2] = Value(-A[1].y(), A[1].x());
    g[3].setZero();
  } else {
    const auto cross = [](const Value& p, const Value& q) -> Value {
      if constexpr (Value::RowsAtCompileTime == 4) {
        return p.cross3(q);
      } else {
        return p.cross(q);
      }
    };
    constexpr double third = 1.0 / 3.0;
    g[0].setZero();
    g[1] = 0.125 * (cross(A[2], A[4]) + third * cross(A[3], A[5]));
    g[2] = 0.125 * (cross(A[4], A[1]) + third * cross(A[6], A[3]));
    g[4] = 0.125 * (cross(A[1], A[2]) + third * cross(A[5], A[6]));
    g[3] = (1.0 / 24.0) * (cross(A[5], A[1]) + cross(A[2], A[6]));
    g[5] = (1.0 / 24.0) * (cross(A[1], A[3]) + cross(A[6], A[4]));
    g[6] = (1.0 / 24.0) * (cross(A[3], A[2]) + cross(A[4], A[5]));
    g[7].setZero();
  }
  double sum = 0.0;
#pragma GCC unroll 8
  for (int k = 1; k < nodes_per_element<dim> - 1; ++k) sum += A[k].dot(g[k]);  // g_0 = g_last = 0
  return sum / (dim * nodes_per_element<dim>);
}

/// Corner a of the hex face normal to axis d on side `side`, cyclic order around the face.
constexpr std::array<std::array<int, 4>, 6> hex_faces() {
  std::array<std::array<int, 4>, 6> faces{};
  for (int d = 0; d < 3; ++d) {
    for (int side = 0; side < 2; ++side) {
      for (int c = 0; c < 4; ++c) {
        const auto in_face = reference_corner<2>(c);
        std::array<int, 3> offset{};
        offset[d] = side;
        offset[(d + 1) % 3] = in_face[0];
        offset[(d + 2) % 3] = in_face[1];
        faces[2 * d + side][c] = vtk_corner<3>(offset);
      }
    }
  }
  return faces;
}

/// Area of the bilinear quad p0 p1 p2 p3 (cyclic) by 2x2 Gauss of |x_u x x_v| on [0, 1]^2:
/// x_u = a + v w, x_v = b + u w with a = p1 - p0, b = p3 - p0, w = p2 - p3 - p1 + p0 (zero for
/// a parallelogram). Exact for a planar face, as mesh/quality.cpp.
double bilinear_face_area(const Vec<3>& p0, const Vec<3>& p1, const Vec<3>& p2, const Vec<3>& p3) {
  const Vec<3> a = p1 - p0;
  const Vec<3> b = p3 - p0;
  const Vec<3> w = (p2 - p3) - (p1 - p0);
  const double low = 0.5 - 0.5 / std::sqrt(3.0);
  const double high = 0.5 + 0.5 / std::sqrt(3.0);
  double area = 0.0;
  for (double u : {low, high}) {
    for (double v : {low, high}) area += 0.25 * (a + v * w).cross(b + u * w).norm();
  }
  return area;
}

/// Characteristic length of an element from its corners (VTK order), the definition of
/// mesh/quality.hpp on positions instead of a Mesh: hex8 V / max face area, quad4 A / longest
/// edge, m. Non-positive for an inverted element.
template <int dim>
double characteristic_length_of(const CornerVectors<dim>& corners_vtk) {
  CornerVectors<dim> modes;
  for (int a = 0; a < nodes_per_element<dim>; ++a) modes[binary_index<dim>(a)] = corners_vtk[a] - corners_vtk[0];
  monomial_analysis<dim>(modes);
  CornerVectors<dim> unused_gradient;
  const double volume = volume_gradient_modes<dim>(modes, unused_gradient);
  double largest = 0.0;
  if constexpr (dim == 2) {
    for (int a = 0; a < 4; ++a) largest = std::max(largest, (corners_vtk[(a + 1) % 4] - corners_vtk[a]).norm());
  } else {
    constexpr auto faces = hex_faces();
    for (const auto& face : faces) {
      largest = std::max(largest, bilinear_face_area(corners_vtk[face[0]], corners_vtk[face[1]],
                                                     corners_vtk[face[2]], corners_vtk[face[3]]));
    }
  }
  return volume / largest;
}

template <int dim>
CornerVectors<dim> gather_vtk(std::span<const Vec<dim>> nodal, const typename Mesh<dim>::Element& element) {
  CornerVectors<dim> corners;
  for (int a = 0; a < nodes_per_element<dim>; ++a) corners[a] = nodal[element[a]];
  return corners;
}

/// A per-element minimum under a total order (NaN first, then value, then lowest element), so
/// the parallel result is the same whatever the thread count and merge order.
struct ElementMinimum {
  double value = std::numeric_limits<double>::infinity();
  int element = INT_MAX;

  bool is_beaten_by(double candidate, int candidate_element) const {
    if (std::isnan(candidate)) return !std::isnan(value) || candidate_element < element;
    if (std::isnan(value)) return false;
    if (candidate != value) return candidate < value;
    return candidate_element < element;
  }
  void offer(double candidate, int candidate_element) {
    if (is_beaten_by(candidate, candidate_element)) {
      value = candidate;
      element = candidate_element;
    }
  }
};

/// Minimum of value_of(e) over all elements, in parallel and deterministic.
template <typename ValueOf>
ElementMinimum parallel_element_minimum(int element_count, const ValueOf& value_of) {
  ElementMinimum overall;
#pragma omp parallel if (element_count > kParallelElements)
  {
    ElementMinimum local;
#pragma omp for schedule(static) nowait
    for (int e = 0; e < element_count; ++e) local.offer(value_of(e), e);
#pragma omp critical(cellspread_element_minimum)
    overall.offer(local.value, local.element);
  }
  return overall;
}

std::string describe_size_mismatch(const char* who, const char* what, std::size_t got, std::size_t expected) {
  std::string message(who);
  message.append(": ").append(what).append(" has ").append(std::to_string(got));
  message.append(" entries, expected one per node (").append(std::to_string(expected)).append(")");
  return message;
}

template <int dim>
void check_connectivity(const Mesh<dim>& mesh, const char* who) {
  if (mesh.elements.empty()) {
    throw std::invalid_argument(std::string(who).append(": the reference mesh has no elements"));
  }
  for (int e = 0; e < mesh.element_count(); ++e) {
    for (int node : mesh.elements[e]) {
      if (node < 0 || node >= mesh.node_count()) {
        std::string message(who);
        message.append(": element ").append(std::to_string(e)).append(" refers to node ");
        message.append(std::to_string(node)).append(", outside the mesh");
        throw std::invalid_argument(message);
      }
    }
  }
}

template <int dim>
NodeElementAdjacency build_adjacency(const Mesh<dim>& mesh) {
  NodeElementAdjacency adjacency;
  adjacency.offsets.assign(mesh.node_count() + 1, 0);
  for (const auto& element : mesh.elements) {
    for (int node : element) ++adjacency.offsets[node + 1];
  }
  for (int n = 0; n < mesh.node_count(); ++n) adjacency.offsets[n + 1] += adjacency.offsets[n];
  adjacency.slots.resize(adjacency.offsets.back());
  std::vector<int> filled(adjacency.offsets.begin(), adjacency.offsets.end() - 1);
  // Elements in increasing order, so each node's slots are sorted by element: the fixed
  // summation order that makes the gather deterministic.
  for (int e = 0; e < mesh.element_count(); ++e) {
    for (int a = 0; a < nodes_per_element<dim>; ++a) {
      adjacency.slots[filled[mesh.elements[e][a]]++] = e * nodes_per_element<dim> + a;
    }
  }
  return adjacency;
}

/// f_n = sum over node n's slots of the element forces in slot (element) order, for the nodes
/// `part` owns, from the part's own slots (util/thread_partition.hpp): the fixed summation order
/// that makes the gather deterministic, whichever part computed the slots.
template <int dim>
void gather_part(const ThreadPartition& partition, int part, const std::vector<Vec<dim>>& part_forces,
                 std::span<Vec<dim>> f) {
  const ThreadPartition::Part& owned = partition.parts[static_cast<std::size_t>(part)];
  const int first = partition.node_begin[static_cast<std::size_t>(part)];
  const int count = partition.node_begin[static_cast<std::size_t>(part) + 1] - first;
  for (int i = 0; i < count; ++i) {
    Vec<dim> sum = Vec<dim>::Zero();
    for (int s = owned.slot_offsets[i]; s < owned.slot_offsets[i + 1]; ++s) sum += part_forces[owned.local_slots[s]];
    f[first + i] = sum;
  }
}

/// The St. Venant-Kirchhoff force pass (SvkKernel::internal_forces, Eq. 30-31) on one batch of
/// four elements (SvkKernel::ForceBatch), each quantity four elements' values side by side
/// (util/simd.hpp), added into f for the nodes first <= node < last in element order; with
/// with_energy each owned element's stored energy goes to element_values[e]. Per element the
/// formulas are the scalar forms' (fem/q1_modes.hpp, materials/st_venant_kirchhoff.hpp): monomial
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

/// The nodal blocks' off-diagonal slot buffers shaped like the force buffers (allocates only
/// after the partition changed), and the size check of an off-diagonal output: empty (not
/// wanted) or one entry per node. Returns whether the blocks are wanted.
template <int dim>
bool prepare_off_diagonal_slots(const std::vector<std::vector<Vec<dim>>>& part_forces,
                                std::vector<std::vector<Vec<dim>>>& part_off_diagonals,
                                std::span<Vec<dim>> off_diagonal, std::size_t node_count, const char* kernel) {
  if (off_diagonal.empty()) return false;
  if (off_diagonal.size() != node_count) {
    throw std::invalid_argument(describe_size_mismatch(kernel, "off_diagonal", off_diagonal.size(), node_count));
  }
  part_off_diagonals.resize(part_forces.size());
  for (std::size_t t = 0; t < part_forces.size(); ++t) part_off_diagonals[t].resize(part_forces[t].size());
  return true;
}

/// Rebuilds `partition` (and one force buffer per part) when the team size differs from the one
/// it was built for; one part up to kParallelElements elements. Returns true if it rebuilt.
template <int dim, std::size_t nodes_per_element>
bool refresh_partition(ThreadPartition& partition, std::vector<std::vector<Vec<dim>>>& part_forces,
                       const std::vector<std::array<int, nodes_per_element>>& elements, int node_count) {
  const int threads = static_cast<int>(elements.size()) > kParallelElements ? omp_get_max_threads() : 1;
  if (partition.threads == threads) return false;
  partition = partition_mesh(elements, node_count, threads);
  part_forces.assign(partition.parts.size(), {});
  for (std::size_t t = 0; t < partition.parts.size(); ++t) {
    part_forces[t].assign(partition.parts[t].elements.size() * nodes_per_element, Vec<dim>::Zero());
  }
  return true;
}

/// Sum in element order (serial, so the last bit does not depend on the thread count).
double ordered_sum(const std::vector<double>& values) {
  double sum = 0.0;
  for (double value : values) sum += value;
  return sum;
}

/// Reference geometry at one Gauss point: J0 and w det J0.
template <int dim>
struct ReferenceGaussPoint {
  typename Q1<dim>::Tensor jacobian;
  double weighted_volume;
};

template <int dim>
ReferenceGaussPoint<dim> reference_gauss_point(const Mesh<dim>& mesh, int e, int q, const char* who) {
  typename Q1<dim>::NodalVectors corners;
  for (int a = 0; a < nodes_per_element<dim>; ++a) corners.col(a) = mesh.nodes[mesh.elements[e][a]];
  const auto jacobian = Q1<dim>::jacobian(corners, Q1<dim>::reference_gradients(Q1<dim>::gauss_point(q)));
  const double determinant = jacobian.determinant();
  if (!(determinant > 0.0)) {
    std::string message(who);
    message.append(": reference element ").append(std::to_string(e));
    message.append(" has det J0 <= 0 at a Gauss point (inverted or degenerate)");
    throw std::invalid_argument(message);
  }
  return {jacobian, Q1<dim>::gauss_weight * determinant};
}

/// int N_a dV0 per node by the 2^dim-point rule (exact for Q1), m^3; the row sums of the
/// consistent mass matrix per unit density.
template <int dim>
std::vector<double> nodal_reference_volumes(const Mesh<dim>& mesh, const char* who) {
  std::vector<double> volumes(mesh.node_count(), 0.0);
  for (int e = 0; e < mesh.element_count(); ++e) {
    for (int q = 0; q < Q1<dim>::gauss_point_count; ++q) {
      const double weighted_volume = reference_gauss_point(mesh, e, q, who).weighted_volume;
      const auto shape = Q1<dim>::shape_functions(Q1<dim>::gauss_point(q));
      for (int a = 0; a < nodes_per_element<dim>; ++a) volumes[mesh.elements[e][a]] += shape[a] * weighted_volume;
    }
  }
  return volumes;
}

std::vector<double> scaled(const std::vector<double>& values, double factor, const char* who) {
  if (!(factor > 0.0) || !std::isfinite(factor)) {
    throw std::invalid_argument(std::string(who).append(": density must be finite and > 0"));
  }
  std::vector<double> result(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) result[i] = factor * values[i];
  return result;
}

/// Corner c's neighbour along axis d (the corner with that offset flipped).
template <int dim>
constexpr int corner_neighbour(int corner, int d) {
  auto offset = reference_corner<dim>(corner);
  offset[d] = 1 - offset[d];
  return vtk_corner<dim>(offset);
}

/// det[x_{n_1} - x_c, ..., x_{n_dim} - x_c] with n_d the neighbour of corner c along d. It is
/// det(dx/dxi) at the corner times 2^dim times +-1 (the sign fixed by the corner), so the
/// ratio current / reference is the corner's Jacobian ratio.
template <int dim>
double corner_edge_determinant(const CornerVectors<dim>& corners_vtk, int corner) {
  typename Q1<dim>::Tensor edges;
  for (int d = 0; d < dim; ++d) edges.col(d) = corners_vtk[corner_neighbour<dim>(corner, d)] - corners_vtk[corner];
  return edges.determinant();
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
SvkKernel<dim>::SvkKernel(const Mesh<dim>& reference, const SvkMaterial& material)
    : material_(material), elements_(reference.elements), reference_positions_(reference.nodes) {
  constexpr const char* who = "SvkKernel";
  check_connectivity(reference, who);
  if (!(material.mu > 0.0) || !(material.lambda + 2.0 * material.mu > 0.0)) {
    throw std::invalid_argument("SvkKernel: need mu > 0 and lambda + 2 mu > 0");
  }
  const int element_count = reference.element_count();
  gauss_geometry_.resize(static_cast<std::size_t>(element_count) * Element::gauss_point_count);
  reference_volumes_.assign(element_count, 0.0);
  for (int e = 0; e < element_count; ++e) {
    for (int q = 0; q < Element::gauss_point_count; ++q) {
      const auto point = reference_gauss_point(reference, e, q, who);
      gauss_geometry_[e * Element::gauss_point_count + q] = {point.jacobian.inverse(), point.weighted_volume};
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
  if (material_.law == SubstrateLaw::neo_hookean) {
    const Tensor F = H + Tensor::Identity();
    return F.inverse() * neo_hookean_first_piola<dim>(material_, F);  // S = F^-1 P
  }
  return second_piola_kirchhoff<dim>(material_, green_lagrange_strain<dim>(H));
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
  if (material_.law == SubstrateLaw::st_venant_kirchhoff) {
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
        Tensor P;
        if (material_.law == SubstrateLaw::st_venant_kirchhoff) {
          const Tensor E = green_lagrange_strain<dim>(H);
          // The same E and the same sum order as stored_energy: the energy is bit for bit its.
          if constexpr (with_energy) energy += svk_energy_density<dim>(material_, E) * geometry.weighted_volume;
          const Tensor S = second_piola_kirchhoff<dim>(material_, E);
          P = S + H * S;  // F S with F = I + H
        } else {
          const Tensor F = H + Tensor::Identity();
          const double log_j = std::log(F.determinant());  // once for W and P (stored_energy forms it alike)
          if constexpr (with_energy) energy += neo_hookean_energy_density<dim>(material_, F, log_j) * geometry.weighted_volume;
          P = neo_hookean_first_piola<dim>(material_, F, log_j);
        }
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
  if (material_.law == SubstrateLaw::st_venant_kirchhoff) {
    const ThreadPartition& partition = thread_partition();
    for_each_part(partition, [&](int part) {
      for (const ForceBatch& batch : force_batches_[static_cast<std::size_t>(part)]) {
        svk_batch_forces<dim, false, true>(batch, x, material_.lambda, material_.mu, 0, 0, {}, element_values_.data());
      }
    });
    return ordered_sum(element_values_);
  }
  const int element_count = this->element_count();
#pragma omp parallel for schedule(static) if (element_count > kParallelElements)
  for (int e = 0; e < element_count; ++e) {
    double energy = 0.0;
    const auto modes = displacement_modes<dim>(x, reference_positions_, elements_[e]);
    for (int q = 0; q < Element::gauss_point_count; ++q) {
      const auto& geometry = gauss_geometry_[e * Element::gauss_point_count + q];
      const Tensor H = modal_reference_gradient<dim>(modes, q) * geometry.inverse_jacobian;
      energy += (material_.law == SubstrateLaw::st_venant_kirchhoff
                     ? svk_energy_density<dim>(material_, green_lagrange_strain<dim>(H))
                     : neo_hookean_energy_density<dim>(material_, Tensor(H + Tensor::Identity()))) *
                geometry.weighted_volume;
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
  const auto minimum = parallel_element_minimum(element_count(), [&](int e) {
    return characteristic_length_of<dim>(gather_vtk<dim>(x, elements_[e])) / wave_speed;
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
  if (material_.law != SubstrateLaw::st_venant_kirchhoff || !(material_.lambda > 0.0)) {
    throw std::invalid_argument(
        "SvkKernel::prepare_volumetric_operator: needs the St. Venant-Kirchhoff law with lambda > 0");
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
        const Tensor S = std::sqrt(weight * material_.lambda * geometry.weighted_volume) *
                         (F * geometry.inverse_jacobian.transpose());
        for (int a = 0; a < n; ++a) {
          const Vec<dim> B = S * shape_gradients[q].col(a);  // sqrt(w_K lambda w det J0) F grad_X N_a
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

/// Nodal forces of one element (binary order) from its state, see bulk_kernels.hpp:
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

template <int dim>
const ThreadPartition& CellFluidKernel<dim>::thread_partition() {
  if (refresh_partition<dim>(partition_, part_forces_, elements_, node_count_)) viscous_cache_ready_ = false;
  return partition_;
}

template class SvkKernel<2>;
template class SvkKernel<3>;
template class CellFluidKernel<2>;
template class CellFluidKernel<3>;

}  // namespace cellspread
