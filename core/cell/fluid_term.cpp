#include "cell/fluid_term.hpp"

namespace cellspread {

template <int dim>
CellFluidTerm<dim>::CellFluidTerm(int body, const Mesh<dim>& reference, const CellFluid& fluid,
                                  double density, double hourglass_coefficient)
    : body_(body),
      density_(density),
      kernel_(reference, fluid, hourglass_coefficient),
      scratch_(reference.nodes.size()) {}

template <int dim>
void CellFluidTerm<dim>::add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) {
  const BodyState<dim>& body = state.bodies[body_];
  if (implicit_viscosity_) {
    (void)kernel_.internal_forces_and_energy(body.x, body.v, scratch_, FluidForceParts::volumetric);
  } else {
    kernel_.internal_forces(body.x, body.v, scratch_);
  }
  add_into(forces[body_], scratch_);
}

namespace {

std::optional<ElementFailure> inversion_of(const JacobianCheck& check, int body) {
  if (check.min_corner_jacobian <= 0.0) return ElementFailure{body, check.corner_element, check.min_corner_jacobian};
  if (check.min_mean_jacobian <= 0.0) return ElementFailure{body, check.mean_element, check.min_mean_jacobian};
  return std::nullopt;
}

}  // namespace

template <int dim>
TermEvaluation CellFluidTerm<dim>::add_forces_and_evaluate(const SystemState<dim>& state, BodyForces<dim>& forces) {
  const BodyState<dim>& body = state.bodies[body_];
  const FluidEvaluation evaluation = kernel_.internal_forces_and_energy(
      body.x, body.v, scratch_, implicit_viscosity_ ? FluidForceParts::volumetric : FluidForceParts::all);
  add_into(forces[body_], scratch_);
  return {{evaluation.volumetric_energy, evaluation.dissipation_rate}, inversion_of(evaluation.jacobian, body_)};
}

template <int dim>
std::vector<StepLimit> CellFluidTerm<dim>::step_limits(const SystemState<dim>& state) const {
  const BodyState<dim>& body = state.bodies[body_];
  const FluidTimeSteps limits = kernel_.critical_time_step(body.x, body.v, density_);
  StepLimit acoustic{"cell_acoustic", limits.acoustic.time_step, body_, limits.acoustic.element,
                     "min_e l_e / sqrt(kappa / rho_c), l_e an element's characteristic length"};
  StepLimit viscous{"cell_viscous", limits.viscous.time_step, body_, limits.viscous.element,
                    "min_e l_e^2 / (2 d mu / rho_c)"};
  // Backward Euler in the viscosity has no limit, nor the Newmark-corrected bulk (theta >= 1/4).
  std::vector<StepLimit> kept;
  if (!implicit_bulk_) kept.push_back(acoustic);
  if (!implicit_viscosity_) kept.push_back(viscous);
  return kept;
}

template <int dim>
void CellFluidTerm<dim>::prepare_viscous_operator(const SystemState<dim>& state, double stiffness_weight,
                                                  std::span<Vec<dim>> diagonal, std::span<Vec<dim>> off_diagonal) {
  kernel_.prepare_viscous_operator(state.bodies[body_].x, diagonal, implicit_bulk_ ? stiffness_weight : 0.0,
                                   off_diagonal);
}

template <int dim>
void CellFluidTerm<dim>::stiffness_forces(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) {
  kernel_.bulk_forces_prepared(w, f);
}

template <int dim>
void CellFluidTerm<dim>::viscous_forces(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) {
  kernel_.viscous_forces_prepared(w, f);
}

template <int dim>
TermEnergy CellFluidTerm<dim>::energy(const SystemState<dim>& state) const {
  const BodyState<dim>& body = state.bodies[body_];
  // With the viscosity implicit its dissipation is the integrator's to book.
  return {kernel_.volumetric_energy(body.x), implicit_viscosity_ ? 0.0 : kernel_.dissipation_rate(body.x, body.v)};
}

template <int dim>
std::optional<ElementFailure> CellFluidTerm<dim>::inverted_element(const SystemState<dim>& state) const {
  return inversion_of(kernel_.min_jacobian(state.bodies[body_].x), body_);
}

template class CellFluidTerm<2>;
template class CellFluidTerm<3>;

}  // namespace cellspread
