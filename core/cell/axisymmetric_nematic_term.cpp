// AxisymmetricNematicTerm: the director field of Eq. 25-29 without swirl on the meridional quads
// of an axisymmetric scene, its update, stresses, step limits, output fields (Eq. 43-46) and
// checkpoint state. The formulas are in cell/axisymmetric_nematic_term.hpp.

#include "cell/axisymmetric_nematic_term.hpp"

#include "solver/conjugate_gradients.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

namespace cellspread {

namespace {

constexpr int kCorners = Q1<2>::node_count;

void require(bool condition, const std::string& message) {
  if (!condition) throw std::invalid_argument("AxisymmetricNematicTerm: " + message);
}

Q1<2>::NodalVectors gather(std::span<const Vec<2>> nodal, const Mesh<2>::Element& element) {
  Q1<2>::NodalVectors values;
  for (int a = 0; a < kCorners; ++a) values.col(a) = nodal[element[a]];
  return values;
}

/// One Gauss point of the 2 x 2 rule on the element with corners `corners` (current or
/// reference): N_a, grad N_a = (dN_a/dr, dN_a/dz) (columns), r at the point, det(dx/dxi) and the
/// revolved weight 2 pi r det(dx/dxi) w.
struct RevolvedGaussPoint {
  Q1<2>::NodalValues shape;
  Q1<2>::NodalGradients gradients;
  double radius;           ///< m
  double jacobian;         ///< m^2
  double weighted_volume;  ///< m^3
};

RevolvedGaussPoint revolved_gauss_point(const Q1<2>::NodalVectors& corners, int q) {
  const Q1<2>::Point xi = Q1<2>::gauss_point(q);
  const Q1<2>::NodalGradients reference_gradients = Q1<2>::reference_gradients(xi);
  const Q1<2>::Tensor jacobian = Q1<2>::jacobian(corners, reference_gradients);
  RevolvedGaussPoint point;
  point.shape = Q1<2>::shape_functions(xi);
  point.jacobian = jacobian.determinant();
  point.gradients = jacobian.inverse().transpose() * reference_gradients;
  point.radius = corners.row(0).dot(point.shape.transpose());
  point.weighted_volume = 2.0 * std::numbers::pi * point.radius * point.jacobian * Q1<2>::gauss_weight;
  return point;
}

bool usable(const RevolvedGaussPoint& point) { return point.jacobian > 0.0 && point.radius > 0.0; }

/// R of the polar decomposition F = R U (2 x 2, proper).
Eigen::Matrix2d proper_rotation(const Eigen::Matrix2d& deformation_gradient) {
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(deformation_gradient, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix2d u = svd.matrixU();
  const Eigen::Matrix2d v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0.0) u.col(1) *= -1.0;
  return u * v.transpose();
}

}  // namespace

AxisymmetricNematicTerm::AxisymmetricNematicTerm(int body, const Mesh<2>& reference, std::vector<Face> anchored_faces,
                                                 const NematicParams& params, std::vector<Vec<2>> initial_director)
    : body_(body),
      constants_(params),
      elements_(reference.elements),
      reference_nodes_(reference.nodes),
      anchored_faces_(std::move(anchored_faces)),
      h_(std::move(initial_director)) {
  const int nodes = reference.node_count();
  require(!elements_.empty(), "the reference mesh has no elements");
  require(constants_.gamma > 0.0 && constants_.epsilon > 0.0, "gamma and epsilon must be positive");
  require(constants_.eta >= 0.0 && constants_.nu1 >= 0.0 && constants_.nu2 >= 0.0 && constants_.lambda >= 0.0,
          "eta, nu1, nu2 and lambda must be non-negative");
  require(static_cast<int>(h_.size()) == nodes, "initial director has " + std::to_string(h_.size()) +
                                                    " entries, expected one per node (" + std::to_string(nodes) + ")");
  for (const Vec<2>& x : reference_nodes_) require(x[0] >= 0.0, "a reference node lies at R < 0");
  for (const auto& element : elements_) {
    for (const int node : element) require(node >= 0 && node < nodes, "element refers to a node outside the mesh");
  }
  for (const Face& face : anchored_faces_) {
    for (const int node : face) require(node >= 0 && node < nodes, "anchored face refers to a node outside the mesh");
  }
  for (int e = 0; e < element_count(); ++e) {
    const Q1<2>::NodalVectors corners = gather(reference_nodes_, elements_[e]);
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
      require(usable(revolved_gauss_point(corners, q)),
              "reference element " + std::to_string(e) + " is inverted, clockwise or off the half-plane r > 0");
    }
  }

  // The axis: node set "axis" (meridional_half) and every node at R = 0.
  on_axis_.assign(nodes, 0);
  if (const auto axis = reference.node_sets.find("axis"); axis != reference.node_sets.end()) {
    for (const int node : axis->second) {
      require(node >= 0 && node < nodes, "node set axis refers to a node outside the mesh");
      on_axis_[node] = 1;
    }
  }
  for (int n = 0; n < nodes; ++n) {
    if (reference_nodes_[n][0] == 0.0) on_axis_[n] = 1;
    if (on_axis_[n]) axis_nodes_.push_back(n);
  }

  anchored_nodes_ = face_set_nodes<2>(anchored_faces_);
  anchored_slot_.assign(nodes, -1);
  for (std::size_t i = 0; i < anchored_nodes_.size(); ++i) anchored_slot_[anchored_nodes_[i]] = static_cast<int>(i);

