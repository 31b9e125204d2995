#include "cell/axisymmetric_fluid_term.hpp"

#include "interfaces/axisymmetric_surface.hpp"
#include "mesh/quality.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cellspread {

RevolvedQuadVolume revolved_quad_volume(const Q1<2>::NodalVectors& corners) {
  Q1<2>::NodalVectors p = corners;
  p.row(1).array() -= corners(1, 0);
  RevolvedQuadVolume quad{0.0, Q1<2>::NodalVectors::Zero()};
  for (int a = 0; a < 4; ++a) {
    const int b = (a + 1) % 4;
    quad.volume += revolved_edge_volume(p.col(a), p.col(b));
    // d/dx of the edge's (r_a + r_b) (r_a z_b - r_b z_a), times pi / 3 below.
    const double radii = p(0, a) + p(0, b);
    const double cross = p(0, a) * p(1, b) - p(0, b) * p(1, a);
    quad.gradient(0, a) += cross + radii * p(1, b);
    quad.gradient(1, a) -= radii * p(0, b);
    quad.gradient(0, b) += cross - radii * p(1, a);
    quad.gradient(1, b) += radii * p(0, a);
  }
  quad.gradient *= std::numbers::pi / 3.0;
  return quad;
}

namespace {

constexpr const char* kWho = "AxisymmetricCellFluidTerm";

/// One Gauss point of the 2 x 2 rule on the element whose corners are `corners` (current or
/// reference): the shape values, the gradients dN_a/dr, dN_a/dz (columns), the radius r of the
/// point, det(dx/dxi) and the revolved weight 2 pi r det(dx/dxi) w.
struct GaussPoint {
  Q1<2>::NodalValues shape;
  Q1<2>::NodalGradients gradients;
  double radius;           ///< m
  double jacobian;         ///< m^2
  double weighted_volume;  ///< m^3
};

/// The 2 x 2 rule's shape values and parent gradients, the same for every element: built once.
struct ParentPoint {
  Q1<2>::NodalValues shape;
  Q1<2>::NodalGradients gradients;
};

const ParentPoint& parent_point(int q) {
  static const std::array<ParentPoint, Q1<2>::gauss_point_count> points = [] {
    std::array<ParentPoint, Q1<2>::gauss_point_count> table;
    for (int p = 0; p < Q1<2>::gauss_point_count; ++p) {
      const Q1<2>::Point xi = Q1<2>::gauss_point(p);
      table[p] = {Q1<2>::shape_functions(xi), Q1<2>::reference_gradients(xi)};
    }
    return table;
  }();
  return points[q];
}

/// (x_(a+1) - x_a) x (x_(a+3) - x_a) at corner a of a counter-clockwise quad, m^2 (4 det(dx/dxi)).
double corner_jacobian(const Q1<2>::NodalVectors& corners, int a) {
  const Eigen::Vector2d next = corners.col((a + 1) % 4) - corners.col(a);
  const Eigen::Vector2d previous = corners.col((a + 3) % 4) - corners.col(a);
  return next[0] * previous[1] - next[1] * previous[0];
}

GaussPoint gauss_point(const Q1<2>::NodalVectors& corners, int q) {
  const ParentPoint& parent = parent_point(q);
  const Q1<2>::NodalGradients& reference_gradients = parent.gradients;
  const Q1<2>::Tensor jacobian = Q1<2>::jacobian(corners, reference_gradients);
  GaussPoint point;
  point.shape = parent.shape;
  point.radius = corners.row(0).dot(point.shape.transpose());
  point.jacobian = jacobian(0, 0) * jacobian(1, 1) - jacobian(0, 1) * jacobian(1, 0);
  point.weighted_volume = 2.0 * std::numbers::pi * point.radius * point.jacobian * Q1<2>::gauss_weight;
  point.gradients.setZero();
  if (point.jacobian != 0.0) {
    Q1<2>::Tensor inverse_transpose;  // J^-T by the adjugate
    inverse_transpose << jacobian(1, 1), -jacobian(1, 0), -jacobian(0, 1), jacobian(0, 0);
    point.gradients = (inverse_transpose / point.jacobian) * reference_gradients;
  }
  return point;
}

/// The map B from the element's nodal velocities (v_0r, v_0z, ..., v_3z) to the rate of
/// deformation at the point as (d_rr, d_zz, d_rz, d_thth), 1/m (Eq. 27 with the hoop rate v_r / r).
using RateOperator = Eigen::Matrix<double, 4, 8>;

RateOperator rate_operator(const GaussPoint& point) {
  RateOperator rate = RateOperator::Zero();
  for (int a = 0; a < 4; ++a) {
    const double along_r = point.gradients(0, a), along_z = point.gradients(1, a);
    rate(0, 2 * a) = along_r;
    rate(1, 2 * a + 1) = along_z;
    rate(2, 2 * a) = 0.5 * along_z;
    rate(2, 2 * a + 1) = 0.5 * along_r;
    rate(3, 2 * a) = point.shape[a] / point.radius;
  }
  return rate;
}

/// W with d . W d = 2 mu d:d for d as (d_rr, d_zz, d_rz, d_thth) (the shear counted twice), Pa s.
Eigen::Vector4d dissipation_weights(double viscosity) {
  return 2.0 * viscosity * Eigen::Vector4d(1.0, 1.0, 2.0, 1.0);
}

/// The smallest of the values offered and its element; NaN beats every number.
struct WorstElement {
  double value = std::numeric_limits<double>::infinity();
  int element = -1;
  void offer(double candidate, int candidate_element) {
    if (std::isnan(value)) return;
    if (std::isnan(candidate) || candidate < value) {
      value = candidate;
      element = candidate_element;
    }
  }
};

}  // namespace

