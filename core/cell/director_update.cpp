// NematicTerm, the director field and its update (Fan & Li, Eq. 26-29): construction, the
// Laplacian (stiffness) and velocity-gradient passes, the molecular field s = -eta lap(h), the
// free energy and its gradient, advance() with substeps or the implicit diffusion (conjugate
// gradients), the step limits, anchoring on the free surface, and the checkpoint state.
// Declared in cell/nematic_term.hpp.

#include "cell/nematic_term.hpp"

#include "cell/nematic_kernels.hpp"
#include "fem/q1_modes.hpp"
#include "solver/conjugate_gradients.hpp"
#include "solver/deterministic_sum.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace cellspread {

using namespace nematic_detail;

namespace {

/// The director's Laplacian pass on four elements side by side (NematicTerm::laplacian_pass,
/// fem/element_lanes.hpp): with with_geometry J^-1 and w det J at the positions x into geometry
/// and the lumped masses M_e,a = sum_q w_q N_a(q) into slot_masses; then, with the geometry it
/// holds, the stiffness reactions (K h)_e,a = sum_q (w grad_h J^-T) grad_xi N_a(q),
/// grad_h = (dh/dxi) J^-1, into slot_vectors (element e's corner a at e 2^dim + a). Both
/// routes read the same geometry, so the stiffness of a pass that reuses it is bit for bit
/// that of the pass that computed it.
template <int dim, bool with_geometry, class Batch, class Geometry, class ShapeValues>
CELLSPREAD_SIMD_CLONES void director_stiffness_batch(const Batch& batch, std::span<const Vec<dim>> x,
                                                     std::span<const Vec<dim>> h, const ShapeValues& shape_values,
                                                     Geometry& geometry, Vec<dim>* slot_vectors, double* slot_masses) {
  constexpr int n = nodes_per_element<dim>;
  constexpr int points = Q1<dim>::gauss_point_count;
  Lanes4 masses[n] = {};
  if constexpr (with_geometry) {
    LaneModes<dim> x_modes;
    gather_modes<dim, true>(batch, x, x_modes);
    for (int q = 0; q < points; ++q) {
      LaneTensor<dim> jacobian;
      lane_reference_gradient<dim>(x_modes, q, jacobian);
      Lanes4 determinant;
      lane_inverse<dim>(jacobian, geometry.inverse_jacobian[q], determinant);
      geometry.weighted_volume[q] = determinant * Q1<dim>::gauss_weight;
      for (int a = 0; a < n; ++a) masses[a] += geometry.weighted_volume[q] * shape_values[q][a];
    }
  }
  LaneModes<dim> h_modes;
  gather_modes<dim, false>(batch, h, h_modes);
  LaneModes<dim> reactions{};
  for (int q = 0; q < points; ++q) {
    const LaneTensor<dim>& inverse = geometry.inverse_jacobian[q];
    LaneTensor<dim> dh_dxi, grad_h, weighted;
    lane_reference_gradient<dim>(h_modes, q, dh_dxi);
    lane_product<dim>(dh_dxi, inverse, grad_h);             // dh_i/dx_j
    lane_product_transposed<dim>(grad_h, inverse, weighted);  // grad_h J^-T
    lane_scale<dim>(weighted, geometry.weighted_volume[q]);
    lane_accumulate_reactions<dim>(weighted, q, reactions);
  }
  store_reactions<dim>(batch, reactions, slot_vectors);
  if constexpr (with_geometry) {
    for (int l = 0; l < batch.count; ++l) {
      for (int a = 0; a < n; ++a) slot_masses[(batch.first + l) * n + a] = masses[a][l];
    }
  }
}

/// The director's element stiffness matrices on four elements side by side
/// (NematicTerm::assemble_element_stiffness_matrices): K_e,ab = sum_q w det J grad N_a . grad N_b
/// at the cached Gauss geometry (grad N = J^-T grad_xi N), the upper triangle (a <= b) summed
/// over q, column by column, into matrices.upper.
template <int dim, class Geometry, class ReferenceGradients, class MatrixBatch>
CELLSPREAD_SIMD_CLONES void director_element_matrices_batch(const Geometry& geometry,
                                                            const ReferenceGradients& reference_gradients,
                                                            MatrixBatch& matrices) {
  constexpr int n = nodes_per_element<dim>;
  constexpr int points = Q1<dim>::gauss_point_count;
  for (Lanes4& entry : matrices.upper) entry = Lanes4{};
  for (int q = 0; q < points; ++q) {
    const LaneTensor<dim>& inverse = geometry.inverse_jacobian[q];
    Lanes4 gradients[n][dim];  // grad N_a = J^-T grad_xi N_a, 1/m
    for (int a = 0; a < n; ++a) {
      for (int c = 0; c < dim; ++c) {
        Lanes4 sum = inverse.entry[0][c] * reference_gradients[q](0, a);
        for (int k = 1; k < dim; ++k) sum += inverse.entry[k][c] * reference_gradients[q](k, a);
        gradients[a][c] = sum;
      }
    }
    int index = 0;
    for (int b = 0; b < n; ++b) {
      Lanes4 weighted[dim];
      for (int c = 0; c < dim; ++c) weighted[c] = geometry.weighted_volume[q] * gradients[b][c];
      for (int a = 0; a <= b; ++a) {
        Lanes4 dot = gradients[a][0] * weighted[0];
        for (int c = 1; c < dim; ++c) dot += gradients[a][c] * weighted[c];
        matrices.upper[index++] += dot;
      }
    }
  }
}

/// (K h)_e,a = sum_b K_e,ab h_b on four elements side by side from the upper triangles
/// (NematicTerm::stiffness_pass_element_matrices), into slot_vectors.
template <int dim, class Batch, class MatrixBatch>
CELLSPREAD_SIMD_CLONES void director_element_matrices_apply(const Batch& batch, const MatrixBatch& matrices,
                                                            std::span<const Vec<dim>> h, Vec<dim>* slot_vectors) {
  constexpr int n = nodes_per_element<dim>;
  Lanes4 corner_h[n][dim];
  for (int b = 0; b < n; ++b) {
    for (int c = 0; c < dim; ++c) gather_lanes<dim>(batch, h, b, c, corner_h[b][c]);
  }
  const auto upper_index = [](int a, int b) { return a <= b ? b * (b + 1) / 2 + a : a * (a + 1) / 2 + b; };
  Lanes4 product[n][dim];
  for (int a = 0; a < n; ++a) {
    for (int c = 0; c < dim; ++c) {
      Lanes4 sum = matrices.upper[upper_index(a, 0)] * corner_h[0][c];
      for (int b = 1; b < n; ++b) sum += matrices.upper[upper_index(a, b)] * corner_h[b][c];
      product[a][c] = sum;
    }
  }
  for (int l = 0; l < batch.count; ++l) {
    const int slot = (batch.first + l) * n;
    for (int a = 0; a < n; ++a) {
      for (int c = 0; c < dim; ++c) slot_vectors[slot + a][c] = product[a][c][l];
    }
  }
}

/// The velocity gradient at the centres of four elements side by side
/// (NematicTerm::velocity_gradient_pass, Eq. 27): at xi = 0 only the linear modes have a slope,
/// du/dxi_d = U_(2^d) / 2^dim, so J = dx/dxi and dv/dxi come from the modes directly and
/// l = (dv/dxi) J^-1 = sum_b v_b (x) grad N_b; written weighted by the centre-point volume share
/// det J into element_velocity_gradients, det J into element_weights.
template <int dim, class Batch, class Tensor>
CELLSPREAD_SIMD_CLONES void director_velocity_gradient_batch(const Batch& batch, std::span<const Vec<dim>> x,
                                                             std::span<const Vec<dim>> v,
                                                             Tensor* element_velocity_gradients,
                                                             double* element_weights) {
  constexpr int n = nodes_per_element<dim>;
  LaneModes<dim> x_modes, v_modes;
  gather_modes<dim, true>(batch, x, x_modes);
  gather_modes<dim, false>(batch, v, v_modes);
  LaneTensor<dim> jacobian, dv_dxi, inverse, l;
  for (int c = 0; c < dim; ++c) {
    for (int d = 0; d < dim; ++d) {
      jacobian.entry[c][d] = x_modes[1 << d].component[c] * (1.0 / n);
      dv_dxi.entry[c][d] = v_modes[1 << d].component[c] * (1.0 / n);
    }
  }
  Lanes4 determinant;
  lane_inverse<dim>(jacobian, inverse, determinant);
  lane_product<dim>(dv_dxi, inverse, l);
  const Lanes4 weight = determinant * Q1<dim>::gauss_weight;
  for (int lane = 0; lane < batch.count; ++lane) {
    const int e = batch.first + lane;
    element_weights[e] = weight[lane];
    for (int i = 0; i < dim; ++i) {
      for (int j = 0; j < dim; ++j) element_velocity_gradients[e](i, j) = weight[lane] * l.entry[i][j][lane];
    }
  }
}

void require(bool condition, const std::string& message) {
  if (!condition) throw std::invalid_argument("NematicTerm: " + message);
}

}  // namespace

