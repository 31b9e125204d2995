#pragma once
// The substrate of an axisymmetric scene (Eq. 30-31, or the neo-Hookean option): its meridional
// quads in (r, z) revolved about r = 0, every law of substrate/substrate_laws.hpp through the
// axisymmetric element of fem/axisymmetric.hpp (the hoop stretch r / R and the weight 2 pi R).
// Forces are N on whole nodal rings, energies J of the whole revolved body, masses kg of whole
// rings. The nodes on the axis are the scene's to hold radially (their hoop term vanishes only
// in the limit; their rings have no radius). One element at a time, in element order: the
// sums are the same on any thread count.
//
// The implicit volumetric part (a time.scheme with the substrate's bulk, either law): as the
// plane and hex substrate (substrate/elastic_kernel.hpp), the law's lambda part is
// Newmark-corrected in the implicit kick with the tangent of its forces without the geometric
// term of order the pressure, D the law's volumetric rate direction (F for St. Venant-Kirchhoff,
// P = lambda tr(E) F; F^-T for neo-Hookean, P = lambda ln J F^-T; 3 x 3, hoop last):
//   (K_lambda w)_a = lambda sum_q (D_q : grad_X w) b_qa weighted_volume_q,
//   b_qa = (D_q : grad_X (N_a e_r), D_q : grad_X (N_a e_z))
//        = (D_rr N_a,R + D_rz N_a,Z + D_thth N_a / R,  D_zr N_a,R + D_zz N_a,Z),
// the hoop strain's N_a / R the one term the plane form lacks. The explicit limit is then the
// 2 mu E part's, min_e l_e / sqrt(2 mu / rho_s): 6x the acoustic step at nu = 0.493.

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

class AxisymmetricSubstrateTerm final : public ForceTerm<2>, public ImplicitViscosity<2> {
 public:
  /// `reference`: the quads in (R, Z), R >= 0; density rho_s in kg/m^3.
  AxisymmetricSubstrateTerm(int body, const Mesh<2>& reference, const SvkMaterial& material, double density);
  std::string name() const override { return "substrate_elastic_axisymmetric"; }
  void add_forces(const SystemState<2>& state, BodyForces<2>& forces) override;
  /// "substrate_acoustic": min_e l_e / c_p, l_e the element's current characteristic length in
  /// the meridional plane (the hoop direction adds no shorter wave: its ring is 2 pi r long; on
  /// a uniform mesh from the axis the hoop stiffness lowers the lumped system's exact limit by
  /// 0.3 %). With the volumetric part implicit, "substrate_shear": l_e / sqrt(2 mu / rho_s).
  std::vector<StepLimit> step_limits(const SystemState<2>& state) const override;
  TermEnergy energy(const SystemState<2>& state) const override;
  std::optional<ElementFailure> inverted_element(const SystemState<2>& state) const override;
  /// The three calls above in one pass over the elements (the same element routine).
  TermEvaluation add_forces_and_evaluate(const SystemState<2>& state, BodyForces<2>& forces) override;
  /// Lumped (row-sum) masses of the revolved rings, m_a = rho sum_q N_a 2 pi R det J0 w, kg.
  std::vector<double> lumped_masses() const;

  // ImplicitViscosity: a stiffness-only term (no viscosity), its lambda part taken implicitly
  // when the scheme asks for the substrate's bulk (see the header comment).
  int viscous_body() const override { return body_; }
  bool has_viscosity() const override { return false; }
  void take_viscosity_implicitly() override {}
  /// Throws std::invalid_argument unless the law is St. Venant-Kirchhoff with lambda > 0.
  bool take_stiffness_implicitly() override;
  /// Caches w_K lambda's scaled b_qa at the current positions and writes the diagonal (and each
  /// node's off-diagonal entry) of w_K K_lambda, N s/m per ring.
  void prepare_viscous_operator(const SystemState<2>& state, double stiffness_weight, std::span<Vec<2>> diagonal,
                                std::span<Vec<2>> off_diagonal) override;
  /// -w_K K_lambda w at the positions of the last prepare_viscous_operator, N on the rings.
  void viscous_forces(std::span<const Vec<2>> w, std::span<Vec<2>> f) override;
  void stiffness_forces(std::span<const Vec<2>> w, std::span<Vec<2>> f) override { viscous_forces(w, f); }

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
  /// The lambda part Newmark-corrected (take_stiffness_implicitly was accepted).
  bool implicit_volumetric_ = false;
  /// Per element and Gauss point, sqrt(w_K lambda weighted_volume) b_qa (columns a), from the
  /// last prepare_viscous_operator.
  std::vector<std::array<Q1<2>::NodalVectors, Q1<2>::gauss_point_count>> volumetric_rows_;
};

}  // namespace cellspread