AxisymmetricCellFluidTerm::AxisymmetricCellFluidTerm(int body, const Mesh<2>& reference, const CellFluid& fluid,
                                                     double density)
    : body_(body),
      fluid_(fluid),
      density_(density),
      elements_(reference.elements),
      node_count_(reference.node_count()) {
  if (body < 0) throw std::invalid_argument(std::string(kWho) + ": body must be >= 0");
  if (!(fluid.bulk_modulus >= 0.0) || !(fluid.viscosity >= 0.0) || !std::isfinite(fluid.bulk_modulus) ||
      !std::isfinite(fluid.viscosity)) {
    throw std::invalid_argument(std::string(kWho) + ": kappa and mu must be finite and >= 0");
  }
  if (!(density > 0.0) || !std::isfinite(density)) {
    throw std::invalid_argument(std::string(kWho) + ": density must be finite and > 0");
  }
  if (elements_.empty()) throw std::invalid_argument(std::string(kWho) + ": the reference mesh has no elements");
  for (const Vec<2>& node : reference.nodes) {
    if (!(node[0] >= 0.0)) throw std::invalid_argument(std::string(kWho) + ": a node at r < 0 (the axis is r = 0)");
  }
  reference_.resize(elements_.size());
  for (int e = 0; e < element_count(); ++e) {
    for (const int node : elements_[e]) {
      if (node < 0 || node >= node_count_) {
        throw std::invalid_argument(std::string(kWho) + ": element " + std::to_string(e) + " refers to node " +
                                    std::to_string(node) + ", outside the mesh");
      }
    }
    set_reference(e, corners_of(reference.nodes, e), 1.0);
  }
  current_mesh_.elements = elements_;
  current_mesh_.nodes = reference.nodes;
}

