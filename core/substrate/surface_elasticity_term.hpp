#pragma once
// The strain- and rate-dependent parts of Fan & Li's surface stresses (Sec. 2.3.3, Eq. 33-41),
// optional and off by default (the paper prints no values): the Gurtin-Murdoch surface
// elasticity of the substrate's top (Eq. 34-37) and the surface viscosity of the cell's outer
// surface (Eq. 33). Eq. 38 (the contact region) is their sum with the constant tensions of
// TensionTerm: where the cell touches the substrate both act, each on its own body's faces.
// The constant parts (gamma I_S of Eq. 32-34, 37-38) live in interfaces/tension_term.hpp.
//
// (a) Surface elasticity, stored energy (J; J per metre of depth in 2D), on the REFERENCE top
// faces of the substrate:
//   E_el = sum_{top faces} sum_q w_q J0_q Gamma_S(E^S_q),
//   Gamma_S(E^S) = lambda^S / 2 (tr E^S)^2 + mu^S E^S : E^S          (Eq. 35-36, finite strain)
// with E^S the surface Green-Lagrange strain. At a face point with parametric tangents
// G_a = dX/dxi_a (reference) and g_a = dx/dxi_a (current), metrics M0_ab = G_a . G_b and
// M_ab = g_a . g_b, J0 = sqrt(det M0), the strain's invariants are those of the mixed tensor
//   E^S = 1/2 (M0^-1 M - I):  tr E^S,  E^S : E^S = tr(E^S E^S),
// so Gamma_S depends on the metric alone: a rigid translation or rotation of the surface costs
// exactly nothing. With the contravariant surface second Piola-Kirchhoff stress
//   S^ab = lambda^S tr(E^S) M0^ab + 2 mu^S (E^S M0^-1)^ab   (M0^ab the inverse metric),
// dGamma_S/dM_ab = S^ab / 2, and since dM_ab/dx_i = dN_i/dxi_a g_b + dN_i/dxi_b g_a,
//   dE_el/dx_i = sum_q w_q J0_q S^ab dN_i/dxi_a g_b,        force f_i = -dE_el/dx_i (exact).
// In 2D the surface is a line (plane strain: no strain along the depth), E^S is the scalar
// 1/2 (|g|^2 / |G|^2 - 1) and Gamma_S = (lambda^S / 2 + mu^S) (E^S)^2.
//
// Small-strain form. For |grad u| << 1, E^S -> eps^S = P sym(grad u) P (Eq. 39) and Gamma_S is
// Eq. 35 with C^S = lambda^S delta delta + mu^S (delta delta + delta delta). Eq. 36-37 add
// gamma_s to C^S and the terms -2 gamma_s eps^S + gamma_s tr(eps^S) I_S + gamma_s grad_S u:
// those are exactly the linearisation of the constant tension gamma_s times the CURRENT area,
// whose first Piola surface stress gamma_s J_S F_S^-T ~ gamma_s (I_S + tr(eps^S) I_S -
// (grad_S u)^T), i.e. Gurtin and Murdoch's residual-stress terms. The substrate's gamma_ms |a|
// of TensionTerm already carries them at finite strain, so this term adds lambda^S and mu^S
// only; the two together linearise to Eq. 37 (Gurtin-Murdoch's form, the transpose on grad_S u
// depending on the index convention), and nothing is counted twice.
//
// (b) Surface viscosity, on the CURRENT outer faces of the cell, no stored energy. At a face
// point the surface gradient of a nodal field is grad_S N_i = sum_ab dN_i/dxi_a M^ab g_b
// (Eq. 14), L_S = sum_i v_i (x) grad_S N_i, and the surface rate of deformation is
//   d_S = P sym(L_S) P,   P = I - n (x) n  (Eq. 39-41),
// the viscous surface stress sigma_S = mu_S d_S (Eq. 33: mu_S / 2 (grad_S v + grad_S v^T),
// projected onto the tangent plane on both sides so that a rigid rotation, whose grad v is
// skew, gives d_S = 0 exactly; the unprojected form of Eq. 33 would resist rigid rotation).
// With the Rayleigh function R = 1/2 sum_q |a_q| mu_S d_S : d_S (quadratic in v):
//   f_i = -dR/dv_i = -sum_q |a_q| mu_S d_S grad_S N_i     (Eq. 24 with sigma_S = mu_S d_S),
//   dissipation rate D = sum_q |a_q| mu_S d_S : d_S = -sum_i f_i . v_i = 2 R  (W; W/m in 2D).
// In 2D d_S = (t . dv/ds) t (x) t with t the unit tangent. In terms of Boussinesq-Scriven
// surface rheology this is a surface shear viscosity mu_S / 2 with an equal dilatational one.
//
// Critical steps (the integrator takes the minimum over all terms times its safety factor; the
// surface operators add to the bulk's, and the largest frequency of a sum is at most the root
// of the sum of squares, so a safety <= 1/sqrt(2) covers the coupling):
//   rho_A = m_i / A_i, the surface mass density a face node carries: its lumped mass (the bulk's
//           share, kg; kg/m in 2D) over its tributary face area (sum over its faces of the
//           face area / corners), kg/m^2 (= rho h_layer, h_layer half the first element layer),
//   h     = the face's shortest current edge (2D: its length).
//   Elastic (a lumped chain of springs (lambda^S + 2 mu^S) / h and masses rho_A h has
//   omega_max = 2 c / h, c = sqrt(K / rho_A); a square lattice sqrt(2) times more):
//     dt_el = h sqrt(rho_A / K) / sqrt(dim - 1),
//     K = (lambda^S + 2 mu^S) max(1, (3 c_max - 1) / 2),
//   c_max the largest eigenvalue of M0^-1 M at the face centre: (3 c - 1) / 2 is the tangent
//   modulus of the SVK law along a stretch sqrt(c), over its small-strain value.
//   Viscous (the viscous force is explicit in v^(n-1/2): forward Euler on m dv/dt = -C v needs
//   dt <= 2 / lambda_max(M^-1 C); a chain of dashpots mu_S / h has lambda_max = 4 mu_S /
//   (rho_A h^2), a square lattice twice that):
//     dt_visc = rho_A h^2 / (2 (dim - 1) mu_S).
//   tests/test_surface_elasticity.cpp checks both against the largest eigenvalue of the
//   discrete operators found by power iteration.
//
// Determinism and cost: faces are visited serially in increasing index and each adds into its
// corners, so the forces are bitwise independent of the number of OpenMP threads; a face costs
// a few hundred flops, and the paper's surfaces have about a thousand faces. Reference metrics
// of the top faces are computed once, at construction.

