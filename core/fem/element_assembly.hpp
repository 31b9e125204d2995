#pragma once
// What the two bulk kernels (cell/fluid_kernel.hpp, substrate/elastic_kernel.hpp) share on Q1
// meshes (quad4 / hex8): element geometry from monomial modes, the reference Gauss points,
// the node-element adjacency and the owner-computes gather.
//
// Determinism: each kernel first computes every element's nodal forces into a buffer it owns
// (parallel over elements), then sums per node over its adjacent elements in increasing element
// order (parallel over nodes, gather_part). The result does not depend on the number of OpenMP
// threads, bit for bit; no atomics and no allocation per call. The kernels that compute four
// elements side by side (util/simd.hpp: the implicit operators' applies, the conjugate
// gradients' inner loop, and the St. Venant-Kirchhoff force pass) skip the buffer: each part adds
// its elements' forces straight into the nodes it owns, in increasing element order, which is the
// same sum in the same order. The buffers make the force and energy methods non-const: one kernel
// object must not be called from two threads at once (each call is itself parallel).
//
// The kernels know nothing of time integration: no boundary conditions, no gravity, no solver
// state.

#include "fem/element_lanes.hpp"
#include "fem/nodal_block.hpp"
#include "fem/q1.hpp"
#include "fem/q1_modes.hpp"
#include "mesh/mesh.hpp"
#include "mesh/quality.hpp"
#include "util/simd.hpp"
#include "util/thread_partition.hpp"

#include <Eigen/Dense>
#include <omp.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace cellspread {

/// A term's explicit stability limit and the element that sets it.
struct CriticalTimeStep {
  double time_step;  ///< s
  int element;       ///< index of the limiting element
};

/// For every node, the (element, corner) slots of the elements around it, as flat indices
/// element * nodes_per_element + corner, sorted by element (CSR layout).
struct NodeElementAdjacency {
  std::vector<int> offsets;  ///< node n owns slots[offsets[n] .. offsets[n + 1])
  std::vector<int> slots;
};

/// The kernels' shared element routines (not part of the library's interface).
namespace assembly {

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
      largest = std::max(largest, bilinear_face_area({corners_vtk[face[0]], corners_vtk[face[1]],
                                                      corners_vtk[face[2]], corners_vtk[face[3]]}));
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

inline std::string describe_size_mismatch(const char* who, const char* what, std::size_t got, std::size_t expected) {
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
inline double ordered_sum(const std::vector<double>& values) {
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

inline std::vector<double> scaled(const std::vector<double>& values, double factor, const char* who) {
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

}  // namespace assembly
}  // namespace cellspread