void AxisymmetricCellFluidTerm::set_reference(int e, const Q1<2>::NodalVectors& corners, double jacobian) {
  ReferenceElement& element = reference_[e];
  element.volume = revolved_quad_volume(corners).volume / jacobian;
  element.corner_masses.setZero();
  for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
    const GaussPoint point = gauss_point(corners, q);
    // Counter-clockwise in (r, z) is det(dX/dxi) > 0; R > 0 at every point unless the quad
    // lies on the axis.
    if (!(point.jacobian > 0.0) || !(point.radius > 0.0)) {
      throw std::invalid_argument(std::string(kWho) + ": reference element " + std::to_string(e) +
                                  " is clockwise in (r, z), degenerate, or on the axis");
    }
    element.point_jacobians[q] = point.jacobian / jacobian;
    element.point_radii[q] = point.radius;
    element.corner_masses += (density_ / jacobian) * point.weighted_volume * point.shape;
  }
  for (int a = 0; a < Q1<2>::node_count; ++a) element.corner_jacobians[a] = corner_jacobian(corners, a) / jacobian;
}

void AxisymmetricCellFluidTerm::rezone(std::span<const Vec<2>> x_old, std::span<const Vec<2>> x_new) {
  if (x_old.size() != static_cast<std::size_t>(node_count_) || x_new.size() != x_old.size()) {
    throw std::invalid_argument(std::string(kWho) + "::rezone: one position per node needed");
  }
  for (int e = 0; e < element_count(); ++e) set_reference(e, corners_of(x_new, e), mean_jacobian(x_old, e));
  operators_ready_ = false;
}

void AxisymmetricCellFluidTerm::lumped_masses_into(std::span<double> masses) const {
  if (masses.size() != static_cast<std::size_t>(node_count_)) {
    throw std::invalid_argument(std::string(kWho) + "::lumped_masses_into: one mass per node needed");
  }
  const std::vector<double> lumped = lumped_masses();
  std::copy(lumped.begin(), lumped.end(), masses.begin());
}

TermStateArrays AxisymmetricCellFluidTerm::internal_state() const {
  std::vector<double> flat;
  flat.reserve(reference_.size() * 17);
  for (const ReferenceElement& element : reference_) {
    flat.push_back(element.volume);
    flat.insert(flat.end(), element.point_jacobians.begin(), element.point_jacobians.end());
    flat.insert(flat.end(), element.point_radii.begin(), element.point_radii.end());
    for (int a = 0; a < Q1<2>::node_count; ++a) flat.push_back(element.corner_masses[a]);
    flat.insert(flat.end(), element.corner_jacobians.begin(), element.corner_jacobians.end());
  }
  return {{"axisymmetric_fluid_reference", std::move(flat)}};
}

void AxisymmetricCellFluidTerm::restore_internal_state(const TermStateArrays& arrays) {
  const std::vector<double>* flat = find_state_array(arrays, "axisymmetric_fluid_reference");
  if (!flat || flat->size() != reference_.size() * 17) {
    throw std::invalid_argument(std::string(kWho) + ": no axisymmetric_fluid_reference state of 17 values per element");
  }
  for (std::size_t e = 0; e < reference_.size(); ++e) {
    const double* values = flat->data() + 17 * e;
    ReferenceElement& element = reference_[e];
    element.volume = values[0];
    std::copy(values + 1, values + 5, element.point_jacobians.begin());
    std::copy(values + 5, values + 9, element.point_radii.begin());
    for (int a = 0; a < Q1<2>::node_count; ++a) element.corner_masses[a] = values[9 + a];
    std::copy(values + 13, values + 17, element.corner_jacobians.begin());
  }
  operators_ready_ = false;
}

Q1<2>::NodalVectors AxisymmetricCellFluidTerm::corners_of(std::span<const Vec<2>> nodal, int element) const {
  Q1<2>::NodalVectors corners;
  for (int a = 0; a < Q1<2>::node_count; ++a) corners.col(a) = nodal[elements_[element][a]];
  return corners;
}

