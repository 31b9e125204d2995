#pragma once
// The cell's fluid, sigma = kappa ln J 1 + 2 mu d (Eq. 25, first two terms), as a force term of the
// integrator: the kernel (cell/fluid_kernel.hpp) connected to one body of the SystemState.

#include "cell/fluid_kernel.hpp"
#include "cell/rezonable_fluid.hpp"
#include "solver/system.hpp"

#include <string>
#include <vector>

namespace cellspread {

/// The cell fluid; its viscous parts (2 mu d and the hourglass control) can be taken
/// implicitly (ImplicitViscosity), leaving kappa ln J_bar explicit, and the bulk's tangent too
/// (take_stiffness_implicitly: the Newmark-corrected bulk, no acoustic limit).
template <int dim>
class CellFluidTerm final : public ForceTerm<dim>, public ImplicitViscosity<dim>, public RezonableFluid<dim> {
 public:
  CellFluidTerm(int body, const Mesh<dim>& reference, const CellFluid& fluid, double density,
                double hourglass_coefficient);
  std::string name() const override { return "cell_fluid"; }
  void add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  std::vector<StepLimit> step_limits(const SystemState<dim>& state) const override;
  TermEnergy energy(const SystemState<dim>& state) const override;
  std::optional<ElementFailure> inverted_element(const SystemState<dim>& state) const override;
  /// Forces, energy, dissipation and inversion check in one pass over the elements: the
  /// dissipation and the corner check bit for bit those of energy and inverted_element, the
  /// volumetric energy and J_bar from the force pass's volume (round-off apart from theirs).
  TermEvaluation add_forces_and_evaluate(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  std::vector<double> lumped_masses() const { return kernel_.lumped_masses(density_); }
  /// The reference volumes and what follows from them (changed by an ALE rezone).
  TermStateArrays internal_state() const override { return kernel_.rezone_state(); }
  void restore_internal_state(const TermStateArrays& arrays) override { kernel_.restore_rezone_state(arrays); }
  int viscous_body() const override { return body_; }
  void take_viscosity_implicitly() override { implicit_viscosity_ = true; }
  bool take_stiffness_implicitly() override {
    implicit_bulk_ = true;
    return true;
  }
  void prepare_viscous_operator(const SystemState<dim>& state, double stiffness_weight, std::span<Vec<dim>> diagonal,
                                std::span<Vec<dim>> off_diagonal) override;
  void viscous_forces(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) override;
  void stiffness_forces(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) override;
  const ThreadPartition* thread_partition() override { return &kernel_.thread_partition(); }
  bool viscosity_is_implicit() const { return implicit_viscosity_; }
  /// The kernel, for an ALE rezone of its reference volumes (cell/rezone.hpp).
  CellFluidKernel<dim>& kernel() { return kernel_; }
  double density() const { return density_; }
  int body() const override { return body_; }
  void rezone(std::span<const Vec<dim>> x_old, std::span<const Vec<dim>> x_new) override { kernel_.rezone(x_old, x_new); }
  void lumped_masses_into(std::span<double> masses) const override { kernel_.lumped_masses_into(density_, masses); }

 private:
  int body_;
  double density_;
  mutable CellFluidKernel<dim> kernel_;  // work buffers and the (rezoned) reference volumes
  std::vector<Vec<dim>> scratch_;
  bool implicit_viscosity_ = false;
  bool implicit_bulk_ = false;
};

}  // namespace cellspread
