#pragma once
// The substrate of an axisymmetric scene (Eq. 30-31, or the neo-Hookean option): its meridional
// quads in (r, z) revolved about r = 0, every law of substrate/substrate_laws.hpp through the
// axisymmetric element of fem/axisymmetric.hpp (the hoop stretch r / R and the weight 2 pi R).
// Forces are N on whole nodal rings, energies J of the whole revolved body, masses kg of whole
// rings. The nodes on the axis are the scene's to hold radially (their hoop term vanishes only
// in the limit; their rings have no radius). One element at a time, in element order: the
// sums are the same on any thread count.

#include "fem/axisymmetric.hpp"
#include "solver/system.hpp"
#include "substrate/svk_law.hpp"

#include <array>
#include <vector>

namespace cellspread {

/// A law of the table (substrate/substrate_laws.hpp) as the axisymmetric element asks for it:
/// the first Piola-Kirchhoff stress P(F) (Pa, 3 x 3, hoop last) and W (J per reference m^3).
template <class Law>
struct AxisymmetricLawStress {
  const SvkMaterial& material;
  Eigen::Matrix3d stress(const Eigen::Matrix3d& f, double& energy) const {
    return Law::template point<3, true>(material, f - Eigen::Matrix3d::Identity(), energy);
  }
};

class AxisymmetricSubstrateTerm final : public ForceTerm<2> {
 public:
  /// `reference`: the quads in (R, Z), R >= 0; density rho_s in kg/m^3.
  AxisymmetricSubstrateTerm(int body, const Mesh<2>& reference, const SvkMaterial& material, double density);
  std::string name() const override { return "substrate_elastic_axisymmetric"; }
  void add_forces(const SystemState<2>& state, BodyForces<2>& forces) override;
  /// "substrate_acoustic": min_e l_e / c_p, l_e the element's current characteristic length in
  /// the meridional plane (the hoop direction adds no shorter wave: its ring is 2 pi r long).
  std::vector<StepLimit> step_limits(const SystemState<2>& state) const override;
  TermEnergy energy(const SystemState<2>& state) const override;
  std::optional<ElementFailure> inverted_element(const SystemState<2>& state) const override;
  /// The three calls above in one pass over the elements (the same element routine).
  TermEvaluation add_forces_and_evaluate(const SystemState<2>& state, BodyForces<2>& forces) override;
  /// Lumped (row-sum) masses of the revolved rings, m_a = rho sum_q N_a 2 pi R det J0 w, kg.
  std::vector<double> lumped_masses() const;

 private:
  /// The element's energy (J) and, with `forces`, its nodal forces added there; the smallest
  /// det F of its Gauss points into smallest_jacobian.
  double element(const std::vector<Vec<2>>& x, int e, BodyForces<2>* forces, double& smallest_jacobian) const;
  /// Forces (if non-null), energy and inversion check of one pass.
  TermEvaluation evaluate(const SystemState<2>& state, BodyForces<2>* forces) const;

  int body_;
  Mesh<2> reference_;
  SvkMaterial material_;
  double density_;
  /// Each element's Gauss points (total Lagrangian: the reference's, computed once).
  std::vector<std::array<AxisymmetricGaussPoint, Q1<2>::gauss_point_count>> points_;
};

}  // namespace cellspread