  // Node -> (element, corner) slots in element order.
  adjacency_offsets_.assign(nodes + 1, 0);
  for (const auto& element : elements_) {
    for (const int node : element) ++adjacency_offsets_[node + 1];
  }
  for (int n = 0; n < nodes; ++n) adjacency_offsets_[n + 1] += adjacency_offsets_[n];
  adjacency_slots_.resize(adjacency_offsets_.back());
  std::vector<int> fill(adjacency_offsets_.begin(), adjacency_offsets_.end() - 1);
  for (int e = 0; e < element_count(); ++e) {
    for (int a = 0; a < kCorners; ++a) adjacency_slots_[fill[elements_[e][a]]++] = e * kCorners + a;
  }

  operators_.resize(elements_.size());
  stiffness_h_.assign(nodes, Vec<2>::Zero());
  mass_.assign(nodes, 0.0);
  nodal_velocity_gradient_.assign(nodes, Eigen::Matrix2d::Zero());
  nodal_hoop_rate_.assign(nodes, 0.0);
  velocity_gradient_weights_.assign(nodes, 0.0);
  nodal_rotation_.assign(nodes, Eigen::Matrix2d::Identity());
  molecular_.assign(nodes, Vec<2>::Zero());
  midpoint_.assign(nodes, Vec<2>::Zero());
  next_h_.assign(nodes, Vec<2>::Zero());
  forces_.assign(nodes, Vec<2>::Zero());
  anchored_normals_.assign(anchored_nodes_.size(), Vec<2>::Zero());
  face_is_free_.assign(anchored_faces_.size(), 1);
  node_is_anchored_.assign(anchored_nodes_.size(), 1);
  previous_forces_.assign(nodes, Vec<2>::Zero());
  previous_positions_.assign(nodes, Vec<2>::Zero());

  // Sec. 2.4: h(x, 0) = n on the surface, h_r = 0 on the axis; m0 and the initial axis from it.
  const std::span<const Vec<2>> x0(reference_nodes_);
  apply_anchoring(x0, h_);
  enforce_axis(h_);
  initial_axis_.resize(elements_.size());
  for (int e = 0; e < element_count(); ++e) {
    const Vec<2> mean = gather(h_, elements_[e]).rowwise().mean();
    const double length = mean.norm();
    initial_axis_[e] = length > 0.0 ? Vec<2>(mean / length) : Vec<2>::Zero();
  }
  laplacian_at(x0, h_);
  molecular_field_from_buffers();
  initial_dipole_ = element_dipoles(x0, h_, molecular_, nullptr);
  set_max_substeps(params.max_substeps);
  set_implicit_diffusion(params.implicit_diffusion);
}

std::vector<Vec<2>> AxisymmetricNematicTerm::radial_director(std::span<const Vec<2>> x, const Vec<2>& center,
                                                             double core_radius) {
  require(center[0] == 0.0, "the radial director's centre must lie on the axis (r = 0), got r = " +
                                std::to_string(center[0]) + " m");
  return NematicTerm<2>::radial_director(x, center, core_radius);
}

void AxisymmetricNematicTerm::check_nodal(std::size_t size, const char* what) const {
  if (size == h_.size()) return;
  require(false, std::string(what) + " has " + std::to_string(size) + " entries, expected one per node (" +
                     std::to_string(h_.size()) + ")");
}

// ---- the Laplacian of Eq. 26 with its hoop block ----

void AxisymmetricNematicTerm::assemble_operators(std::span<const Vec<2>> x) {
  laplacian_cached_ = false;  // the buffers now hold x, maybe not the step's x^n
  std::fill(mass_.begin(), mass_.end(), 0.0);
  for (int e = 0; e < element_count(); ++e) {
    const Q1<2>::NodalVectors corners = gather(x, elements_[e]);
    ElementOperator& op = operators_[e];
    op.gradient.setZero();
    op.hoop.setZero();
    op.masses.setZero();
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
      const RevolvedGaussPoint p = revolved_gauss_point(corners, q);
      if (!usable(p)) continue;  // an inverted element: the fluid term reports it
      op.gradient.noalias() += p.weighted_volume * (p.gradients.transpose() * p.gradients);
      op.hoop.noalias() += (p.weighted_volume / (p.radius * p.radius)) * (p.shape * p.shape.transpose());
      op.masses += p.weighted_volume * p.shape;
    }
    for (int a = 0; a < kCorners; ++a) mass_[elements_[e][a]] += op.masses[a];
  }
}

void AxisymmetricNematicTerm::apply_stiffness(std::span<const Vec<2>> h) {
  std::fill(stiffness_h_.begin(), stiffness_h_.end(), Vec<2>::Zero());
  for (int e = 0; e < element_count(); ++e) {
    const ElementOperator& op = operators_[e];
    Eigen::Vector4d radial, axial;
    for (int a = 0; a < kCorners; ++a) {
      radial[a] = h[elements_[e][a]][0];
      axial[a] = h[elements_[e][a]][1];
    }
    // (K h)_r = int grad N . grad h_r + N h_r / r^2 dV, (K h)_z = int grad N . grad h_z dV.
    const Eigen::Vector4d k_radial = op.gradient * radial + op.hoop * radial;
    const Eigen::Vector4d k_axial = op.gradient * axial;
    for (int a = 0; a < kCorners; ++a) stiffness_h_[elements_[e][a]] += Vec<2>(k_radial[a], k_axial[a]);
  }
}

