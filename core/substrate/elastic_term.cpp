#include "substrate/elastic_term.hpp"

namespace cellspread {

template <int dim>
SubstrateElasticTerm<dim>::SubstrateElasticTerm(int body, const Mesh<dim>& reference,
                                                const SvkMaterial& material, double density,
                                                std::span<const double> stiffness_scales)
    : body_(body), density_(density), kernel_(reference, material, stiffness_scales), scratch_(reference.nodes.size()) {}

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
    return {StepLimit{"substrate_shear", limit.time_step, body_, limit.element, "min_e l_e / sqrt(2 mu / rho_s)",
                      true}};  // additive: the top's tension adds its stiffness (binding_limit)
  }
  const CriticalTimeStep limit = kernel_.critical_time_step(state.bodies[body_].x, density_);
  return {StepLimit{"substrate_acoustic", limit.time_step, body_, limit.element,
                    "min_e l_e / sqrt((lambda + 2 mu) / rho_s)", true}};
}

template <int dim>
bool SubstrateElasticTerm<dim>::take_stiffness_implicitly() {
  if (!(kernel_.material().lambda > 0.0)) {
    throw std::invalid_argument("SubstrateElasticTerm: the implicit volumetric part needs lambda > 0");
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

template class SubstrateElasticTerm<2>;
template class SubstrateElasticTerm<3>;

}  // namespace cellspread