template <int dim>
NematicTerm<dim>::NematicTerm(int body, const Mesh<dim>& reference, std::vector<Face> anchored_faces,
                              const NematicParams& constants, std::vector<Vec<dim>> initial_director)
    : body_(body),
      constants_(constants),
      elements_(reference.elements),
      anchored_faces_(std::move(anchored_faces)),
      reference_nodes_(reference.nodes),
      h_(std::move(initial_director)) {
  const int nodes = reference.node_count();
  require(!elements_.empty(), "the reference mesh has no elements");
  require(constants_.gamma > 0.0 && constants_.epsilon > 0.0, "gamma and epsilon must be positive");
  require(constants_.eta >= 0.0 && constants_.nu1 >= 0.0 && constants_.nu2 >= 0.0 && constants_.lambda >= 0.0,
          "eta, nu1, nu2 and lambda must be non-negative");
  require(static_cast<int>(h_.size()) == nodes, "initial director has " + std::to_string(h_.size()) +
                                                    " entries, expected one per node (" + std::to_string(nodes) + ")");
  for (const auto& element : elements_) {
    for (const int node : element) require(node >= 0 && node < nodes, "element refers to a node outside the mesh");
  }
  for (const Face& face : anchored_faces_) {
    for (const int node : face) require(node >= 0 && node < nodes, "anchored face refers to a node outside the mesh");
  }
  anchored_nodes_ = face_set_nodes<dim>(anchored_faces_);
  anchored_slot_.assign(nodes, -1);
  for (std::size_t i = 0; i < anchored_nodes_.size(); ++i) anchored_slot_[anchored_nodes_[i]] = static_cast<int>(i);

  for (int q = 0; q < Element::gauss_point_count; ++q) {
    reference_gradients_[q] = Element::reference_gradients(Element::gauss_point(q));
    shape_values_[q] = Element::shape_functions(Element::gauss_point(q));
  }
  const std::span<const Vec<dim>> x0(reference.nodes);
  for (int e = 0; e < element_count(); ++e) {
    const NodalVectors corners_x = gather_corners<dim>(x0, elements_[e]);
    for (int q = 0; q < Element::gauss_point_count; ++q) {
      require(Element::jacobian(corners_x, reference_gradients_[q]).determinant() > 0.0,
              "reference element " + std::to_string(e) + " is inverted");
    }
  }

  // Node -> (element, corner) slots in element order: the deterministic gather.
  adjacency_offsets_.assign(nodes + 1, 0);
  for (const auto& element : elements_) {
    for (const int node : element) ++adjacency_offsets_[node + 1];
  }
  for (int n = 0; n < nodes; ++n) adjacency_offsets_[n + 1] += adjacency_offsets_[n];
  adjacency_slots_.resize(adjacency_offsets_.back());
  std::vector<int> fill(adjacency_offsets_.begin(), adjacency_offsets_.end() - 1);
  for (int e = 0; e < element_count(); ++e) {
    for (int a = 0; a < corners<dim>; ++a) adjacency_slots_[fill[elements_[e][a]]++] = e * corners<dim> + a;
  }

  const std::size_t slots = elements_.size() * corners<dim>;
  slot_vectors_.assign(slots, Vec<dim>::Zero());
  slot_masses_.assign(slots, 0.0);
  element_velocity_gradients_.assign(elements_.size(), Tensor::Zero());
  element_weights_.assign(elements_.size(), 0.0);
  stiffness_h_.assign(nodes, Vec<dim>::Zero());
  mass_.assign(nodes, 0.0);
  nodal_velocity_gradient_.assign(nodes, Tensor::Zero());
  nodal_rotation_.assign(nodes, Tensor::Identity());
  molecular_.assign(nodes, Vec<dim>::Zero());
  midpoint_.assign(nodes, Vec<dim>::Zero());
  next_h_.assign(nodes, Vec<dim>::Zero());
  forces_.assign(nodes, Vec<dim>::Zero());
  batches_ = element_batches(element_count(), [](int local) { return local; });
  batch_geometry_.resize(batches_.size());
  anchored_normals_.assign(anchored_nodes_.size(), Vec<dim>::Zero());
  face_is_free_.assign(anchored_faces_.size(), 1);
  node_is_anchored_.assign(anchored_nodes_.size(), 1);
  previous_forces_.assign(nodes, Vec<dim>::Zero());
  previous_positions_.assign(nodes, Vec<dim>::Zero());

  // Sec. 2.4: h(x, 0) = n on the surface; m0 and the initial axis of Eq. 46 from that state.
  apply_anchoring(x0, h_);
  initial_axis_.resize(elements_.size());
  for (int e = 0; e < element_count(); ++e) {
    const Vec<dim> mean = gather_corners<dim>(std::span<const Vec<dim>>(h_), elements_[e]).rowwise().mean();
    const double length = mean.norm();
    initial_axis_[e] = length > 0.0 ? Vec<dim>(mean / length) : Vec<dim>::Zero();
  }
  molecular_field_into(x0, h_);
  initial_dipole_ = element_dipoles(x0, h_, molecular_, nullptr);
  // The section's scheme choices (nematic.max_substeps, nematic.implicit_diffusion), in the
  // order their checks expect.
  set_max_substeps(constants.max_substeps);
  set_implicit_diffusion(constants.implicit_diffusion);
}

