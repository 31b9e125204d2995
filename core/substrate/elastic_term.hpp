#pragma once
// The substrate's St. Venant-Kirchhoff solid (Eq. 30-31) as a force term of the integrator: the
// kernel (substrate/elastic_kernel.hpp) connected to one body of the SystemState.

#include "solver/system.hpp"
#include "substrate/elastic_kernel.hpp"

#include <string>
#include <vector>

namespace cellspread {

/// Its volumetric part (lambda tr(E) of Eq. 31; lambda/2 (ln J)^2 of the neo-Hookean option) can be
/// Newmark-corrected in the implicit kick
/// (ImplicitViscosity without a viscosity; take_stiffness_implicitly): the P waves' limit then no
/// longer binds, that of the 2 mu E part does (substrate_shear), and the shear waves stay explicit.
template <int dim>
class SubstrateElasticTerm final : public ForceTerm<dim>, public ImplicitViscosity<dim> {
 public:
  /// stiffness_scales: per element E_e / E (substrate/modulus_profile.hpp); empty: uniform.
  SubstrateElasticTerm(int body, const Mesh<dim>& reference, const SvkMaterial& material, double density,
                       std::span<const double> stiffness_scales = {});
  std::string name() const override { return "substrate_elastic"; }
  void add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  std::vector<StepLimit> step_limits(const SystemState<dim>& state) const override;
  TermEnergy energy(const SystemState<dim>& state) const override;
  std::optional<ElementFailure> inverted_element(const SystemState<dim>& state) const override;
  /// Forces and stored energy in one pass (bit for bit those of add_forces and energy).
  TermEvaluation add_forces_and_evaluate(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  std::vector<double> lumped_masses() const { return kernel_.lumped_masses(density_); }
  int viscous_body() const override { return body_; }
  bool has_viscosity() const override { return false; }
  void take_viscosity_implicitly() override {}
  /// The operator w_K K_lambda (SvkKernel::prepare_volumetric_operator): the law must be
  /// St. Venant-Kirchhoff with lambda > 0 (std::invalid_argument otherwise).
  bool take_stiffness_implicitly() override;
  void prepare_viscous_operator(const SystemState<dim>& state, double stiffness_weight, std::span<Vec<dim>> diagonal,
                                std::span<Vec<dim>> off_diagonal) override;
  /// -w_K K_lambda w: the operator is the stiffness alone.
  void viscous_forces(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) override;
  void stiffness_forces(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) override;
  const ThreadPartition* thread_partition() override { return &kernel_.thread_partition(); }

 private:
  int body_;
  double density_;
  mutable SvkKernel<dim> kernel_;  // holds work buffers only; its results depend on x alone
  std::vector<Vec<dim>> scratch_;
  bool implicit_volumetric_ = false;
};

}  // namespace cellspread
