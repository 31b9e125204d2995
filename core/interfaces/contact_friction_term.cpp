#include "interfaces/contact_friction_term.hpp"

#include "adhesion/adhesion_term.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace cellspread {

namespace {

void require(bool condition, const char* message) {
  if (!condition) throw std::invalid_argument(message);
}

/// Faces per parallel chunk below which the pass runs on one thread.
constexpr std::size_t kParallelFaces = 256;

}  // namespace

template <int dim>
ContactFrictionTerm<dim>::ContactFrictionTerm(int cell_body, std::vector<Face> cell_faces, int substrate_body,
                                              std::vector<Face> substrate_faces, const ContactFrictionParams& params)
    : cell_body_(cell_body),
      substrate_body_(substrate_body),
      cell_faces_(std::move(cell_faces)),
      substrate_faces_(std::move(substrate_faces)),
      params_(params),
      points_per_face_(0),
      locator_(substrate_faces_) {
  require(std::isfinite(params.zeta) && params.zeta > 0.0, "contact friction: zeta must be finite and > 0 Pa s/m");
  require(std::isfinite(params.contact_gap), "contact friction: the contact gap must be finite (m)");
  require(std::isfinite(params.contact_transition) && params.contact_transition > 0.0,
          "contact friction: the contact transition must be finite and > 0 m");
  require(params.quadrature_order >= 1 && params.quadrature_order <= 4, "contact friction: order must be 1 to 4");
  require(cell_body >= 0 && substrate_body >= 0 && cell_body != substrate_body,
          "contact friction: the cell and the substrate must be two bodies");
  require(!cell_faces_.empty() && !substrate_faces_.empty(), "contact friction: needs the cell's and the top's faces");
  points_per_face_ = face_point_count<dim>(params.quadrature_order);
  points_.resize(cell_faces_.size() * static_cast<std::size_t>(points_per_face_));
  face_dissipation_.assign(cell_faces_.size(), 0.0);
}

template <int dim>
double ContactFrictionTerm<dim>::evaluate(const SystemState<dim>& state) const {
  const BodyState<dim>& cell = state.bodies[cell_body_];
  const BodyState<dim>& substrate = state.bodies[substrate_body_];
  locator_.update(substrate.x);
  const int order = params_.quadrature_order;
  const int points = points_per_face_;
  const int count = static_cast<int>(cell_faces_.size());
  // Points higher than the band above the top's highest foot cannot be in contact.
  const double ceiling = locator_.highest_foot() + params_.contact_gap + 2.0 * params_.contact_transition;
#pragma omp parallel for schedule(static) if (cell_faces_.size() > kParallelFaces)
  for (int f = 0; f < count; ++f) {
    const Face& face = cell_faces_[f];
    const FaceCorners<dim> corners = face_corners<dim>(cell.x, face);
    double dissipation = 0.0;
    for (int q = 0; q < points; ++q) {
      PointFriction& out = points_[static_cast<std::size_t>(f) * points + q];
      out = PointFriction{};
      const FacePoint<dim> point = face_point<dim>(corners, order, q);
      if (!(point.x[dim - 1] < ceiling)) continue;
      const typename TopSurfaceLocator<dim>::Foot foot = locator_.locate(point.x);
      if (foot.face < 0) continue;
      const double w = contact_weight(point.x[dim - 1] - foot.height, params_.contact_gap, params_.contact_transition).w;
      if (w == 0.0) continue;
      Vec<dim> slip = Vec<dim>::Zero();  // P (v_q - v_f)
      for (int a = 0; a < nodes_per_face; ++a) slip += point.shape[a] * cell.v[face[a]];
      const Face& top = substrate_faces_[foot.face];
      for (int b = 0; b < nodes_per_face; ++b) slip -= foot.shape[b] * substrate.v[top[b]];
      slip[dim - 1] = 0.0;
      const double drag = params_.zeta * w * point.area.norm();  // N s/m per point
      out.foot_face = foot.face;
      out.foot_shape = foot.shape;
      out.force = -drag * slip;
      dissipation += drag * slip.squaredNorm();
    }
    face_dissipation_[f] = dissipation;
  }
  double total = 0.0;
  for (const double d : face_dissipation_) total += d;
  return total;
}

template <int dim>
void ContactFrictionTerm<dim>::add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) {
  evaluate(state);
  std::vector<Vec<dim>>& on_cell = forces[cell_body_];
  std::vector<Vec<dim>>& on_substrate = forces[substrate_body_];
  const FaceCorners<dim> any{};
  std::array<std::array<double, nodes_per_face>, 16> shape{};
  for (int q = 0; q < points_per_face_; ++q) shape[q] = face_point<dim>(any, params_.quadrature_order, q).shape;
  // Serial, in face and point order: the sums do not depend on the thread count.
  for (std::size_t f = 0; f < cell_faces_.size(); ++f) {
    for (int q = 0; q < points_per_face_; ++q) {
      const PointFriction& point = points_[f * points_per_face_ + q];
      if (point.foot_face < 0) continue;
      for (int a = 0; a < nodes_per_face; ++a) on_cell[cell_faces_[f][a]] += shape[q][a] * point.force;
      const Face& top = substrate_faces_[point.foot_face];
      for (int b = 0; b < nodes_per_face; ++b) on_substrate[top[b]] -= point.foot_shape[b] * point.force;
    }
  }
}

template <int dim>
std::vector<StepLimit> ContactFrictionTerm<dim>::step_limits(const SystemState<dim>& state) const {
  const double m_cell = smallest_areal_mass<dim>(state.bodies[cell_body_], cell_faces_, params_.quadrature_order);
  const double m_substrate =
      smallest_areal_mass<dim>(state.bodies[substrate_body_], substrate_faces_, params_.quadrature_order);
  const double inverse_mass = 1.0 / m_cell + 1.0 / m_substrate;
  StepLimit limit;
  limit.mechanism = "contact_friction";
  limit.dt = inverse_mass > 0.0 ? 2.0 / (params_.zeta * inverse_mass) : std::numeric_limits<double>::infinity();
  limit.body = m_cell <= m_substrate ? cell_body_ : substrate_body_;
  limit.formula = "2 / (zeta (1/m_c + 1/m_s)), m the smallest areal mass of a contact face's node";
  return {limit};
}

template <int dim>
TermEnergy ContactFrictionTerm<dim>::energy(const SystemState<dim>& state) const {
  TermEnergy energy;
  energy.dissipation_rate = evaluate(state);
  return energy;
}

template class ContactFrictionTerm<2>;
template class ContactFrictionTerm<3>;

}  // namespace cellspread
