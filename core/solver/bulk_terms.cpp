#include "solver/bulk_terms.hpp"

namespace cellspread {

namespace {

template <int dim>
void add_into(std::vector<Vec<dim>>& total, const std::vector<Vec<dim>>& part) {
#pragma omp parallel for schedule(static) if (total.size() > kParallelThreshold)
  for (std::size_t i = 0; i < total.size(); ++i) total[i] += part[i];
}

}  // namespace

template <int dim>
SubstrateElasticTerm<dim>::SubstrateElasticTerm(int body, const Mesh<dim>& reference,
                                                const SvkMaterial& material, double density)
    : body_(body), density_(density), kernel_(reference, material), scratch_(reference.nodes.size()) {}

template <int dim>
void SubstrateElasticTerm<dim>::add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) {
  kernel_.internal_forces(state.bodies[body_].x, scratch_);
  add_into(forces[body_], scratch_);
}

template <int dim>
TermEvaluation SubstrateElasticTerm<dim>::add_forces_and_evaluate(const SystemState<dim>& state,
                                                                  BodyForces<dim>& forces) {
  const double stored = kernel_.internal_forces_and_energy(state.bodies[body_].x, scratch_);
  add_into(forces[body_], scratch_);
  return {{stored, 0.0}, std::nullopt};  // no inversion check: see inverted_element
}

template <int dim>
std::vector<StepLimit> SubstrateElasticTerm<dim>::step_limits(const SystemState<dim>& state) const {
  if (implicit_volumetric_) {
    // The Newmark-corrected lambda part has no limit (beta >= 1/4); the 2 mu E part keeps its.
    const CriticalTimeStep limit = kernel_.critical_time_step_without_volumetric(state.bodies[body_].x, density_);
    return {StepLimit{"substrate_shear", limit.time_step, body_, limit.element}};
  }
  const CriticalTimeStep limit = kernel_.critical_time_step(state.bodies[body_].x, density_);
  return {StepLimit{"substrate_acoustic", limit.time_step, body_, limit.element}};
}

template <int dim>
bool SubstrateElasticTerm<dim>::take_stiffness_implicitly() {
  const SvkMaterial& material = kernel_.material();
  if (material.law != SubstrateLaw::st_venant_kirchhoff || !(material.lambda > 0.0)) {
    throw std::invalid_argument(
        "SubstrateElasticTerm: the implicit volumetric part needs the St. Venant-Kirchhoff law with lambda > 0");
  }
  implicit_volumetric_ = true;
  return true;
}

template <int dim>
void SubstrateElasticTerm<dim>::prepare_viscous_operator(const SystemState<dim>& state, double stiffness_weight,
                                                         std::span<Vec<dim>> diagonal, std::span<Vec<dim>> off_diagonal) {
  kernel_.prepare_volumetric_operator(state.bodies[body_].x, implicit_volumetric_ ? stiffness_weight : 0.0, diagonal,
                                      off_diagonal);
}

template <int dim>
void SubstrateElasticTerm<dim>::viscous_forces(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) {
  kernel_.volumetric_forces_prepared(w, f);
}

template <int dim>
void SubstrateElasticTerm<dim>::stiffness_forces(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) {
  kernel_.volumetric_forces_prepared(w, f);
}

template <int dim>
TermEnergy SubstrateElasticTerm<dim>::energy(const SystemState<dim>& state) const {
  return {kernel_.stored_energy(state.bodies[body_].x), 0.0};
}

template <int dim>
std::optional<ElementFailure> SubstrateElasticTerm<dim>::inverted_element(const SystemState<dim>&) const {
  // St. Venant-Kirchhoff has no barrier at J = 0: inversion shows as energy growth, which the
  // integrator's energy check catches.
  return std::nullopt;
}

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
  StepLimit acoustic{"cell_acoustic", limits.acoustic.time_step, body_, limits.acoustic.element};
  StepLimit viscous{"cell_viscous", limits.viscous.time_step, body_, limits.viscous.element};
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

template class SubstrateElasticTerm<2>;
template class SubstrateElasticTerm<3>;
template class CellFluidTerm<2>;
template class CellFluidTerm<3>;

}  // namespace cellspread