template <int dim>
std::vector<Vec<dim>> NematicTerm<dim>::radial_director(std::span<const Vec<dim>> x, const Vec<dim>& center,
                                                         double core_radius) {
  std::vector<Vec<dim>> h(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const Vec<dim> offset = x[i] - center;
    const double length = std::max(offset.norm(), core_radius);
    h[i] = length > 0.0 ? Vec<dim>(offset / length) : Vec<dim>::Zero();
  }
  return h;
}

template <int dim>
void NematicTerm<dim>::check_nodal(std::span<const Vec<dim>> values, const char* what) const {
  if (values.size() == h_.size()) return;  // the message is built only on failure: no allocation per step
  require(false, std::string(what) + " has " + std::to_string(values.size()) + " entries, expected one per node (" +
                     std::to_string(h_.size()) + ")");
}

template <int dim>
void NematicTerm<dim>::laplacian_pass(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h) {
  const int batches = static_cast<int>(batches_.size());
#pragma omp parallel for schedule(static) if (element_count() > kParallelElements)
  for (int b = 0; b < batches; ++b) {
    // The Gauss geometry is kept for the stress pass of the same add_forces and the director
    // substeps (same x).
    director_stiffness_batch<dim, true>(batches_[b], x, h, shape_values_, batch_geometry_[b], slot_vectors_.data(),
                                        slot_masses_.data());
  }
  const int nodes = static_cast<int>(h_.size());
#pragma omp parallel for schedule(static) if (nodes > static_cast<int>(kParallelThreshold))
  for (int n = 0; n < nodes; ++n) {  // both sums in one sweep (gather_slot_vectors' order)
    Vec<dim> stiffness = Vec<dim>::Zero();
    double mass = 0.0;
    for (int k = adjacency_offsets_[n]; k < adjacency_offsets_[n + 1]; ++k) {
      stiffness += slot_vectors_[adjacency_slots_[k]];
      mass += slot_masses_[adjacency_slots_[k]];
    }
    stiffness_h_[n] = stiffness;
    mass_[n] = mass;
  }
}

template <int dim>
void NematicTerm<dim>::stiffness_pass_cached_geometry(std::span<const Vec<dim>> h) {
  // The arithmetic of laplacian_pass with its J^-1 and w det J read back instead of
  // recomputed: bit for bit the K h a full pass at the same positions gives. M is a function
  // of the positions alone, so mass_ and slot_masses_ stay.
  const int batches = static_cast<int>(batches_.size());
#pragma omp parallel for schedule(static) if (element_count() > kParallelElements)
  for (int b = 0; b < batches; ++b) {
    director_stiffness_batch<dim, false>(batches_[b], std::span<const Vec<dim>>(), h, shape_values_,
                                         batch_geometry_[b], slot_vectors_.data(), nullptr);
  }
  gather_slot_vectors(std::span<Vec<dim>>(stiffness_h_));
}

template <int dim>
void NematicTerm<dim>::assemble_element_stiffness_matrices() {
  const int batches = static_cast<int>(batches_.size());
#pragma omp parallel for schedule(static) if (element_count() > kParallelElements)
  for (int b = 0; b < batches; ++b) {
    director_element_matrices_batch<dim>(batch_geometry_[b], reference_gradients_, element_stiffness_[b]);
  }
}

template <int dim>
void NematicTerm<dim>::stiffness_pass_element_matrices(std::span<const Vec<dim>> h) {
  const int batches = static_cast<int>(batches_.size());
#pragma omp parallel for schedule(static) if (element_count() > kParallelElements)
  for (int b = 0; b < batches; ++b) {
    director_element_matrices_apply<dim>(batches_[b], element_stiffness_[b], h, slot_vectors_.data());
  }
  gather_slot_vectors(std::span<Vec<dim>>(stiffness_h_));
}

