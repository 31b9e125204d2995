#include "substrate/axisymmetric_elastic_term.hpp"

#include "fem/axisymmetric.hpp"
#include "fem/nodal_block.hpp"
#include "mesh/quality.hpp"
#include "substrate/substrate_laws.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace cellspread {

namespace {

Q1<2>::NodalVectors corners_of(const std::vector<Vec<2>>& x, const Mesh<2>::Element& element) {
  Q1<2>::NodalVectors corners;
  for (int a = 0; a < Q1<2>::node_count; ++a) corners.col(a) = x[element[a]];
  return corners;
}

}  // namespace

AxisymmetricSubstrateTerm::AxisymmetricSubstrateTerm(int body, const Mesh<2>& reference, const SvkMaterial& material,
                                                     double density)
    : body_(body), reference_(reference), material_(material), density_(density) {
  if (!(density > 0.0) || !std::isfinite(density)) {
    throw std::invalid_argument("AxisymmetricSubstrateTerm: density must be finite and > 0");
  }
  for (const Vec<2>& node : reference_.nodes) {
    if (!(node[0] >= 0.0)) throw std::invalid_argument("AxisymmetricSubstrateTerm: a node at r < 0 (the axis is r = 0)");
  }
  (void)substrate_law_names().at(material_.law);  // std::out_of_range for a law the table lacks
  points_.resize(reference_.elements.size());
  for (int e = 0; e < reference_.element_count(); ++e) {
    const Q1<2>::NodalVectors corners = corners_of(reference_.nodes, reference_.elements[e]);
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) points_[e][q] = axisymmetric_gauss_point(corners, q);
  }
}

double AxisymmetricSubstrateTerm::element(const std::vector<Vec<2>>& x, int e, BodyForces<2>* forces,
                                          double& smallest_jacobian) const {
  const Mesh<2>::Element& nodes = reference_.elements[e];
  const Q1<2>::NodalVectors current = corners_of(x, nodes);
  Q1<2>::NodalVectors element_forces;
  const double energy = visit_substrate_law(material_.law, [&]<class Law>() {
    return axisymmetric_element_forces(AxisymmetricLawStress<Law>{material_}, points_[e], current, element_forces,
                                       smallest_jacobian);
  });
  if (forces != nullptr) {
    for (int a = 0; a < Q1<2>::node_count; ++a) (*forces)[body_][nodes[a]] += element_forces.col(a);
  }
  return energy;
}

TermEvaluation AxisymmetricSubstrateTerm::evaluate(const SystemState<2>& state, BodyForces<2>* forces) const {
  const std::vector<Vec<2>>& x = state.bodies[body_].x;
  TermEvaluation evaluation;
  for (int e = 0; e < reference_.element_count(); ++e) {
    double smallest_jacobian = 0.0;
    evaluation.energy.stored += element(x, e, forces, smallest_jacobian);
    if (!evaluation.inverted && !(smallest_jacobian > 0.0)) evaluation.inverted = ElementFailure{body_, e, smallest_jacobian};
  }
  return evaluation;
}

void AxisymmetricSubstrateTerm::add_forces(const SystemState<2>& state, BodyForces<2>& forces) {
  (void)evaluate(state, &forces);
}

TermEvaluation AxisymmetricSubstrateTerm::add_forces_and_evaluate(const SystemState<2>& state, BodyForces<2>& forces) {
  return evaluate(state, &forces);
}

TermEnergy AxisymmetricSubstrateTerm::energy(const SystemState<2>& state) const {
  return evaluate(state, nullptr).energy;
}

std::vector<StepLimit> AxisymmetricSubstrateTerm::step_limits(const SystemState<2>& state) const {
  Mesh<2> current = reference_;
  current.nodes = state.bodies[body_].x;
  // With the lambda part Newmark-corrected (beta >= 1/4, no limit) the 2 mu E part's wave binds.
  const double wave_speed = implicit_volumetric_ ? std::sqrt(2.0 * material_.mu / density_)
                                                 : svk_wave_speed(material_, density_);
  StepLimit limit = implicit_volumetric_
                        ? StepLimit{"substrate_shear", std::numeric_limits<double>::infinity(), body_, -1,
                                    "min_e l_e / sqrt(2 mu / rho_s), l_e in the meridional plane"}
                        : StepLimit{"substrate_acoustic", std::numeric_limits<double>::infinity(), body_, -1,
                                    "min_e l_e / sqrt((lambda + 2 mu) / rho_s), l_e in the meridional plane"};
  limit.additive = true;  // the top's tension adds its stiffness on the same nodes (binding_limit)
  for (int e = 0; e < current.element_count(); ++e) {
    const double dt = characteristic_length(current, e) / wave_speed;
    if (dt < limit.dt) {
      limit.dt = dt;
      limit.element = e;
    }
  }
  return {limit};
}