#include "fem/face.hpp"
#include "solver/system.hpp"

#include <Eigen/Core>

#include <string>
#include <utility>
#include <vector>

namespace cellspread {

/// Surface Lame constants (Eq. 35-37) and surface viscosity (Eq. 33). Each part is active only
/// when its constants are non-zero.
struct SurfaceElasticityParams {
  double lame_lambda = 0.0;   ///< lambda^S of the substrate's top, N/m; >= 0 (Eq. 35-37)
  double lame_mu = 0.0;       ///< mu^S of the substrate's top, N/m; >= 0 (Eq. 35-37)
  double viscosity = 0.0;     ///< mu_S of the cell's outer surface, Pa s m = N s/m; >= 0 (Eq. 33)
  int quadrature_order = 2;   ///< Gauss points per face direction, 1..4
};

/// Throws std::invalid_argument unless every constant is finite and >= 0 and quadrature_order
/// is in 1..4.
void validate(const SurfaceElasticityParams& params);

/// Symmetric tensors on the surface's parametric plane: 1x1 in 2D, 2x2 in 3D.
template <int dim>
using SurfaceTensor = Eigen::Matrix<double, dim - 1, dim - 1>;

/// The surface Green-Lagrange strain as the mixed tensor E^S = 1/2 (M0^-1 M - I), from the
/// inverse reference metric M0^-1 and the current metric M (Eq. 39 at finite strain).
template <int dim>
SurfaceTensor<dim> surface_green_lagrange(const SurfaceTensor<dim>& reference_metric_inverse,
                                          const SurfaceTensor<dim>& current_metric);

/// Gamma_S = lambda^S / 2 (tr E^S)^2 + mu^S E^S : E^S, J/m^2 (Eq. 35-36 without the gamma_s
/// of Eq. 36, which TensionTerm's gamma_ms |a| carries). strain: the mixed E^S.
template <int dim>
double gurtin_murdoch_energy(const SurfaceElasticityParams& params, const SurfaceTensor<dim>& strain);

/// The contravariant second Piola-Kirchhoff surface stress S^ab = lambda^S tr(E^S) M0^ab +
/// 2 mu^S (E^S M0^-1)^ab, N/m, with dGamma_S/dM_ab = S^ab / 2 (Eq. 37's lambda^S, mu^S part).
template <int dim>
SurfaceTensor<dim> gurtin_murdoch_second_piola(const SurfaceElasticityParams& params,
                                               const SurfaceTensor<dim>& reference_metric_inverse,
                                               const SurfaceTensor<dim>& strain);

/// d_S = P sym(L) P with P = I - n (x) n: the surface rate of deformation (Eq. 33, 39-41), 1/s.
/// velocity_gradient: L_S = grad_S v (or any grad v), 1/s; normal: unit normal n.
template <int dim>
Eigen::Matrix<double, dim, dim> surface_rate_of_deformation(const Eigen::Matrix<double, dim, dim>& velocity_gradient,
                                                            const Vec<dim>& normal);

/// The viscous surface stress sigma_S = mu_S d_S, N/m (Eq. 33); its dissipation density is
/// sigma_S : d_S = mu_S d_S : d_S, W/m^2.
template <int dim>
Eigen::Matrix<double, dim, dim> surface_viscous_stress(double viscosity, const Eigen::Matrix<double, dim, dim>& rate);

/// Surface elasticity of the substrate's top and surface viscosity of the cell's outer surface
/// as one force term (see the header comment).
template <int dim>
class SurfaceElasticityTerm final : public ForceTerm<dim> {
 public:
  using Face = typename Mesh<dim>::Face;
  static constexpr int nodes_per_face = Mesh<dim>::nodes_per_face;