template <int dim>
void NematicTerm<dim>::gather_slot_vectors(std::span<Vec<dim>> nodal) const {
  const int nodes = static_cast<int>(h_.size());
#pragma omp parallel for schedule(static) if (nodes > static_cast<int>(kParallelThreshold))
  for (int n = 0; n < nodes; ++n) {
    Vec<dim> sum = Vec<dim>::Zero();
    for (int k = adjacency_offsets_[n]; k < adjacency_offsets_[n + 1]; ++k) sum += slot_vectors_[adjacency_slots_[k]];
    nodal[n] = sum;
  }
}

template <int dim>
void NematicTerm<dim>::velocity_gradient_pass(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v) {
  // l = sum_b v_b (x) grad N_b at each element's centre (Eq. 27), weighted by the centre-point
  // volume share det J of each corner.
  const int batches = static_cast<int>(batches_.size());
#pragma omp parallel for schedule(static) if (element_count() > kParallelElements)
  for (int b = 0; b < batches; ++b) {
    director_velocity_gradient_batch<dim>(batches_[b], x, v, element_velocity_gradients_.data(),
                                          element_weights_.data());
  }
  const int nodes = static_cast<int>(h_.size());
#pragma omp parallel for schedule(static) if (nodes > static_cast<int>(kParallelThreshold))
  for (int n = 0; n < nodes; ++n) {
    Tensor l = Tensor::Zero();
    double weight = 0.0;
    for (int k = adjacency_offsets_[n]; k < adjacency_offsets_[n + 1]; ++k) {
      const int e = adjacency_slots_[k] / corners<dim>;
      l += element_velocity_gradients_[e];
      weight += element_weights_[e];
    }
    nodal_velocity_gradient_[n] = l / weight;
  }
}

template <int dim>
void NematicTerm<dim>::laplacian_at(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h) {
  check_nodal(x, "positions");
  check_nodal(h, "director");
  laplacian_cached_ = false;  // the buffers now hold (x, h), maybe not the step's (x^n, h^n)
  laplacian_pass(x, h);
}

template <int dim>
void NematicTerm<dim>::molecular_field_into(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h) {
  laplacian_at(x, h);
  // s_a = -eta lap(h)_a = eta (K h)_a / M_a (Eq. 25).
  const double eta = constants_.eta;
  for (std::size_t n = 0; n < h_.size(); ++n) molecular_[n] = (eta / mass_[n]) * stiffness_h_[n];
  extend_bulk_field_to_anchored_nodes(molecular_);
}

template <int dim>
void NematicTerm<dim>::extend_bulk_field_to_anchored_nodes(std::vector<Vec<dim>>& field) const {
  // At a held node (K h)_a / M_a is not lap(h): it keeps the boundary flux int N_a dh/dn dA of
  // the weak form over a lumped volume ~ A_a h_e / 2, i.e. ~ 2 |dh/dn| / h_e. For the linear
  // field x/R, to which the anchored director relaxes in R^2/gamma = 0.0125 t0, that is
  // s ~ 2 eta / (R h_e) = 4e4 Pa normal to the surface on the paper's mesh (1.4 Laplace
  // pressures), growing under refinement: a normal stress lambda h (x) s confined to the outer
  // element layer that squeezed it (measured: the apex column of the quick scene inverted at
  // 0.30 t0, its inner nodes rising faster than the surface). The bulk s is continuous up to
  // the surface, so a held node takes the mean of s over the free corners of its elements
  // (weighted by their lumped-mass shares): exact (0) for a linear field, first order in h_e
  // otherwise; 0 if every neighbour is held. Serial over the held nodes, in a fixed order.
  for (std::size_t i = 0; i < anchored_nodes_.size(); ++i) {
    if (!node_is_anchored_[i]) continue;
    const int node = anchored_nodes_[i];
    Vec<dim> sum = Vec<dim>::Zero();
    double weight = 0.0;
    for (int k = adjacency_offsets_[node]; k < adjacency_offsets_[node + 1]; ++k) {
      const int e = adjacency_slots_[k] / corners<dim>;
      for (int c = 0; c < corners<dim>; ++c) {
        const int neighbour = elements_[e][c];
        if (is_anchored(neighbour)) continue;
        const double share = slot_masses_[e * corners<dim> + c];
        sum += share * field[neighbour];
        weight += share;
      }
    }
    field[node] = weight > 0.0 ? Vec<dim>(sum / weight) : Vec<dim>::Zero();
  }
}

template <int dim>
std::vector<Vec<dim>> NematicTerm<dim>::nodal_molecular_field(std::span<const Vec<dim>> x,
                                                              std::span<const Vec<dim>> h) {
  molecular_field_into(x, h);
  return molecular_;
}

template <int dim>
std::vector<Vec<dim>> NematicTerm<dim>::nodal_laplacian(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h) {
  laplacian_at(x, h);
  std::vector<Vec<dim>> laplacian(h_.size());
  for (std::size_t n = 0; n < h_.size(); ++n) laplacian[n] = -stiffness_h_[n] / mass_[n];
  return laplacian;
}

template <int dim>
double NematicTerm<dim>::director_free_energy(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h) {
  laplacian_at(x, h);
  // 1/2 h^T K h + sum_a M_a R(h_a), summed per node in node order.
  return deterministic_sum(h_.size(), [&](std::size_t n) {
    return 0.5 * h[n].dot(stiffness_h_[n]) + mass_[n] * landau_ginzburg_potential<dim>(h[n], constants_.epsilon);
  });
}

template <int dim>
std::vector<Vec<dim>> NematicTerm<dim>::director_free_energy_gradient(std::span<const Vec<dim>> x,
                                                                      std::span<const Vec<dim>> h) {
  laplacian_at(x, h);
  std::vector<Vec<dim>> gradient(h_.size());
  for (std::size_t n = 0; n < h_.size(); ++n) {
    gradient[n] = stiffness_h_[n] + mass_[n] * landau_ginzburg_force<dim>(h[n], constants_.epsilon);
  }
  return gradient;
}

template <int dim>
std::vector<StepLimit> NematicTerm<dim>::step_limits(const SystemState<dim>& state) const {
  const std::vector<Vec<dim>>& x = state.bodies[body_].x;
  check_nodal(x, "positions");
  return director_step_limits<dim>(
      h_, constants_, body_, element_count(), implicit_diffusion_, max_substeps_, kSubstepFraction,
      "min_e 2 / (gamma lambda_max(M_e^-1 K_e)), K_e, M_e the element's Laplacian and lumped mass",
      [&](int e) { return element_diffusion_eigenvalue_bound(x, e); }, diffusion_limit_);
}