void AxisymmetricNematicTerm::laplacian_at(std::span<const Vec<2>> x, std::span<const Vec<2>> h) {
  check_nodal(x.size(), "positions");
  check_nodal(h.size(), "director");
  assemble_operators(x);
  apply_stiffness(h);
}

void AxisymmetricNematicTerm::molecular_field_from_buffers() {
  // s_a = -eta lap(h)_a = eta (K h)_a / M_a (Eq. 25).
  const double eta = constants_.eta;
  for (std::size_t n = 0; n < h_.size(); ++n) {
    molecular_[n] = mass_[n] > 0.0 ? Vec<2>((eta / mass_[n]) * stiffness_h_[n]) : Vec<2>::Zero();
  }
  extend_bulk_field_to_anchored_nodes(molecular_);
  enforce_axis(molecular_);  // (lap h)_r = 0 on the axis by symmetry
}

void AxisymmetricNematicTerm::extend_bulk_field_to_anchored_nodes(std::vector<Vec<2>>& field) const {
  // The plane term's reason (cell/director_update.cpp): at a held node (K h)_a / M_a is the
  // boundary flux over the first layer's volume, not lap(h). The mean over the free corners of
  // its elements, weighted by their corner masses; 0 if every neighbour is held.
  for (std::size_t i = 0; i < anchored_nodes_.size(); ++i) {
    if (!node_is_anchored_[i]) continue;
    const int node = anchored_nodes_[i];
    Vec<2> sum = Vec<2>::Zero();
    double weight = 0.0;
    for (int k = adjacency_offsets_[node]; k < adjacency_offsets_[node + 1]; ++k) {
      const int e = adjacency_slots_[k] / kCorners;
      for (int c = 0; c < kCorners; ++c) {
        const int neighbour = elements_[e][c];
        if (is_anchored(neighbour)) continue;
        const double share = operators_[e].masses[c];
        sum += share * field[neighbour];
        weight += share;
      }
    }
    field[node] = weight > 0.0 ? Vec<2>(sum / weight) : Vec<2>::Zero();
  }
}

void AxisymmetricNematicTerm::enforce_axis(std::vector<Vec<2>>& field) const {
  for (const int node : axis_nodes_) field[node][0] = 0.0;
}

std::vector<Vec<2>> AxisymmetricNematicTerm::nodal_molecular_field(std::span<const Vec<2>> x,
                                                                   std::span<const Vec<2>> h) {
  laplacian_at(x, h);
  molecular_field_from_buffers();
  return molecular_;
}

std::vector<Vec<2>> AxisymmetricNematicTerm::nodal_laplacian(std::span<const Vec<2>> x, std::span<const Vec<2>> h) {
  laplacian_at(x, h);
  std::vector<Vec<2>> laplacian(h_.size());
  for (std::size_t n = 0; n < h_.size(); ++n) {
    laplacian[n] = mass_[n] > 0.0 ? Vec<2>(-stiffness_h_[n] / mass_[n]) : Vec<2>::Zero();
  }
  enforce_axis(laplacian);
  return laplacian;
}

std::vector<double> AxisymmetricNematicTerm::lumped_masses(std::span<const Vec<2>> x) {
  check_nodal(x.size(), "positions");
  assemble_operators(x);
  return mass_;
}

double AxisymmetricNematicTerm::director_free_energy(std::span<const Vec<2>> x, std::span<const Vec<2>> h) {
  laplacian_at(x, h);
  double energy = 0.0;  // in node order
  for (std::size_t n = 0; n < h_.size(); ++n) {
    energy += 0.5 * h[n].dot(stiffness_h_[n]) + mass_[n] * landau_ginzburg_potential<2>(h[n], constants_.epsilon);
  }
  return energy;
}

std::vector<Vec<2>> AxisymmetricNematicTerm::director_free_energy_gradient(std::span<const Vec<2>> x,
                                                                          std::span<const Vec<2>> h) {
  laplacian_at(x, h);
  std::vector<Vec<2>> gradient(h_.size());
  for (std::size_t n = 0; n < h_.size(); ++n) {
    gradient[n] = stiffness_h_[n] + mass_[n] * landau_ginzburg_force<2>(h[n], constants_.epsilon);
  }
  return gradient;
}

// ---- the velocity gradient (Eq. 27) ----