const BodyState<2>& AxisymmetricCellFluidTerm::checked_body(const SystemState<2>& state) const {
  if (static_cast<std::size_t>(body_) >= state.bodies.size()) {
    throw std::invalid_argument(std::string(kWho) + ": the state has no body " + std::to_string(body_));
  }
  const BodyState<2>& body = state.bodies[body_];
  const auto nodes = static_cast<std::size_t>(node_count_);
  if (body.x.size() != nodes || body.v.size() != nodes) {
    throw std::invalid_argument(std::string(kWho) + ": x or v has " + std::to_string(body.x.size()) + " or " +
                                std::to_string(body.v.size()) + " entries, expected one per node (" +
                                std::to_string(nodes) + ")");
  }
  return body;
}

double AxisymmetricCellFluidTerm::mean_jacobian(std::span<const Vec<2>> x, int element) const {
  if (x.size() != static_cast<std::size_t>(node_count_) || element < 0 || element >= element_count()) {
    throw std::invalid_argument(std::string(kWho) + "::mean_jacobian: x or element out of range");
  }
  return revolved_quad_volume(corners_of(x, element)).volume / reference_[element].volume;
}

AxisymmetricCellFluidTerm::ElementMatrix AxisymmetricCellFluidTerm::element_viscosity(
    const Q1<2>::NodalVectors& corners) const {
  const Eigen::Vector4d weights = dissipation_weights(fluid_.viscosity);
  ElementMatrix viscosity = ElementMatrix::Zero();
  for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
    const GaussPoint point = gauss_point(corners, q);
    if (!(point.jacobian > 0.0) || !(point.radius > 0.0)) continue;  // inverted: refused by the check
    // B^T W B written out (B = rate_operator, W = weights): with g_a = grad N_a and c_a = N_a / r,
    //   C_(ar,br) = W_rr g_ar g_br + W_rz/4 g_az g_bz + W_thth c_a c_b,
    //   C_(az,bz) = W_zz g_az g_bz + W_rz/4 g_ar g_br,   C_(ar,bz) = W_rz/4 g_az g_br,
    // a tenth of the flops of the dense 8 x 4 x 8 product (which Eigen sends to its GEMM).
    const double w = point.weighted_volume;
    const double quarter_shear = 0.25 * weights[2];
    for (int a = 0; a < 4; ++a) {
      const double ar = point.gradients(0, a), az = point.gradients(1, a), ca = point.shape[a] / point.radius;
      for (int b = 0; b < 4; ++b) {
        const double br = point.gradients(0, b), bz = point.gradients(1, b), cb = point.shape[b] / point.radius;
        viscosity(2 * a, 2 * b) += w * (weights[0] * ar * br + quarter_shear * az * bz + weights[3] * ca * cb);
        viscosity(2 * a + 1, 2 * b + 1) += w * (weights[1] * az * bz + quarter_shear * ar * br);
        viscosity(2 * a, 2 * b + 1) += w * (quarter_shear * az * br);
        viscosity(2 * a + 1, 2 * b) += w * (quarter_shear * ar * bz);
      }
    }
  }
  return viscosity;
}