template <int dim>
double NematicTerm<dim>::element_diffusion_eigenvalue_bound(std::span<const Vec<dim>> x, int element) const {
  // Forward Euler on dh/dt = -gamma M^-1 K h is stable for dt <= 2 / (gamma lambda_max(M^-1 K)).
  // With the lumped mass, h^T K h = sum_e h_e^T K_e h_e <= max_e lambda_e h^T M h, where
  // lambda_e = lambda_max(M_e^-1 K_e) of the element (M_e its lumped shares, M_a >= M_e,a):
  // rigorous on any shape, and exact on a uniform grid of cubes (4 / a^2, the mode alternating
  // along one axis). Computed as the largest eigenvalue of M_e^-1/2 K_e M_e^-1/2. Cheaper
  // bounds are far off on the cube-sphere's flat corner elements: on the calibrated cell this
  // bound gives 1.902e-10 s, the finite-difference a^2 / (2 dim gamma) on the smallest
  // characteristic length 1.267e-10 s and Gershgorin's bound on K_e 1.216e-10 s; Gershgorin is
  // 1.33x low on a cube.
  const NodalVectors corners_x = gather_corners<dim>(x, elements_[element]);
  constexpr int n = corners<dim>;
  Eigen::Matrix<double, n, n> stiffness = Eigen::Matrix<double, n, n>::Zero();
  typename Element::NodalValues masses = Element::NodalValues::Zero();
  for (int q = 0; q < Element::gauss_point_count; ++q) {
    const GaussGeometry<dim> g = gauss_geometry<dim>(corners_x, reference_gradients_[q]);
    stiffness.noalias() += g.weighted_volume * (g.gradients.transpose() * g.gradients);
    masses += g.weighted_volume * shape_values_[q];
  }
  const typename Element::NodalValues scale = masses.cwiseSqrt().cwiseInverse();
  const Eigen::Matrix<double, n, n> scaled = scale.asDiagonal() * stiffness * scale.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, n, n>> solver(scaled, Eigen::EigenvaluesOnly);
  return solver.eigenvalues()[n - 1];  // ascending
}

template <int dim>
void NematicTerm<dim>::advance(const SystemState<dim>& state, double dt) {
  const BodyState<dim>& body = state.bodies[body_];
  check_nodal(body.x, "positions");
  check_nodal(body.v, "velocities");
  const int nodes = static_cast<int>(h_.size());
  // lap(h^n) at x^n: add_forces of the previous step left it in the buffers; otherwise (first
  // call, after an output call or a restore) it is recomputed at the positions that
  // add_forces saw last (bit for bit the same), or at x^(n+1) - dt v^(n+1/2).
  if (!laplacian_cached_) {
    if (has_previous_) {
      laplacian_at(previous_positions_, h_);
    } else {
      for (int n = 0; n < nodes; ++n) midpoint_[n] = body.x[n] - dt * body.v[n];
      laplacian_at(midpoint_, h_);
    }
  }
  for (int n = 0; n < nodes; ++n) midpoint_[n] = body.x[n] - (0.5 * dt) * body.v[n];
  velocity_gradient_pass(midpoint_, body.v);
  // Which faces are free at x^(n+1): decided before the update, so a node freed by contact
  // evolves from h^n (its last normal) and a node re-entering the free surface is reset. A
  // function of the state alone, so a resumed run rebuilds the same set bit for bit.
  update_free_faces(state);
  if (implicit_diffusion_) {
    advance_implicit_diffusion(state, dt);
    laplacian_cached_ = false;
    return;
  }
  // Substeps (max_substeps > 1): dt / substeps <= kSubstepFraction of the diffusion limit,
  // with l, the anchored normals and the Laplacian's geometry those of the whole step (x^n).
  const int substeps = substep_count(dt);
  const double sub_dt = dt / substeps;
  last_substeps_ = substeps;
  for (int k = 0; k < substeps; ++k) {
    if (k > 0) {
      // The Laplacian of the substeps is that of x^n, a fixed linear operator within the step:
      // its Gauss geometry (J^-1, w det J) and M are still in the buffers from the pass at
      // x^n (add_forces, or the recomputation above), so only K h is evaluated again. Without
      // a previous add_forces (no x^n saved) the substeps use x^(n+1), as before.
      if (has_previous_) {
        if (substeps >= kElementMatrixSubsteps) {
          if (k == 1) assemble_element_stiffness_matrices();
          stiffness_pass_element_matrices(h_);
        } else {
          stiffness_pass_cached_geometry(h_);
        }
      } else {
        laplacian_at(body.x, h_);
      }
    }
#pragma omp parallel for schedule(static) if (nodes > static_cast<int>(kParallelThreshold))
    for (int n = 0; n < nodes; ++n) {
      if (is_anchored(n)) {
        next_h_[n] = h_[n];  // reset to the surface normal below
        continue;
      }
      const Vec<dim> laplacian = -stiffness_h_[n] / mass_[n];
      const Tensor& l = nodal_velocity_gradient_[n];
      // The rotation depends on l and sub_dt alone, both fixed within the step: the first
      // substep computes it (a 3x3 inverse), the later ones read it back.
      if (k == 0) nodal_rotation_[n] = cayley_rotation<dim>(0.5 * (l - l.transpose()), sub_dt);
      const Vec<dim> predicted = h_[n] + sub_dt * director_rate_without_spin<dim>(h_[n], laplacian, l, constants_);
      next_h_[n] = nodal_rotation_[n] * predicted;
    }
    std::swap(h_, next_h_);
    apply_anchoring(body.x, h_);
  }
  laplacian_cached_ = false;
}