void AxisymmetricNematicTerm::velocity_gradient_pass(std::span<const Vec<2>> x, std::span<const Vec<2>> v) {
  const Q1<2>::NodalGradients centre = Q1<2>::reference_gradients(Vec<2>::Zero());
  std::vector<Eigen::Matrix2d>& l_sum = nodal_velocity_gradient_;
  std::vector<double>& hoop_sum = nodal_hoop_rate_;
  std::fill(l_sum.begin(), l_sum.end(), Eigen::Matrix2d::Zero());
  std::fill(hoop_sum.begin(), hoop_sum.end(), 0.0);
  std::fill(velocity_gradient_weights_.begin(), velocity_gradient_weights_.end(), 0.0);
  for (int e = 0; e < element_count(); ++e) {
    const Q1<2>::NodalVectors corners_x = gather(x, elements_[e]);
    const Q1<2>::NodalVectors corners_v = gather(v, elements_[e]);
    const Eigen::Matrix2d jacobian = corners_x * centre.transpose();
    const double determinant = jacobian.determinant();
    const double centre_radius = corners_x.row(0).mean();
    if (!(determinant > 0.0) || !(centre_radius > 0.0)) continue;  // inverted: the fluid term reports it
    // l = (dv/dxi) J^-1 = sum_b v_b (x) grad N_b at the centre; l_thth = v_r(c) / r(c).
    const Eigen::Matrix2d l = (corners_v * centre.transpose()) * jacobian.inverse();
    const double hoop = corners_v.row(0).mean() / centre_radius;
    const double weight = 2.0 * std::numbers::pi * centre_radius * determinant;  // centre-point revolved volume / 4
    for (int a = 0; a < kCorners; ++a) {
      const int node = elements_[e][a];
      l_sum[node] += weight * l;
      hoop_sum[node] += weight * hoop;
      velocity_gradient_weights_[node] += weight;
    }
  }
  for (std::size_t n = 0; n < h_.size(); ++n) {
    const double weight = velocity_gradient_weights_[n];
    if (weight > 0.0) {
      l_sum[n] /= weight;
      hoop_sum[n] /= weight;
    }
    // A symmetric flow has dv_r/dz = dv_z/dr = 0 on the axis (both odd in r).
    if (on_axis_[n]) l_sum[n](0, 1) = l_sum[n](1, 0) = 0.0;
  }
}

// ---- anchoring ----

std::vector<Vec<2>> AxisymmetricNematicTerm::anchored_normals(std::span<const Vec<2>> x) const {
  check_nodal(x.size(), "positions");
  std::vector<Vec<2>> normals(anchored_nodes_.size());
  anchored_normals_into(x, normals);
  return normals;
}

void AxisymmetricNematicTerm::anchored_normals_into(std::span<const Vec<2>> x, std::vector<Vec<2>>& normals) const {
  std::fill(normals.begin(), normals.end(), Vec<2>::Zero());
  for (std::size_t f = 0; f < anchored_faces_.size(); ++f) {
    if (!face_is_free_[f]) continue;  // a contact face holds no normal
    const Face& face = anchored_faces_[f];
    const Vec<2> t = x[face[1]] - x[face[0]];
    // Outward normal times the frustum's area pi (r_a + r_b) |t|.
    const Vec<2> area = (std::numbers::pi * (x[face[0]][0] + x[face[1]][0])) * Vec<2>(t.y(), -t.x());
    for (const int node : face) normals[anchored_slot_[node]] += area;
  }
  for (std::size_t i = 0; i < normals.size(); ++i) {
    Vec<2>& normal = normals[i];
    if (on_axis_[anchored_nodes_[i]]) normal[0] = 0.0;  // a pole: along z by symmetry
    const double length = normal.norm();
    if (length > 0.0) normal /= length;
  }
}

void AxisymmetricNematicTerm::apply_anchoring(std::span<const Vec<2>> x, std::vector<Vec<2>>& field) {
  if (anchored_nodes_.empty()) return;
  anchored_normals_into(x, anchored_normals_);
  for (std::size_t i = 0; i < anchored_nodes_.size(); ++i) {
    if (node_is_anchored_[i]) field[anchored_nodes_[i]] = anchored_normals_[i];
  }
}

void AxisymmetricNematicTerm::anchor_free_surface_only(ContactWeightSource contact_weights) {
  contact_weights_ = std::move(contact_weights);
  contact_weight_buffer_.assign(anchored_faces_.size(), 0.0);
}

void AxisymmetricNematicTerm::update_free_faces(const SystemState<2>& state) {
  if (!contact_weights_) return;
  contact_weights_(state, std::span<double>(contact_weight_buffer_));
  for (std::size_t f = 0; f < anchored_faces_.size(); ++f) {
    face_is_free_[f] = contact_weight_buffer_[f] < kFreeFaceContactWeight ? 1 : 0;
  }
  std::fill(node_is_anchored_.begin(), node_is_anchored_.end(), 0);
  for (std::size_t f = 0; f < anchored_faces_.size(); ++f) {
    if (!face_is_free_[f]) continue;
    for (const int node : anchored_faces_[f]) node_is_anchored_[anchored_slot_[node]] = 1;
  }
}

bool AxisymmetricNematicTerm::is_anchored(int node) const {
  const int slot = anchored_slot_[node];
  return slot >= 0 && node_is_anchored_[slot] != 0;
}

void AxisymmetricNematicTerm::set_director(std::vector<Vec<2>> h) {
  check_nodal(h.size(), "director");
  h_ = std::move(h);
  enforce_axis(h_);
  laplacian_cached_ = false;
}

// ---- stress and forces (Eq. 25) ----

