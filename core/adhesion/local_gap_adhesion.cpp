#include "adhesion/local_gap_adhesion.hpp"

#include "adhesion/adhesion_term.hpp"
#include "adhesion/surface_energy_kernel.hpp"
#include "fem/face.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cellspread {

FlatEnergy flat_energy_floored(const FlatGapLaw& law, double gap, double cutoff, double floor, int dim) {
  if (gap >= cutoff) return {};
  if (gap >= floor) return {flat_energy_with_cutoff(law, gap, cutoff, dim), flat_traction_with_cutoff(law, gap, cutoff, dim)};
  const double slope = flat_traction_with_cutoff(law, floor, cutoff, dim);
  return {flat_energy_with_cutoff(law, floor, cutoff, dim) + slope * (gap - floor), slope};
}


template <int dim>
LocalGapAdhesionTerm<dim>::LocalGapAdhesionTerm(int cell_body, int substrate_body, std::vector<Face> cell_faces,
                                                std::vector<Face> substrate_faces, const FlatGapLaw& law,
                                                double cutoff, int order, SurfaceGeometry geometry)
    : cell_body_(cell_body),
      substrate_body_(substrate_body),
      cell_faces_(std::move(cell_faces)),
      substrate_faces_(std::move(substrate_faces)),
      law_(law),
      cutoff_(cutoff),
      gap_floor_(0.3 * law.lj.sigma0),
      order_(order),
      geometry_(geometry),
      locator_(substrate_faces_) {
  if (cell_body < 0 || substrate_body < 0 || cell_body == substrate_body) {
    throw std::invalid_argument("local-gap adhesion: needs two distinct bodies");
  }
  if (!(law.lj.sigma0 > 0.0) || !(law.lj.epsilon > 0.0) || !(law.beta_1 > 0.0) || !(law.beta_2 > 0.0)) {
    throw std::invalid_argument("local-gap adhesion: sigma0, epsilon and both densities must be positive");
  }
  if (!(cutoff > 2.0 * law.lj.sigma0) || !std::isfinite(cutoff)) {
    throw std::invalid_argument("local-gap adhesion: the cutoff must be finite and above 2 sigma0");
  }
  if (order < 1 || order > kMaxFaceQuadratureOrder) {
    throw std::invalid_argument("local-gap adhesion: quadrature order must be 1.." + std::to_string(kMaxFaceQuadratureOrder));
  }
  check_surface_geometry<dim>(geometry_);
  if (cell_faces_.empty() || substrate_faces_.empty()) throw std::invalid_argument("local-gap adhesion: empty face set");
}

template <int dim>
double LocalGapAdhesionTerm<dim>::evaluate(const SystemState<dim>& state, BodyForces<dim>* forces) const {
  const std::vector<Vec<dim>>& x = state.bodies[cell_body_].x;
  locator_.update(state.bodies[substrate_body_].x);
  const int points = face_point_count<dim>(order_);
  Vec<dim> up = Vec<dim>::Zero();
  up[dim - 1] = 1.0;
  double total = 0.0;
  // Serial, in face and point order: the sums do not depend on the thread count, and the
  // work is one foot search and a few dozen flops per point.
  for (const Face& face : cell_faces_) {
    const FaceCorners<dim> corners = face_corners<dim>(x, face);
    for (int q = 0; q < points; ++q) {
      const FacePoint<dim> point = face_point<dim>(corners, order_, q, geometry_);
      const auto foot = locator_.locate(point.x);
      if (foot.face < 0) continue;
      const double gap = point.x[dim - 1] - foot.height;
      if (gap >= cutoff_) continue;
      // A revolved surface meets a half-space of 3D matter: the 3D flat law, not plane strain's.
      const int kernel_dim = geometry_ == SurfaceGeometry::revolved ? 3 : dim;
      const FlatEnergy flat = flat_energy_floored(law_, gap, cutoff_, gap_floor_, kernel_dim);
      const double projected = -point.area[dim - 1];  // -a . e_up
      total += flat.energy * projected;
      if (!forces) continue;
      // dPi/dx_a = U' (-a . e_up) N_a n + U d(-a . e_up)/dx_a, and the reaction on the foot.
      const FaceGradient<dim> flux_gradient = area_flux_gradient<dim>(corners, order_, q, up, geometry_);
      const Vec<dim> gap_force = (flat.derivative * projected) * foot.gap_gradient;
      std::vector<Vec<dim>>& cell_force = (*forces)[cell_body_];
      for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) {
        cell_force[face[a]] -= point.shape[a] * gap_force - flat.energy * flux_gradient[a];
      }
      const Face& top = substrate_faces_[foot.face];
      std::vector<Vec<dim>>& substrate_force = (*forces)[substrate_body_];
      for (int b = 0; b < Mesh<dim>::nodes_per_face; ++b) substrate_force[top[b]] += foot.shape[b] * gap_force;
    }
  }
  return total;
}

template <int dim>
void LocalGapAdhesionTerm<dim>::add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) {
  evaluate(state, &forces);
}

template <int dim>
TermEnergy LocalGapAdhesionTerm<dim>::energy(const SystemState<dim>& state) const {
  return {evaluate(state, nullptr), 0.0, 0.0};
}

template <int dim>
std::vector<StepLimit> LocalGapAdhesionTerm<dim>::step_limits(const SystemState<dim>& state) const {
  return {adhesion_step_limit<dim>(state, law_, cell_body_, cell_faces_, substrate_body_, substrate_faces_, order_, geometry_)};
}

template class LocalGapAdhesionTerm<2>;
template class LocalGapAdhesionTerm<3>;

}  // namespace cellspread