template <int dim>
template <class ElementOf>
std::vector<typename NematicTerm<dim>::ElementBatch> NematicTerm<dim>::element_batches(int count,
                                                                                      ElementOf element_of) const {
  constexpr int lanes = ElementBatch::lanes;
  std::vector<ElementBatch> batches(static_cast<std::size_t>((count + lanes - 1) / lanes));
  for (std::size_t b = 0; b < batches.size(); ++b) {
    ElementBatch& batch = batches[b];
    batch.first = static_cast<int>(b) * lanes;
    batch.count = std::min(lanes, count - batch.first);
    for (int l = 0; l < lanes; ++l) {
      const auto& element = elements_[static_cast<std::size_t>(element_of(batch.first + (l < batch.count ? l : 0)))];
      for (int a = 0; a < corners<dim>; ++a) batch.nodes[l][a] = element[a];
    }
  }
  return batches;
}

template <int dim>
void NematicTerm<dim>::refresh_diffusion_partition() {
  const int threads = element_count() > kParallelElements ? omp_get_max_threads() : 1;
  if (diffusion_partition_.threads == threads) return;
  diffusion_partition_ = partition_mesh(elements_, static_cast<int>(h_.size()), threads);
  diffusion_parts_.assign(diffusion_partition_.parts.size(), DiffusionPart{});
  for (std::size_t t = 0; t < diffusion_parts_.size(); ++t) {
    const std::vector<int>& elements = diffusion_partition_.parts[t].elements;
    const int count = static_cast<int>(elements.size());
    DiffusionPart& part = diffusion_parts_[t];
    part.batches = element_batches(count, [&](int local) { return elements[static_cast<std::size_t>(local)]; });
    part.stiffness.assign(part.batches.size(), ElementMatrixBatch{});
    part.slots.assign(static_cast<std::size_t>(count) * corners<dim>, Vec<dim>::Zero());
  }
}

template <int dim>
void NematicTerm<dim>::copy_part_stiffness(int part) {
  constexpr int lanes = ElementBatch::lanes;
  const std::vector<int>& elements = diffusion_partition_.parts[static_cast<std::size_t>(part)].elements;
  std::vector<ElementMatrixBatch>& stiffness = diffusion_parts_[static_cast<std::size_t>(part)].stiffness;
  for (std::size_t k = 0; k < elements.size(); ++k) {
    const ElementMatrixBatch& source = element_stiffness_[static_cast<std::size_t>(elements[k] / lanes)];
    ElementMatrixBatch& target = stiffness[k / lanes];
    const int from = elements[k] % lanes;
    const int to = static_cast<int>(k % lanes);
    for (int i = 0; i < ElementMatrixBatch::entries; ++i) target.upper[i][to] = source.upper[i][from];
  }
}

template <int dim>
void NematicTerm<dim>::diffusion_operator_part(int part, std::span<const Vec<dim>> y, double weight,
                                               std::vector<Vec<dim>>& product) {
  DiffusionPart& local = diffusion_parts_[static_cast<std::size_t>(part)];
  for (std::size_t b = 0; b < local.batches.size(); ++b) {
    director_element_matrices_apply<dim>(local.batches[b], local.stiffness[b], y, local.slots.data());
  }
  // Each owned node sums its slots in element order, as gather_slot_vectors does.
  const ThreadPartition::Part& owned = diffusion_partition_.parts[static_cast<std::size_t>(part)];
  const int first = diffusion_partition_.node_begin[static_cast<std::size_t>(part)];
  const int count = diffusion_partition_.node_begin[static_cast<std::size_t>(part) + 1] - first;
  for (int i = 0; i < count; ++i) {
    const int n = first + i;
    Vec<dim> stiffness = Vec<dim>::Zero();
    for (int k = owned.slot_offsets[i]; k < owned.slot_offsets[i + 1]; ++k) stiffness += local.slots[owned.local_slots[k]];
    product[n] = is_anchored(n) ? Vec<dim>::Zero() : Vec<dim>(mass_[n] * y[n] + weight * stiffness);
  }
}