void AxisymmetricNematicTerm::nematic_forces(std::span<const Vec<2>> x, std::span<const Vec<2>> h,
                                             std::span<const Vec<2>> s, std::span<Vec<2>> f) const {
  check_nodal(x.size(), "positions");
  check_nodal(h.size(), "director");
  check_nodal(s.size(), "molecular field");
  check_nodal(f.size(), "forces");
  std::fill(f.begin(), f.end(), Vec<2>::Zero());
  for (int e = 0; e < element_count(); ++e) {
    const auto& nodes = elements_[e];
    const Q1<2>::NodalVectors corners = gather(x, nodes);
    const Q1<2>::NodalVectors corners_h = gather(h, nodes);
    const Q1<2>::NodalVectors corners_s = gather(s, nodes);
    Q1<2>::NodalVectors element_forces = Q1<2>::NodalVectors::Zero();
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
      const RevolvedGaussPoint p = revolved_gauss_point(corners, q);
      if (!usable(p)) continue;
      const AxisymmetricTensor sigma =
          axisymmetric_nematic_stress(corners_h * p.shape, corners_s * p.shape, constants_);
      // sigma : grad(N_a e_i): the meridional block (full, asymmetric) against grad N_a, the hoop
      // stress against grad(N_a e_r)_thth = N_a / r.
      Q1<2>::NodalVectors pairing = sigma.topLeftCorner<2, 2>() * p.gradients;
      pairing.row(0) += (sigma(2, 2) / p.radius) * p.shape.transpose();
      element_forces -= p.weighted_volume * pairing;
    }
    for (int a = 0; a < kCorners; ++a) f[nodes[a]] += element_forces.col(a);
  }
}

void AxisymmetricNematicTerm::add_forces(const SystemState<2>& state, BodyForces<2>& forces) {
  const std::vector<Vec<2>>& x = state.bodies[body_].x;
  laplacian_at(x, h_);
  molecular_field_from_buffers();
  nematic_forces(x, h_, molecular_, forces_);
  laplacian_cached_ = true;  // operators, K h and M at (x^n, h^n): what the next advance() needs
  std::vector<Vec<2>>& total = forces[body_];
  if (total.size() != x.size()) require(false, "forces are not sized like the body");  // no string per step
  for (std::size_t n = 0; n < total.size(); ++n) total[n] += forces_[n];
  if (has_previous_) {
    double work = 0.0;  // in node order
    for (std::size_t n = 0; n < x.size(); ++n) work += (previous_forces_[n] + forces_[n]).dot(x[n] - previous_positions_[n]);
    work_ += 0.5 * work;
  }
  previous_forces_ = forces_;
  previous_positions_ = x;
  has_previous_ = true;
}

TermEnergy AxisymmetricNematicTerm::energy(const SystemState<2>&) const { return TermEnergy{0.0, 0.0, work_}; }

// ---- the director update (Eq. 26) ----

int AxisymmetricNematicTerm::substep_count(double dt) const {
  if (max_substeps_ <= 1 || !std::isfinite(diffusion_limit_) || diffusion_limit_ <= 0.0) return 1;
  return std::max(1, static_cast<int>(std::ceil(dt / (kSubstepFraction * diffusion_limit_))));
}

void AxisymmetricNematicTerm::advance(const SystemState<2>& state, double dt) {
  const BodyState<2>& body = state.bodies[body_];
  check_nodal(body.x.size(), "positions");
  check_nodal(body.v.size(), "velocities");
  const int nodes = static_cast<int>(h_.size());
  // lap(h^n) at x^n: add_forces of the previous step left it; otherwise it is recomputed at the
  // positions add_forces saw last (the same arithmetic: the same bits), or at x^(n+1) - dt v^(n+1/2).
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
  update_free_faces(state);  // the held set of x^(n+1), decided before the update
  if (implicit_diffusion_) {
    advance_implicit_diffusion(state, dt);
    laplacian_cached_ = false;
    return;
  }
  // Substeps: the element operators of x^n (operators_) for all of them.
  const int substeps = substep_count(dt);
  const double sub_dt = dt / substeps;
  last_substeps_ = substeps;
  for (int k = 0; k < substeps; ++k) {
    if (k > 0) apply_stiffness(h_);
    for (int n = 0; n < nodes; ++n) {
      if (is_anchored(n)) {
        next_h_[n] = h_[n];  // reset to the surface normal below
        continue;
      }
      Vec<2> laplacian = mass_[n] > 0.0 ? Vec<2>(-stiffness_h_[n] / mass_[n]) : Vec<2>::Zero();
      if (on_axis_[n]) laplacian[0] = 0.0;
      const Eigen::Matrix2d& l = nodal_velocity_gradient_[n];
      if (k == 0) nodal_rotation_[n] = cayley_rotation<2>(0.5 * (l - l.transpose()), sub_dt);
      const Vec<2> predicted =
          h_[n] + sub_dt * axisymmetric_director_rate_without_spin(h_[n], laplacian, l, nodal_hoop_rate_[n], constants_);
      next_h_[n] = nodal_rotation_[n] * predicted;
    }
    std::swap(h_, next_h_);
    apply_anchoring(body.x, h_);
    enforce_axis(h_);
  }
  laplacian_cached_ = false;
}

void AxisymmetricNematicTerm::diffusion_operator(std::span<const Vec<2>> y, double weight,
                                                 std::vector<Vec<2>>& product) {
  apply_stiffness(y);
  for (std::size_t n = 0; n < h_.size(); ++n) {
    product[n] = free_components_[n].cwiseProduct(mass_[n] * y[n] + weight * stiffness_h_[n]);
  }
}