TermEvaluation AxisymmetricCellFluidTerm::evaluate(const BodyState<2>& body, std::vector<Vec<2>>* forces,
                                                   bool with_viscosity) const {
  const Eigen::Vector4d weights = dissipation_weights(fluid_.viscosity);
  // The stress as the virtual power pairs it with B v: the shear rate counted twice, 2 mu on each.
  const Eigen::Vector4d pairing(1.0, 1.0, 2.0, 1.0);
  TermEvaluation evaluation;
  WorstElement worst_point, worst_mean;
  for (int e = 0; e < element_count(); ++e) {
    const ReferenceElement& reference = reference_[e];
    const Q1<2>::NodalVectors corners = corners_of(body.x, e);
    const RevolvedQuadVolume quad = revolved_quad_volume(corners);
    const double mean_jacobian = quad.volume / reference.volume;
    worst_mean.offer(mean_jacobian, e);
    Q1<2>::NodalVectors element_forces = Q1<2>::NodalVectors::Zero();
    // An element with J_bar <= 0 has no energy and no volumetric force (ln J_bar): the step is
    // refused by the inversion check.
    if (mean_jacobian > 0.0) {
      evaluation.energy.stored += reference.volume * volumetric_energy_density(fluid_.bulk_modulus, mean_jacobian);
      element_forces -= (fluid_.bulk_modulus * std::log(mean_jacobian)) * quad.gradient;
    }
    Q1<2>::NodalVectors velocities;
    for (int a = 0; a < Q1<2>::node_count; ++a) velocities.col(a) = body.v[elements_[e][a]];
    const Eigen::Map<const ElementVector> velocity(velocities.data());
    Eigen::Map<ElementVector> force(element_forces.data());
    for (int a = 0; a < Q1<2>::node_count; ++a) {  // a corner folded inside a sound element
      worst_point.offer(corner_jacobian(corners, a) / reference.corner_jacobians[a], e);
    }
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
      const GaussPoint point = gauss_point(corners, q);
      worst_point.offer(point.jacobian / reference.point_jacobians[q], e);  // folded in the meridian
      worst_point.offer(point.radius / reference.point_radii[q], e);        // the hoop stretch: crossed the axis
      if (!with_viscosity || !(point.jacobian > 0.0) || !(point.radius > 0.0)) continue;
      const RateOperator rate = rate_operator(point);
      const Eigen::Vector4d rate_of_deformation = rate * velocity;  // (d_rr, d_zz, d_rz, d_thth), 1/s
      const Eigen::Vector4d stress = 2.0 * fluid_.viscosity * rate_of_deformation;  // s = 2 mu d, Pa
      evaluation.energy.dissipation_rate +=
          point.weighted_volume * rate_of_deformation.dot(weights.cwiseProduct(rate_of_deformation));
      force.noalias() -= point.weighted_volume * rate.transpose() * pairing.cwiseProduct(stress);
    }
    if (forces != nullptr) {
      for (int a = 0; a < Q1<2>::node_count; ++a) (*forces)[elements_[e][a]] += element_forces.col(a);
    }
  }
  // std::isgreater: a NaN (a blown-up state) fails without raising FE_INVALID.
  if (!std::isgreater(worst_point.value, 0.0)) {
    evaluation.inverted = ElementFailure{body_, worst_point.element, worst_point.value};
  } else if (!std::isgreater(worst_mean.value, 0.0)) {
    evaluation.inverted = ElementFailure{body_, worst_mean.element, worst_mean.value};
  }
  return evaluation;
}

void AxisymmetricCellFluidTerm::add_forces(const SystemState<2>& state, BodyForces<2>& forces) {
  (void)add_forces_and_evaluate(state, forces);
}

TermEvaluation AxisymmetricCellFluidTerm::add_forces_and_evaluate(const SystemState<2>& state, BodyForces<2>& forces) {
  const BodyState<2>& body = checked_body(state);
  if (static_cast<std::size_t>(body_) >= forces.size() || forces[body_].size() != body.x.size()) {
    throw std::invalid_argument(std::string(kWho) + ": forces are not sized like the bodies");
  }
  // With the viscosity implicit the forces and the dissipation leave it out (the integrator's).
  return evaluate(body, &forces[body_], !implicit_viscosity_);
}

TermEnergy AxisymmetricCellFluidTerm::energy(const SystemState<2>& state) const {
  return evaluate(checked_body(state), nullptr, !implicit_viscosity_).energy;
}

std::optional<ElementFailure> AxisymmetricCellFluidTerm::inverted_element(const SystemState<2>& state) const {
  return evaluate(checked_body(state), nullptr, false).inverted;
}