template <int dim>
void NematicTerm<dim>::advance_implicit_diffusion(const SystemState<dim>& state, double dt) {
  const std::vector<Vec<dim>>& x = state.bodies[body_].x;
  const std::size_t nodes = h_.size();
  last_substeps_ = 1;
  // K_e and M of x^n: the Gauss geometry and M of the Laplacian pass at x^n are in the buffers
  // (advance() made sure), as for the substeps.
  assemble_element_stiffness_matrices();
  refresh_diffusion_partition();
  const ThreadPartition& partition = diffusion_partition_;
  const double weight = dt * constants_.gamma;  // m^2
  constexpr int n_corners = corners<dim>;
  constexpr int lanes = ElementBatch::lanes;
  const auto node_range = [&](int part) {
    return std::pair{partition.node_begin[static_cast<std::size_t>(part)],
                     partition.node_begin[static_cast<std::size_t>(part) + 1]};
  };
  // Per part: its copy of the element matrices; the Jacobi preconditioner M_a + dt gamma K_aa
  // (K_aa from the corners' diagonal entries, in element order); h* = R (h^n + dt r_0) at the
  // free nodes (the start of the iterations), R the step's Cayley rotation by the spin. The
  // rotation comes before the solve, so the diffusion damps its node-to-node differences as it
  // damps the rest; applied after the solve (h^(n+1) = R y) they reach s = eta K h / M undamped,
  // a force that answers v^(n+1/2) with a stiffness growing like dt (reference/numerics.md, "The
  // twin's implicit director": the same loop inverted a contact-line element of the 3D scene at
  // dt ~ 1e-8 s, 0.12 t0).
  for_each_part(partition, [&](int part) {
    copy_part_stiffness(part);
    const ThreadPartition::Part& owned = partition.parts[static_cast<std::size_t>(part)];
    const std::vector<ElementMatrixBatch>& stiffness = diffusion_parts_[static_cast<std::size_t>(part)].stiffness;
    const auto [first, end] = node_range(part);
    for (int n = first; n < end; ++n) {
      double diagonal = 0.0;
      for (int k = owned.slot_offsets[n - first]; k < owned.slot_offsets[n - first + 1]; ++k) {
        const int local = owned.local_slots[k] / n_corners;
        const int a = owned.local_slots[k] % n_corners;
        diagonal += stiffness[static_cast<std::size_t>(local / lanes)].upper[a * (a + 1) / 2 + a][local % lanes];
      }
      diffusion_diagonal_[n] = mass_[n] + weight * diagonal;
      if (is_anchored(n)) continue;
      const Tensor& l = nodal_velocity_gradient_[n];
      nodal_rotation_[n] = cayley_rotation<dim>(0.5 * (l - l.transpose()), dt);
      next_h_[n] = nodal_rotation_[n] * (h_[n] + dt * director_rate_without_spin<dim>(h_[n], Vec<dim>::Zero(), l, constants_));
      diffusion_rhs_[n] = mass_[n] * next_h_[n];
    }
  });
  apply_anchoring(x, next_h_);
  // Preconditioned conjugate gradients on the free nodes (the held ones stay as set). Each
  // operation is one parallel region: the part's node loop (and operator apply), a barrier, then
  // its share of the dot products in fixed blocks (PartitionedSum): the same bits on any team size.
  const auto free_rhs_squared = [&](std::size_t n) { return is_anchored(static_cast<int>(n)) ? 0.0 : diffusion_rhs_[n].squaredNorm(); };
  const double rhs_squared = deterministic_sum(nodes, partition, free_rhs_squared);
  const double stop_squared = kDiffusionTolerance * kDiffusionTolerance * rhs_squared;
  const auto residual_dot_preconditioned = [&](std::size_t n) {
    return diffusion_residual_[n].squaredNorm() / diffusion_diagonal_[n];
  };
  const auto residual_squared = [&](std::size_t n) { return diffusion_residual_[n].squaredNorm(); };
  const auto loop_then_norms = [&](auto&& loop) {
    const auto [preconditioned, stopping] = loop_then_sums(nodes, partition, loop, residual_dot_preconditioned, residual_squared);
    return ConjugateGradientNorms{preconditioned, stopping};
  };
  const ConjugateGradientOutcome outcome = solve_conjugate_gradients(
      ConjugateGradientSteps{
          [&] {
            return loop_then_norms([&](int part) {
              diffusion_operator_part(part, next_h_, weight, diffusion_product_);
              const auto [first, end] = node_range(part);
              for (int n = first; n < end; ++n) {
                diffusion_residual_[n] = is_anchored(n) ? Vec<dim>::Zero() : Vec<dim>(diffusion_rhs_[n] - diffusion_product_[n]);
                diffusion_direction_[n] = diffusion_residual_[n] / diffusion_diagonal_[n];
              }
            });
          },
          [&] {
            return loop_then_sums(
                nodes, partition, [&](int part) { diffusion_operator_part(part, diffusion_direction_, weight, diffusion_product_); },
                [&](std::size_t n) { return diffusion_direction_[n].dot(diffusion_product_[n]); })[0];
          },
          [&](double alpha) {
            return loop_then_norms([&](int part) {
              const auto [first, end] = node_range(part);
              for (int n = first; n < end; ++n) {
                next_h_[n] += alpha * diffusion_direction_[n];
                diffusion_residual_[n] -= alpha * diffusion_product_[n];
              }
            });
          },
          [&](double beta) {
            for_each_part(partition, [&](int part) {
              const auto [first, end] = node_range(part);
              for (int n = first; n < end; ++n) {
                diffusion_direction_[n] = diffusion_residual_[n] / diffusion_diagonal_[n] + beta * diffusion_direction_[n];
              }
            });
          }},
      stop_squared, kDiffusionMaxIterations);
  if (!outcome.converged) {
    throw SimulationFailure("the director diffusion's conjugate gradients did not converge in " +
                                std::to_string(outcome.iterations) + " iterations",
                            state.step, state.time);
  }
  const int iterations = outcome.iterations;
  last_diffusion_iterations_ = iterations;
  diffusion_iterations_total_ += iterations;
  ++diffusion_solves_;
  std::swap(h_, next_h_);  // h^(n+1) = y: rotated already, the held nodes on the normals
}

template <int dim>
void NematicTerm<dim>::set_implicit_diffusion(bool implicit) {
  require(!implicit || max_substeps_ == 1, "implicit diffusion excludes substeps (max_substeps 1)");
  implicit_diffusion_ = implicit;
  if (!implicit) return;
  // Allocated here, never per step.
  if (element_stiffness_.size() != batches_.size()) element_stiffness_.resize(batches_.size());
  const std::size_t nodes = h_.size();
  for (auto* buffer : {&diffusion_rhs_, &diffusion_residual_, &diffusion_direction_, &diffusion_product_}) {
    buffer->assign(nodes, Vec<dim>::Zero());
  }
  diffusion_diagonal_.assign(nodes, 0.0);
}

template <int dim>
int NematicTerm<dim>::substep_count(double dt) const {
  if (max_substeps_ <= 1 || !std::isfinite(diffusion_limit_) || diffusion_limit_ <= 0.0) return 1;
  return std::max(1, static_cast<int>(std::ceil(dt / (kSubstepFraction * diffusion_limit_))));
}

template <int dim>
void NematicTerm<dim>::set_max_substeps(int max_substeps) {
  require(max_substeps >= 1, "max_substeps must be at least 1");
  require(max_substeps == 1 || !implicit_diffusion_, "substeps exclude the implicit diffusion");
  max_substeps_ = max_substeps;
  // The element matrices of the substeps (36 doubles per element), allocated here, never per step.
  if (max_substeps_ > 1 && element_stiffness_.size() != batches_.size()) element_stiffness_.resize(batches_.size());
}

template <int dim>
std::vector<Vec<dim>> NematicTerm<dim>::anchored_normals(std::span<const Vec<dim>> x) const {
  std::vector<Vec<dim>> normals(anchored_nodes_.size());
  anchored_normals_into(x, normals);
  return normals;
}