void AxisymmetricNematicTerm::advance_implicit_diffusion(const SystemState<2>& state, double dt) {
  const std::vector<Vec<2>>& x = state.bodies[body_].x;
  const int nodes = static_cast<int>(h_.size());
  last_substeps_ = 1;
  const double weight = dt * constants_.gamma;  // m^2
  // The unknowns: every component of a free node but the axis nodes' h_r; the Jacobi diagonal
  // M_a + dt gamma K_aa per component (operators_ of x^n).
  for (int n = 0; n < nodes; ++n) {
    free_components_[n] = is_anchored(n) ? Vec<2>::Zero() : Vec<2>(on_axis_[n] ? 0.0 : 1.0, 1.0);
    diffusion_diagonal_[n] = Vec<2>::Constant(mass_[n]);
  }
  for (int e = 0; e < element_count(); ++e) {
    const ElementOperator& op = operators_[e];
    for (int a = 0; a < kCorners; ++a) {
      diffusion_diagonal_[elements_[e][a]] += weight * Vec<2>(op.gradient(a, a) + op.hoop(a, a), op.gradient(a, a));
    }
  }
  // h* = R (h^n + dt r_0) (the start of the iterations) and the Dirichlet values. The rotation
  // comes before the solve, so the diffusion damps its short-wavelength part as it damps the rest:
  // applied after it, R's node-to-node differences reach s = eta K h / M undamped, a force that
  // answers v^(n+1/2) with a stiffness growing like dt (the header comment's "Implicit diffusion").
  for (int n = 0; n < nodes; ++n) {
    if (is_anchored(n)) {
      diffusion_rhs_[n].setZero();  // a Dirichlet row (the held set may have changed since the last step)
      continue;
    }
    const Eigen::Matrix2d& l = nodal_velocity_gradient_[n];
    nodal_rotation_[n] = cayley_rotation<2>(0.5 * (l - l.transpose()), dt);
    const Vec<2> predicted =
        h_[n] + dt * axisymmetric_director_rate_without_spin(h_[n], Vec<2>::Zero(), l, nodal_hoop_rate_[n], constants_);
    next_h_[n] = nodal_rotation_[n] * predicted;
    diffusion_rhs_[n] = free_components_[n].cwiseProduct(mass_[n] * next_h_[n]);
  }
  apply_anchoring(x, next_h_);
  enforce_axis(next_h_);
  const auto dot = [&](const std::vector<Vec<2>>& a, const std::vector<Vec<2>>& b) {
    double sum = 0.0;
    for (int n = 0; n < nodes; ++n) sum += a[n].dot(b[n]);
    return sum;
  };
  const auto precondition = [&](const Vec<2>& residual, int n) -> Vec<2> {
    return residual.cwiseQuotient(diffusion_diagonal_[n]);
  };
  double rhs_squared = 0.0;
  for (int n = 0; n < nodes; ++n) rhs_squared += diffusion_rhs_[n].squaredNorm();
  const double stop_squared = kDiffusionTolerance * kDiffusionTolerance * rhs_squared;
  const ConjugateGradientOutcome outcome = solve_conjugate_gradients(
      ConjugateGradientSteps{
          [&] {
            diffusion_operator(next_h_, weight, diffusion_product_);
            for (int n = 0; n < nodes; ++n) {
              diffusion_residual_[n] = diffusion_rhs_[n] - diffusion_product_[n];  // 0 at the Dirichlet components
              diffusion_direction_[n] = precondition(diffusion_residual_[n], n);
            }
            return ConjugateGradientNorms{dot(diffusion_residual_, diffusion_direction_),
                                          dot(diffusion_residual_, diffusion_residual_)};
          },
          [&] {
            diffusion_operator(diffusion_direction_, weight, diffusion_product_);
            return dot(diffusion_direction_, diffusion_product_);
          },
          [&](double alpha) {
            ConjugateGradientNorms norms;
            for (int n = 0; n < nodes; ++n) {
              next_h_[n] += alpha * diffusion_direction_[n];
              diffusion_residual_[n] -= alpha * diffusion_product_[n];
              norms.residual_dot_preconditioned += diffusion_residual_[n].dot(precondition(diffusion_residual_[n], n));
              norms.stopping_measure += diffusion_residual_[n].squaredNorm();
            }
            return norms;
          },
          [&](double beta) {
            for (int n = 0; n < nodes; ++n) {
              diffusion_direction_[n] = precondition(diffusion_residual_[n], n) + beta * diffusion_direction_[n];
            }
          }},
      stop_squared, kDiffusionMaxIterations);
  if (!outcome.converged) {
    throw SimulationFailure("the axisymmetric director diffusion's conjugate gradients did not converge in " +
                                std::to_string(outcome.iterations) + " iterations",
                            state.step, state.time);
  }
  last_diffusion_iterations_ = outcome.iterations;
  diffusion_iterations_total_ += outcome.iterations;
  ++diffusion_solves_;
  std::swap(h_, next_h_);  // h^(n+1) = y: rotated already, the held nodes on the normals
  enforce_axis(h_);
}

void AxisymmetricNematicTerm::set_implicit_diffusion(bool implicit) {
  require(!implicit || max_substeps_ == 1, "implicit diffusion excludes substeps (max_substeps 1)");
  implicit_diffusion_ = implicit;
  if (!implicit) return;
  const std::size_t nodes = h_.size();
  for (auto* buffer : {&diffusion_rhs_, &diffusion_residual_, &diffusion_direction_, &diffusion_product_,
                       &diffusion_diagonal_, &free_components_}) {
    buffer->assign(nodes, Vec<2>::Zero());
  }
}

void AxisymmetricNematicTerm::set_max_substeps(int max_substeps) {
  require(max_substeps >= 1, "max_substeps must be at least 1");
  require(max_substeps == 1 || !implicit_diffusion_, "substeps exclude the implicit diffusion");
  max_substeps_ = max_substeps;
}

// ---- step limits ----