std::vector<StepLimit> AxisymmetricCellFluidTerm::step_limits(const SystemState<2>& state) const {
  const BodyState<2>& body = checked_body(state);
  const bool with_fixed = !body.fixed.empty();
  if (with_fixed && body.fixed.size() != body.x.size()) {
    throw std::invalid_argument(std::string(kWho) + ": fixed has " + std::to_string(body.fixed.size()) +
                                " entries, expected one per node or none");
  }
  constexpr double infinity = std::numeric_limits<double>::infinity();
  StepLimit acoustic{"cell_acoustic", infinity, body_, -1,
                     "min_e l_e / sqrt(kappa / rho_c), l_e the meridional element's characteristic length"};
  StepLimit viscous{"cell_viscous", infinity, body_, -1,
                    "min_e 2 / max_i (sum_j |C_e,ij|) / m_e,i: Gershgorin bound of the element's M_e^-1 C_e "
                    "(2 mu d fully integrated, with the hoop rate v_r / r), its free components"};
  if (!implicit_bulk_) {
    const double sound_speed = cell_fluid_sound_speed(fluid_, density_);
    current_mesh_.nodes.assign(body.x.begin(), body.x.end());
    for (int e = 0; e < element_count(); ++e) {
      const double length = characteristic_length(current_mesh_, e);
      // An inverted element (l <= 0) sets a non-positive limit, as the plane kernel's does.
      const double dt = length > 0.0 ? (sound_speed > 0.0 ? length / sound_speed : infinity) : length;
      if (dt < acoustic.dt || acoustic.element < 0) {
        acoustic.dt = dt;
        acoustic.element = e;
      }
    }
  }
  if (!implicit_viscosity_) {
    for (int e = 0; e < element_count(); ++e) {
      const ElementMatrix viscosity = element_viscosity(corners_of(body.x, e));
      std::array<bool, 8> free{};
      for (int i = 0; i < 8; ++i) free[i] = !with_fixed || !(body.fixed[elements_[e][i / 2]] & (1u << (i % 2)));
      double largest_rate = 0.0;  // Gershgorin bound of lambda_max(M_e^-1 C_e), 1/s
      for (int i = 0; i < 8; ++i) {
        if (!free[i]) continue;
        double row = 0.0;
        for (int j = 0; j < 8; ++j) {
          if (free[j]) row += std::fabs(viscosity(i, j));
        }
        largest_rate = std::max(largest_rate, row / reference_[e].corner_masses[i / 2]);
      }
      const double dt = largest_rate > 0.0 ? 2.0 / largest_rate : infinity;
      if (dt < viscous.dt || viscous.element < 0) {
        viscous.dt = dt;
        viscous.element = e;
      }
    }
  }
  // Backward Euler in the viscosity has no limit, nor the Newmark-corrected bulk (theta >= 1/4).
  std::vector<StepLimit> kept;
  if (!implicit_bulk_) kept.push_back(acoustic);
  if (!implicit_viscosity_) kept.push_back(viscous);
  return kept;
}

std::vector<double> AxisymmetricCellFluidTerm::lumped_masses() const {
  std::vector<double> masses(static_cast<std::size_t>(node_count_), 0.0);
  for (int e = 0; e < element_count(); ++e) {
    for (int a = 0; a < Q1<2>::node_count; ++a) masses[elements_[e][a]] += reference_[e].corner_masses[a];
  }
  return masses;
}