bool AxisymmetricSubstrateTerm::take_stiffness_implicitly() {
  if (!(material_.lambda > 0.0)) {
    throw std::invalid_argument("AxisymmetricSubstrateTerm: the implicit volumetric part needs lambda > 0");
  }
  implicit_volumetric_ = true;
  volumetric_rows_.resize(reference_.elements.size());
  return true;
}

void AxisymmetricSubstrateTerm::prepare_viscous_operator(const SystemState<2>& state, double stiffness_weight,
                                                         std::span<Vec<2>> diagonal, std::span<Vec<2>> off_diagonal) {
  for (Vec<2>& value : diagonal) value.setZero();
  for (Vec<2>& value : off_diagonal) value.setZero();
  if (!implicit_volumetric_) return;
  const double weight = stiffness_weight * material_.lambda;
  const std::vector<Vec<2>>& x = state.bodies[body_].x;
  for (int e = 0; e < reference_.element_count(); ++e) {
    const Mesh<2>::Element& nodes = reference_.elements[e];
    const Q1<2>::NodalVectors current = corners_of(x, nodes);
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
      const AxisymmetricGaussPoint& point = points_[e][q];
      const Eigen::Matrix3d f = axisymmetric_deformation_gradient(point, current);
      // F (SVK) or F^-T (neo-Hookean), block diagonal as F: (F^-T)_thth = 1 / F_thth.
      const Eigen::Matrix3d direction = volumetric_rate_direction<3>(material_.law, f);
      const double scale = std::sqrt(weight * point.weighted_volume);
      Q1<2>::NodalVectors& rows = volumetric_rows_[e][q];
      // b_qa = D_mer grad_X N_a + e_r D_thth N_a / R (the header's formula), scaled.
      rows = scale * (direction.topLeftCorner<2, 2>() * point.gradients);
      rows.row(0) += scale * (direction(2, 2) / point.radius) * point.shape.transpose();
      for (int a = 0; a < Q1<2>::node_count; ++a) {
        const Vec<2> b = rows.col(a);
        diagonal[nodes[a]] += b.cwiseProduct(b);
        if (!off_diagonal.empty()) off_diagonal[nodes[a]] += outer_off_diagonal<2>(b);
      }
    }
  }
}

void AxisymmetricSubstrateTerm::viscous_forces(std::span<const Vec<2>> w, std::span<Vec<2>> f) {
  for (Vec<2>& value : f) value.setZero();
  if (!implicit_volumetric_) return;
  for (int e = 0; e < reference_.element_count(); ++e) {
    const Mesh<2>::Element& nodes = reference_.elements[e];
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
      const Q1<2>::NodalVectors& rows = volumetric_rows_[e][q];
      double dilatation_rate = 0.0;  // sqrt(w_K lambda dV) F : grad_X w at the point
      for (int a = 0; a < Q1<2>::node_count; ++a) dilatation_rate += rows.col(a).dot(w[nodes[a]]);
      for (int a = 0; a < Q1<2>::node_count; ++a) f[nodes[a]] -= dilatation_rate * rows.col(a);
    }
  }
}

std::optional<ElementFailure> AxisymmetricSubstrateTerm::inverted_element(const SystemState<2>& state) const {
  const std::vector<Vec<2>>& x = state.bodies[body_].x;
  for (int e = 0; e < reference_.element_count(); ++e) {
    const Q1<2>::NodalVectors current = corners_of(x, reference_.elements[e]);
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
      const double jacobian = axisymmetric_deformation_gradient(points_[e][q], current).determinant();
      if (!(jacobian > 0.0)) return ElementFailure{body_, e, jacobian};
    }
  }
  return std::nullopt;
}

std::vector<double> AxisymmetricSubstrateTerm::lumped_masses() const {
  std::vector<double> masses(reference_.nodes.size(), 0.0);
  for (int e = 0; e < reference_.element_count(); ++e) {
    const Q1<2>::NodalVectors reference = corners_of(reference_.nodes, reference_.elements[e]);
    for (int q = 0; q < Q1<2>::gauss_point_count; ++q) {
      const AxisymmetricGaussPoint point = axisymmetric_gauss_point(reference, q);
      for (int a = 0; a < Q1<2>::node_count; ++a) {
        masses[reference_.elements[e][a]] += density_ * point.shape[a] * point.weighted_volume;
      }
    }
  }
  return masses;
}

}  // namespace cellspread