double AxisymmetricNematicTerm::element_diffusion_eigenvalue_bound(std::span<const Vec<2>> x, int element) const {
  const Q1<2>::NodalVectors corners = gather(x, elements_[element]);
  ElementMatrix gradient = ElementMatrix::Zero(), hoop = ElementMatrix::Zero();
  Eigen::Vector4d masses = Eigen::Vector4d::Zero();
  for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
    const RevolvedGaussPoint p = revolved_gauss_point(corners, q);
    if (!usable(p)) return std::numeric_limits<double>::infinity();  // degenerate: no finite step
    gradient.noalias() += p.weighted_volume * (p.gradients.transpose() * p.gradients);
    hoop.noalias() += (p.weighted_volume / (p.radius * p.radius)) * (p.shape * p.shape.transpose());
    masses += p.weighted_volume * p.shape;
  }
  const Eigen::Vector4d scale = masses.cwiseSqrt().cwiseInverse();
  const ElementMatrix axial = scale.asDiagonal() * gradient * scale.asDiagonal();
  ElementMatrix radial = scale.asDiagonal() * (gradient + hoop) * scale.asDiagonal();
  // h_r of an axis corner is no unknown: the principal submatrix of the others (a zeroed row and
  // column adds the eigenvalue 0, which is never the largest of a semidefinite matrix).
  for (int a = 0; a < kCorners; ++a) {
    if (!on_axis_[elements_[element][a]]) continue;
    radial.row(a).setZero();
    radial.col(a).setZero();
  }
  using Solver = Eigen::SelfAdjointEigenSolver<ElementMatrix>;
  const double lambda_axial = Solver(axial, Eigen::EigenvaluesOnly).eigenvalues()[kCorners - 1];
  const double lambda_radial = Solver(radial, Eigen::EigenvaluesOnly).eigenvalues()[kCorners - 1];
  return std::max(lambda_axial, lambda_radial);
}

std::vector<StepLimit> AxisymmetricNematicTerm::step_limits(const SystemState<2>& state) const {
  const std::vector<Vec<2>>& x = state.bodies[body_].x;
  check_nodal(x.size(), "positions");
  return director_step_limits<2>(
      h_, constants_, body_, element_count(), implicit_diffusion_, max_substeps_, kSubstepFraction,
      "min_e 2 / (gamma lambda_e), lambda_e = max(lambda_max(M_e^-1 K_e^grad), lambda_max(M_e^-1 (K_e^grad + "
      "K_e^hoop)) off the axis corners), the revolved element's Laplacian with its hoop block and lumped mass",
      [&](int e) { return element_diffusion_eigenvalue_bound(x, e); }, diffusion_limit_);
}

// ---- output fields (Eq. 43-46) ----

std::vector<double> AxisymmetricNematicTerm::element_dipoles(std::span<const Vec<2>> x, std::span<const Vec<2>> h,
                                                             std::span<const Vec<2>> s,
                                                             std::vector<AxisymmetricTensor>* stresses) const {
  std::vector<double> dipoles(elements_.size(), 0.0);
  if (stresses) stresses->assign(elements_.size(), AxisymmetricTensor::Zero());
  for (int e = 0; e < element_count(); ++e) {
    const auto& nodes = elements_[e];
    const Q1<2>::NodalVectors corners = gather(x, nodes);
    const Q1<2>::NodalVectors corners_h = gather(h, nodes);
    const Q1<2>::NodalVectors corners_s = gather(s, nodes);
    AxisymmetricTensor integral = AxisymmetricTensor::Zero();
    double volume = 0.0;
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
      const RevolvedGaussPoint p = revolved_gauss_point(corners, q);
      if (!usable(p)) continue;
      integral += p.weighted_volume * axisymmetric_nematic_stress(corners_h * p.shape, corners_s * p.shape, constants_);
      volume += p.weighted_volume;
    }
    if (!(volume > 0.0)) continue;
    const AxisymmetricTensor mean = integral / volume;
    dipoles[e] = azimuthal_dipole_moment(mean);
    if (stresses) (*stresses)[e] = mean;
  }
  return dipoles;
}

Eigen::Matrix2d AxisymmetricNematicTerm::element_rotation(std::span<const Vec<2>> x, int element) const {
  const Q1<2>::NodalGradients centre = Q1<2>::reference_gradients(Vec<2>::Zero());
  const Eigen::Matrix2d reference_jacobian = Q1<2>::jacobian(gather(reference_nodes_, elements_[element]), centre);
  const Eigen::Matrix2d current_jacobian = Q1<2>::jacobian(gather(x, elements_[element]), centre);
  return proper_rotation(current_jacobian * reference_jacobian.inverse());
}

std::vector<AxisymmetricTensor> AxisymmetricNematicTerm::element_stresses(const SystemState<2>& state) {
  const std::vector<Vec<2>>& x = state.bodies[body_].x;
  laplacian_at(x, h_);
  molecular_field_from_buffers();
  std::vector<AxisymmetricTensor> stresses;
  element_dipoles(x, h_, molecular_, &stresses);
  return stresses;
}

