#include "substrate/axisymmetric_elastic_term.hpp"

#include "fem/axisymmetric.hpp"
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
  const double wave_speed = svk_wave_speed(material_, density_);
  StepLimit limit{"substrate_acoustic", std::numeric_limits<double>::infinity(), body_, -1,
                  "min_e l_e / sqrt((lambda + 2 mu) / rho_s), l_e in the meridional plane"};
  for (int e = 0; e < current.element_count(); ++e) {
    const double dt = characteristic_length(current, e) / wave_speed;
    if (dt < limit.dt) {
      limit.dt = dt;
      limit.element = e;
    }
  }
  return {limit};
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