  /// The surface elasticity acts on the "top" faces of `substrate_reference` (body
  /// substrate_body; -1 and an ignored mesh when there is no substrate), the viscosity on
  /// `cell_faces` (the cell's "outer" faces, body cell_body). Throws std::invalid_argument for
  /// invalid params (validate), both parts zero, surface Lame constants without a substrate
  /// (or its top faces), a viscosity without cell faces, or a top face whose reference area
  /// vanishes at a quadrature point.
  SurfaceElasticityTerm(const SurfaceElasticityParams& params, int substrate_body, const Mesh<dim>& substrate_reference,
                        int cell_body, std::vector<Face> cell_faces);

  std::string name() const override { return "surface_elasticity"; }
  /// Adds -dE_el/dx to the substrate's top nodes and -dR/dv to the cell's outer nodes.
  void add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  /// {"surface_elastic_wave", dt_el, substrate} and {"surface_viscous", dt_visc, cell} for the
  /// parts that are active, element = the binding face.
  std::vector<StepLimit> step_limits(const SystemState<dim>& state) const override;
  /// stored = E_el, dissipation_rate = D at the state's (x, v), external_work 0.
  TermEnergy energy(const SystemState<dim>& state) const override;

  bool elastic() const { return !top_faces_.empty(); }
  bool viscous() const { return !cell_faces_.empty(); }
  const SurfaceElasticityParams& params() const { return params_; }

 private:
  /// What the top faces' quadrature points keep from the reference configuration.
  struct ReferencePoint {
    SurfaceTensor<dim> metric_inverse;  ///< M0^-1, 1/m^2 (parametric coordinates are dimensionless)
    double weighted_area = 0.0;         ///< w_q J0_q, m^2 (m in 2D)
  };

  void check_state(const SystemState<dim>& state) const;
  /// Energy of top face f; with `gradient` set, also dE/dx of its corners.
  double elastic_face(const std::vector<Vec<dim>>& y, int f, FaceGradient<dim>* gradient) const;
  /// Dissipation rate of cell face f; with `force` set, also -dR/dv of its corners.
  double viscous_face(const std::vector<Vec<dim>>& x, const std::vector<Vec<dim>>& v, int f,
                      FaceGradient<dim>* force) const;
  /// The smallest limit(face, rho_A, h) over `faces` of `body` and the face that sets it
  /// (rho_A and h as in the header comment).
  template <class Limit>
  std::pair<double, int> smallest_step(const BodyState<dim>& body, const std::vector<Face>& faces,
                                       const Limit& limit) const;

  SurfaceElasticityParams params_;
  int substrate_body_;
  int cell_body_;
  std::vector<Face> top_faces_;        // empty when the elastic part is off
  std::vector<Face> cell_faces_;       // empty when the viscous part is off
  int points_per_face_;
  std::vector<ReferencePoint> reference_points_;  // per top face and point, from the reference mesh
  int max_top_node_ = -1;
  int max_cell_node_ = -1;
};

}  // namespace cellspread