NematicElementFields<2> AxisymmetricNematicTerm::element_fields(const SystemState<2>& state, NematicAxis axis) {
  const std::vector<Vec<2>>& x = state.bodies[body_].x;
  laplacian_at(x, h_);
  molecular_field_from_buffers();
  std::vector<AxisymmetricTensor> stresses;
  const std::vector<double> dipoles = element_dipoles(x, h_, molecular_, &stresses);
  NematicElementFields<2> fields;
  const std::size_t count = elements_.size();
  fields.stress.resize(count);
  fields.dipole.resize(count);
  fields.polarization.resize(count);
  fields.orientation_order.resize(count);
  for (int e = 0; e < element_count(); ++e) {
    fields.stress[e] = stresses[e].topLeftCorner<2, 2>();  // sigma_thth = 0 (header comment)
    fields.dipole[e] << dipoles[e];
    // p = m - R m0: R turns about e_theta, which leaves the azimuthal m0 as it is.
    const double polarization = dipoles[e] - initial_dipole_[e];
    fields.polarization[e] << polarization;
    Vec<2> n = element_rotation(x, e) * initial_axis_[e];
    if (axis == NematicAxis::current) n = gather(h_, elements_[e]).rowwise().mean();
    fields.orientation_order[e] = axisymmetric_orientation_order(polarization, n);
  }
  return fields;
}

NematicNodalFields<2> AxisymmetricNematicTerm::nodal_fields(const SystemState<2>& state) {
  laplacian_at(state.bodies[body_].x, h_);
  molecular_field_from_buffers();
  return NematicNodalFields<2>{h_, molecular_};
}

// ---- checkpoint ----

TermStateArrays AxisymmetricNematicTerm::internal_state() const {
  return {{"director", flatten_vectors<2>(h_)},
          {"initial_dipole", initial_dipole_},
          {"work", {work_}},
          {"previous_forces", flatten_vectors<2>(previous_forces_)},
          {"previous_positions", flatten_vectors<2>(previous_positions_)},
          {"has_previous", {has_previous_ ? 1.0 : 0.0}},
          {"diffusion_limit", {diffusion_limit_}}};
}

void AxisymmetricNematicTerm::restore_internal_state(const TermStateArrays& arrays) {
  const auto find = [&](const char* name, std::size_t size) -> const std::vector<double>& {
    const std::vector<double>* values = find_state_array(arrays, name);
    require(values != nullptr, std::string("checkpoint lacks the array ") + name);
    require(values->size() == size, std::string("checkpoint array ") + name + " has " +
                                        std::to_string(values->size()) + " values, expected " + std::to_string(size));
    return *values;
  };
  const std::size_t vectors = h_.size() * 2;
  // Every array checked before any is applied: a bad checkpoint leaves the term as it was.
  const std::vector<double>& director = find("director", vectors);
  const std::vector<double>& dipoles = find("initial_dipole", initial_dipole_.size());
  const std::vector<double>& work = find("work", 1);
  const std::vector<double>& previous_forces = find("previous_forces", vectors);
  const std::vector<double>& previous_positions = find("previous_positions", vectors);
  const std::vector<double>& has_previous = find("has_previous", 1);
  const std::vector<double>& limit = find("diffusion_limit", 1);
  h_ = unflatten_vectors<2>(director);
  initial_dipole_ = dipoles;
  work_ = work[0];
  previous_forces_ = unflatten_vectors<2>(previous_forces);
  previous_positions_ = unflatten_vectors<2>(previous_positions);
  has_previous_ = has_previous[0] != 0.0;
  diffusion_limit_ = limit[0];
  laplacian_cached_ = false;
}

// ---- the ALE rezone's remap ----

void remap_director_after_rezone(AxisymmetricNematicTerm& nematic, const Mesh<2>& mesh, std::span<const Vec<2>> x_old,
                                 std::span<const Vec<2>> x_new) {
  const std::vector<Vec<2>>& h = nematic.director();
  require(x_old.size() == h.size() && x_new.size() == h.size(), "remap: x_old and x_new need one entry per node");
  const Q1<2>::NodalGradients centre = Q1<2>::reference_gradients(Vec<2>::Zero());
  std::vector<Eigen::Matrix2d> gradient_sum(h.size(), Eigen::Matrix2d::Zero());
  std::vector<double> volume_sum(h.size(), 0.0);
  for (const auto& element : mesh.elements) {
    const Q1<2>::NodalVectors corners_x = gather(x_old, element);
    const Eigen::Matrix2d jacobian = Q1<2>::jacobian(corners_x, centre);
    const double volume = 2.0 * std::numbers::pi * corners_x.row(0).mean() * jacobian.determinant();
    if (!(volume > 0.0)) continue;  // inverted: no gradient; the integrator reports it
    const Eigen::Matrix2d grad_h = gather(h, element) * (jacobian.inverse().transpose() * centre).transpose();
    for (int a = 0; a < kCorners; ++a) {
      gradient_sum[element[a]] += volume * grad_h;
      volume_sum[element[a]] += volume;
    }
  }
  std::vector<Vec<2>> remapped = h;
  for (std::size_t n = 0; n < h.size(); ++n) {
    const Vec<2> move = x_new[n] - x_old[n];
    if (move.isZero(0.0) || volume_sum[n] <= 0.0) continue;
    remapped[n] += (gradient_sum[n] / volume_sum[n]) * move;
  }
  nematic.set_director(std::move(remapped));
}

void AxisymmetricNematicTerm::remap_after_rezone(const Mesh<2>& mesh, std::span<const Vec<2>> x_old,
                                                 std::span<const Vec<2>> x_new) {
  remap_director_after_rezone(*this, mesh, x_old, x_new);
}

}  // namespace cellspread