template <int dim>
void NematicTerm<dim>::anchored_normals_into(std::span<const Vec<dim>> x, std::vector<Vec<dim>>& normals) const {
  std::fill(normals.begin(), normals.end(), Vec<dim>::Zero());
  for (std::size_t f = 0; f < anchored_faces_.size(); ++f) {
    if (!face_is_free_[f]) continue;  // a contact face holds no normal (natural condition)
    const Face& face = anchored_faces_[f];
    Vec<dim> area;  // outward vector area of the face (length in 2D)
    if constexpr (dim == 2) {
      const Vec<2> t = x[face[1]] - x[face[0]];
      area = Vec<2>(t.y(), -t.x());
    } else {
      // Exact vector area of a bilinear quad: half the cross product of its diagonals.
      area = 0.5 * (x[face[2]] - x[face[0]]).cross(x[face[3]] - x[face[1]]);
    }
    for (const int node : face) normals[anchored_slot_[node]] += area;
  }
  for (Vec<dim>& normal : normals) {
    const double length = normal.norm();
    if (length > 0.0) normal /= length;
  }
}

template <int dim>
void NematicTerm<dim>::apply_anchoring(std::span<const Vec<dim>> x, std::vector<Vec<dim>>& field) {
  if (anchored_nodes_.empty()) return;
  anchored_normals_into(x, anchored_normals_);  // a member buffer: no allocation per step
  for (std::size_t i = 0; i < anchored_nodes_.size(); ++i) {
    if (node_is_anchored_[i]) field[anchored_nodes_[i]] = anchored_normals_[i];
  }
}

template <int dim>
void NematicTerm<dim>::anchor_free_surface_only(ContactWeightSource contact_weights) {
  contact_weights_ = std::move(contact_weights);
  contact_weight_buffer_.assign(anchored_faces_.size(), 0.0);
}

template <int dim>
void NematicTerm<dim>::update_free_faces(const SystemState<dim>& state) {
  if (!contact_weights_) return;  // every anchored face stays free (the constructor's state)
  contact_weights_(state, std::span<double>(contact_weight_buffer_));
  for (std::size_t f = 0; f < anchored_faces_.size(); ++f) {
    face_is_free_[f] = contact_weight_buffer_[f] < kFreeFaceContactWeight ? 1 : 0;
  }
  // A candidate node is anchored while at least one of its faces is free: the contact line's
  // nodes take the normal of the free surface's side, the nodes inside the contact patch none.
  std::fill(node_is_anchored_.begin(), node_is_anchored_.end(), 0);
  for (std::size_t f = 0; f < anchored_faces_.size(); ++f) {
    if (!face_is_free_[f]) continue;
    for (const int node : anchored_faces_[f]) node_is_anchored_[anchored_slot_[node]] = 1;
  }
}

template <int dim>
bool NematicTerm<dim>::is_anchored(int node) const {
  const int slot = anchored_slot_[node];
  return slot >= 0 && node_is_anchored_[slot] != 0;
}

template <int dim>
void NematicTerm<dim>::set_director(std::vector<Vec<dim>> h) {
  check_nodal(h, "director");
  h_ = std::move(h);
  laplacian_cached_ = false;
}

namespace {

template <int dim>
std::vector<double> flatten(const std::vector<Vec<dim>>& values) {
  std::vector<double> flat;
  flat.reserve(values.size() * dim);
  for (const Vec<dim>& value : values) flat.insert(flat.end(), value.data(), value.data() + dim);
  return flat;
}

template <int dim>
void unflatten(const std::vector<double>& flat, std::vector<Vec<dim>>& values, const std::string& name) {
  require(flat.size() == values.size() * dim, "checkpoint array " + name + " has " + std::to_string(flat.size()) +
                                                  " values, expected " + std::to_string(values.size() * dim));
  for (std::size_t i = 0; i < values.size(); ++i) {
    for (int d = 0; d < dim; ++d) values[i][d] = flat[i * dim + d];
  }
}

}  // namespace

template <int dim>
TermStateArrays NematicTerm<dim>::internal_state() const {
  constexpr int dipole_size = DipoleMoment<dim>::RowsAtCompileTime;
  std::vector<double> dipoles;
  dipoles.reserve(initial_dipole_.size() * dipole_size);
  for (const auto& m : initial_dipole_) dipoles.insert(dipoles.end(), m.data(), m.data() + dipole_size);
  return {{"director", flatten<dim>(h_)},
          {"initial_dipole", std::move(dipoles)},
          {"work", {work_}},
          {"previous_forces", flatten<dim>(previous_forces_)},
          {"previous_positions", flatten<dim>(previous_positions_)},
          {"has_previous", {has_previous_ ? 1.0 : 0.0}},
          {"diffusion_limit", {diffusion_limit_}}};
}

template <int dim>
void NematicTerm<dim>::restore_internal_state(const TermStateArrays& arrays) {
  const auto find = [&](const std::string& name) -> const std::vector<double>& {
    for (const auto& [key, values] : arrays) {
      if (key == name) return values;
    }
    throw std::invalid_argument("NematicTerm: checkpoint lacks the array " + name);
  };
  constexpr int dipole_size = DipoleMoment<dim>::RowsAtCompileTime;
  const std::vector<double>& dipoles = find("initial_dipole");
  require(dipoles.size() == initial_dipole_.size() * dipole_size, "checkpoint array initial_dipole has the wrong size");
  const std::vector<double>& work = find("work");
  const std::vector<double>& has_previous = find("has_previous");
  require(work.size() == 1 && has_previous.size() == 1, "checkpoint arrays work and has_previous hold one value each");
  for (const char* name : {"director", "previous_forces", "previous_positions"}) {
    require(find(name).size() == h_.size() * dim, std::string("checkpoint array ") + name + " has the wrong size");
  }
  unflatten<dim>(find("director"), h_, "director");
  unflatten<dim>(find("previous_forces"), previous_forces_, "previous_forces");
  unflatten<dim>(find("previous_positions"), previous_positions_, "previous_positions");
  for (std::size_t e = 0; e < initial_dipole_.size(); ++e) {
    for (int k = 0; k < dipole_size; ++k) initial_dipole_[e][k] = dipoles[e * dipole_size + k];
  }
  work_ = work[0];
  has_previous_ = has_previous[0] != 0.0;
  const std::vector<double>& limit = find("diffusion_limit");
  require(limit.size() == 1, "checkpoint array diffusion_limit holds one value");
  diffusion_limit_ = limit[0];
  laplacian_cached_ = false;
}

template class NematicTerm<2>;
template class NematicTerm<3>;

}  // namespace cellspread