void AxisymmetricCellFluidTerm::prepare_viscous_operator(const SystemState<2>& state, double stiffness_weight,
                                                         std::span<Vec<2>> diagonal, std::span<Vec<2>> off_diagonal) {
  const BodyState<2>& body = checked_body(state);
  const auto nodes = static_cast<std::size_t>(node_count_);
  if (diagonal.size() != nodes || (!off_diagonal.empty() && off_diagonal.size() != nodes)) {
    throw std::invalid_argument(std::string(kWho) + "::prepare_viscous_operator: diagonal or off_diagonal is not "
                                "sized one per node");
  }
  if (!(stiffness_weight >= 0.0) || !std::isfinite(stiffness_weight)) {
    throw std::invalid_argument(std::string(kWho) +
                                "::prepare_viscous_operator: stiffness_weight must be finite and >= 0");
  }
  const double bulk_weight = implicit_bulk_ ? stiffness_weight : 0.0;
  std::fill(diagonal.begin(), diagonal.end(), Vec<2>::Zero());
  std::fill(off_diagonal.begin(), off_diagonal.end(), Vec<2>::Zero());
  operators_.resize(elements_.size());
  for (int e = 0; e < element_count(); ++e) {
    const Q1<2>::NodalVectors corners = corners_of(body.x, e);
    ElementOperator& element = operators_[e];
    element.viscosity = element_viscosity(corners);
    const RevolvedQuadVolume quad = revolved_quad_volume(corners);
    element.volume_gradient = Eigen::Map<const ElementVector>(quad.gradient.data());
    // d(V kappa ln J_bar) = kappa (1 + ln J_bar) dV at fixed V0, over V (the plane kernel's
    // zeta V tr(L) B_a with B_a = b_a / V); clamped at 0 below J_bar = 1/e.
    const double mean_jacobian = quad.volume / reference_[e].volume;
    element.bulk = bulk_weight > 0.0 && mean_jacobian > 0.0
                       ? bulk_weight * fluid_.bulk_modulus * std::max(0.0, 1.0 + std::log(mean_jacobian)) / quad.volume
                       : 0.0;
    const ElementVector& b = element.volume_gradient;
    for (int a = 0; a < Q1<2>::node_count; ++a) {
      const int node = elements_[e][a];
      for (int d = 0; d < 2; ++d) {
        const int i = 2 * a + d;
        diagonal[node][d] += element.viscosity(i, i) + element.bulk * b[i] * b[i];
      }
      if (!off_diagonal.empty()) {
        off_diagonal[node][0] += element.viscosity(2 * a, 2 * a + 1) + element.bulk * b[2 * a] * b[2 * a + 1];
      }
    }
  }
  operators_ready_ = true;
}

void AxisymmetricCellFluidTerm::check_prepared(std::span<const Vec<2>> w, std::span<Vec<2>> f) const {
  if (!operators_ready_) {
    throw std::logic_error(std::string(kWho) + ": call prepare_viscous_operator first");
  }
  const auto nodes = static_cast<std::size_t>(node_count_);
  if (w.size() != nodes || f.size() != nodes) {
    throw std::invalid_argument(std::string(kWho) + ": w or f is not sized one per node");
  }
}

void AxisymmetricCellFluidTerm::viscous_forces(std::span<const Vec<2>> w, std::span<Vec<2>> f) {
  check_prepared(w, f);
  std::fill(f.begin(), f.end(), Vec<2>::Zero());
  for (int e = 0; e < element_count(); ++e) {
    const ElementOperator& element = operators_[e];
    ElementVector velocity;
    for (int a = 0; a < Q1<2>::node_count; ++a) velocity.segment<2>(2 * a) = w[elements_[e][a]];
    // lazyProduct: the 8 x 8 product inlined (Eigen sends the plain one to its GEMV).
    const ElementVector force = -(element.viscosity.lazyProduct(velocity) +
                                  (element.bulk * element.volume_gradient.dot(velocity)) * element.volume_gradient);
    for (int a = 0; a < Q1<2>::node_count; ++a) f[elements_[e][a]] += force.segment<2>(2 * a);
  }
}

void AxisymmetricCellFluidTerm::stiffness_forces(std::span<const Vec<2>> w, std::span<Vec<2>> f) {
  check_prepared(w, f);
  std::fill(f.begin(), f.end(), Vec<2>::Zero());
  for (int e = 0; e < element_count(); ++e) {
    const ElementOperator& element = operators_[e];
    if (element.bulk == 0.0) continue;
    ElementVector velocity;
    for (int a = 0; a < Q1<2>::node_count; ++a) velocity.segment<2>(2 * a) = w[elements_[e][a]];
    const ElementVector force = -(element.bulk * element.volume_gradient.dot(velocity)) * element.volume_gradient;
    for (int a = 0; a < Q1<2>::node_count; ++a) f[elements_[e][a]] += force.segment<2>(2 * a);
  }
}

}  // namespace cellspread
