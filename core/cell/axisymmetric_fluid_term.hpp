#pragma once
// The cell fluid of an axisymmetric scene, sigma = kappa ln(J) 1 + 2 mu d (Fan & Li, Eq. 25, its
// first two terms; d = sym(l), l = dF/dt F^-1, Eq. 27), on meridional quad4 elements in (r, z):
// r >= 0 the distance from the axis (the first coordinate), z the axial one, the body the
// quads' revolution about r = 0 with no swirl. Forces are N on whole nodal rings, energies J of
// the whole revolved body, dissipation W, masses kg of whole rings, C and its diagonal N s/m.
// Corners in VTK order are counter-clockwise in (r, z) (mesh/mesh.hpp, r along the first axis):
// the constructor refuses an element that is not.
//
// Volumetric part, kappa ln(J_bar) 1, mean dilatation (one pressure per element). The current
// element's revolved volume is exact for its straight edges (Pappus, interfaces/
// axisymmetric_surface.hpp, summed over the four edges a -> b = a + 1):
//   V = (pi / 3) sum_edges (r_a + r_b) (r_a z_b - r_b z_a),   J_bar = V / V0,
// its gradient b_a = dV/dx_a in closed form, with n = a + 1 and p = a - 1 the corner's
// neighbours,
//   b_a,r = (pi / 3) (2 r_a (z_n - z_p) + z_a (r_p - r_n) + r_n z_n - r_p z_p),
//   b_a,z = (pi / 3) (r_p^2 - r_n^2 + r_a (r_p - r_n)),
// and the forces are the exact gradient of the stored energy E = sum_e V0_e U(J_bar_e),
// U(J) = kappa (J ln J - J + 1) (cell/fluid_law.hpp):
//   f_a = -dE/dx_a = -kappa ln(J_bar) b_a.
// Why mean dilatation: the fluid is nearly incompressible (kappa >> the stresses it carries), and
// a pressure at each of the 2 x 2 Gauss points would impose four volume constraints per element
// against about two degrees of freedom per element (two per node, about one node per element):
// more than the mesh can satisfy, so it would lock (volumetric locking); one J_bar per element
// is one constraint per element. b_a,r of a corner on the axis is zero (the first-order change of
// a revolved volume is 2 pi r times that of the area).
//
// Viscous part, 2 mu d, fully integrated: the 2 x 2 Gauss rule in the current configuration,
// weight dV = 2 pi r det(dx/dxi) w (r the current radius of the Gauss point), with
//   d_rr = dv_r/dr,  d_zz = dv_z/dz,  d_rz = (dv_r/dz + dv_z/dr) / 2,  d_thth = v_r / r  (Eq. 27),
//   f_a,r = -int (s_rr dN_a/dr + s_rz dN_a/dz + s_thth N_a / r) dV,
//   f_a,z = -int (s_zr dN_a/dr + s_zz dN_a/dz) dV,          s = 2 mu d,
// linear in v: f = -C(x) v, C = sum_e sum_q dV_q B_q^T W B_q symmetric positive semidefinite, B_q
// the point's map from the element's nodal velocities to (d_rr, d_zz, d_rz, d_thth) and
// W = 2 mu diag(1, 1, 2, 1). Its dissipation is v . C v = int 2 mu d:d dV. Full integration has
// no zero-energy modes besides the rigid axial shift, so no hourglass control is needed (the
// plane kernel's one-point d needs one); the volumetric part's hourglass modes are resisted by
// this viscosity alone, as the plane kernel's are by its hourglass viscosity.
//
// Nodes on the axis (r = 0) must be held radially by the scene (BodyState::fixed bit 0): their
// rings have no radius, a radial velocity there makes the hoop rate v_r / r unbounded near the
// axis, and a radial step would take the node to r < 0. The Gauss points lie inside the element
// (r > 0), so nothing here divides by zero.
//
// Stability limits (each the minimum over the current elements, with its element):
//   cell_acoustic: l_e / sqrt(kappa / rho), l_e = characteristic_length (mesh/quality.hpp), as
//     the plane kernel's: an estimate, not a bound, there as here. Measured on squares of side h
//     (leapfrog's 2 / omega_max of M^-1 K, the axis nodes held radially): one element 0.707 h / c
//     far from the axis (the plane element's, omega^2 = 8 kappa / (rho h^2)) and 0.632 h / c on it
//     (10 kappa / (rho h^2): the hoop direction stiffens the first ring); a 4 x 4 patch 0.93 h / c
//     far from the axis and 0.90 h / c on it. The integrator's safety factor (0.5) covers both.
//   cell_viscous: 2 / lambda_e, lambda_e = max_i (sum_j |C_e,ij|) / m_e,i,
//     the Gershgorin bound of the largest eigenvalue of the element's M_e^-1 C_e (C_e the
//     element's fully integrated viscosity with the hoop term, m_e,i = rho int_e N_a dV0 its share
//     of the lumped mass of component i), over the element's free components (BodyState::fixed;
//     all when fixed is empty). The integrator's explicit viscosity is forward Euler in the half-
//     step velocities, v^(n+1/2) = (1 - dt M^-1 C) v^(n-1/2) for this part, stable while
//     dt lambda_max(M^-1 C) <= 2; and lambda_max(M^-1 C) <= max_e lambda_max(M_e^-1 C_e) (the
//     Rayleigh quotients of the sums, the constrained matrices being principal submatrices), so
//     the limit is a bound, not an estimate, on any mesh and near the axis (the plane kernel's
//     l^2 / (2 d mu / rho) is the same 2 / lambda for the 1D chain). The axis nodes' radial
//     components, whose hoop entries grow like 1 / r_q^2, leave the bound when the scene holds
//     them (counted, they would halve it). Measured on a 4 x 3 mesh from the axis against
//     2 / lambda_max of the assembled M^-1 C (tests/test_axisymmetric_fluid.cpp): 0.67 of it on
//     the grid, 0.49 distorted; the plane formula l^2 rho / (4 mu) would sit at 1.00 and 1.03 of
//     it, on the edge of stability before the safety factor.
// With the viscosity implicit the viscous limit is dropped, with the bulk implicit the acoustic.
//
// One element at a time, in element order: every result is independent of the thread count.

#include "cell/fluid_law.hpp"
#include "cell/rezonable_fluid.hpp"
#include "fem/q1.hpp"
#include "solver/system.hpp"

#include <Eigen/Core>

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace cellspread {

/// The revolved volume of a meridional quad and its gradient with respect to the corners.
struct RevolvedQuadVolume {
  double volume;                 ///< V, m^3 (negative for a clockwise quad)
  Q1<2>::NodalVectors gradient;  ///< column a: b_a = dV/dx_a, m^2
};

/// V and b_a of the quad with corners `corners` (columns (r, z), VTK order), the formulas of the
/// file comment; measured from corner 0's z (V and b do not change under an axial shift), so a
/// quad far from z = 0 loses no digits.
RevolvedQuadVolume revolved_quad_volume(const Q1<2>::NodalVectors& corners);

/// The cell fluid (Eq. 25, first two terms) on an axisymmetric meridional mesh; its viscosity can
/// be taken implicitly (ImplicitViscosity), and its bulk tangent too (take_stiffness_implicitly).
class AxisymmetricCellFluidTerm final : public ForceTerm<2>, public ImplicitViscosity<2>, public RezonableFluid<2> {
 public:
  /// `reference`: the quads in (R, Z), R >= 0, counter-clockwise; density rho_c in kg/m^3.
  /// Throws std::invalid_argument for negative constants, a density that is not finite and > 0,
  /// a node at R < 0, a node index out of range, or an element that is clockwise or degenerate
  /// at a Gauss point.
  AxisymmetricCellFluidTerm(int body, const Mesh<2>& reference, const CellFluid& fluid, double density);

  std::string name() const override { return "cell_fluid_axisymmetric"; }
  /// Adds -kappa ln(J_bar) b_a and, unless the viscosity is implicit, -(C v)_a to forces[body()].
  void add_forces(const SystemState<2>& state, BodyForces<2>& forces) override;
  /// cell_acoustic (unless the bulk is implicit) and cell_viscous (unless the viscosity is),
  /// the formulas of the file comment.
  std::vector<StepLimit> step_limits(const SystemState<2>& state) const override;
  /// stored = sum_e V0_e U(J_bar_e), J; dissipation_rate = int 2 mu d:d dV, W (0 once the
  /// viscosity is implicit: the integrator books it).
  TermEnergy energy(const SystemState<2>& state) const override;
  /// The worst element whose J_bar, or at a Gauss point det(dx/dxi) / det(dX/dxi) or the hoop
  /// stretch r / R, or that ratio at a corner, is <= 0 (folded, or crossed the axis); the
  /// smallest such value.
  std::optional<ElementFailure> inverted_element(const SystemState<2>& state) const override;
  /// The three calls above in one pass over the elements (the same element routine).
  TermEvaluation add_forces_and_evaluate(const SystemState<2>& state, BodyForces<2>& forces) override;

  /// Lumped (row-sum) masses of the revolved rings, m_a = rho int N_a 2 pi R dA0, kg.
  std::vector<double> lumped_masses() const;
  /// J_bar = V / V0 of one element at positions x.
  double mean_jacobian(std::span<const Vec<2>> x, int element) const;
  int body() const override { return body_; }
  /// The ALE rezone's remap (cell/rezonable_fluid.hpp): each element re-referenced to its shape
  /// at x_new with its J_bar at x_old kept, V0 <- V(x_new) / J_bar; the Gauss points' reference
  /// Jacobians, radii and corner masses scaled alike (the inversion checks then compare against
  /// the rezoned shape, and the hoop stretch r / R restarts at 1).
  void rezone(std::span<const Vec<2>> x_old, std::span<const Vec<2>> x_new) override;
  /// lumped_masses() of the current (rezoned) reference, written over `masses`.
  void lumped_masses_into(std::span<double> masses) const override;
  /// The reference elements a rezone changed, for a checkpoint ("axisymmetric_fluid_reference":
  /// per element V0, the four point Jacobians, the four radii, the four corner masses and the
  /// four corner Jacobians).
  TermStateArrays internal_state() const override;
  void restore_internal_state(const TermStateArrays& arrays) override;
  double density() const { return density_; }
  const CellFluid& fluid() const { return fluid_; }
  int element_count() const { return static_cast<int>(elements_.size()); }
  bool viscosity_is_implicit() const { return implicit_viscosity_; }

  int viscous_body() const override { return body_; }
  void take_viscosity_implicitly() override { implicit_viscosity_ = true; }
  /// After it the acoustic limit is dropped and prepare_viscous_operator adds the bulk's
  /// material tangent, the plane kernel's (cell/fluid_kernel.hpp):
  ///   (K w)_a = kappa (1 + ln J_bar) (b . w) b_a / V,   b . w = sum_b b_b . w_b,
  /// the factor 1 + ln J_bar clamped at 0 so that C + w_K K stays positive semidefinite.
  bool take_stiffness_implicitly() override {
    implicit_bulk_ = true;
    return true;
  }
  /// Caches each element's C_e, b and w_K kappa (1 + ln J_bar) / V at the body's current
  /// positions and writes the diagonal of C + w_K K per node and component (N s/m) over
  /// `diagonal`; a non-empty `off_diagonal` receives each node's (A_rz, 0) (fem/nodal_block.hpp).
  void prepare_viscous_operator(const SystemState<2>& state, double stiffness_weight, std::span<Vec<2>> diagonal,
                                std::span<Vec<2>> off_diagonal) override;
  /// -(C + w_K K) w at the prepared positions, N, written over f.
  void viscous_forces(std::span<const Vec<2>> w, std::span<Vec<2>> f) override;
  /// -w_K K w alone, N, written over f.
  void stiffness_forces(std::span<const Vec<2>> w, std::span<Vec<2>> f) override;
  /// Serial in element order: no partition to follow.
  const ThreadPartition* thread_partition() override { return nullptr; }

 private:
  using ElementVector = Eigen::Matrix<double, 8, 1>;  ///< (v_0r, v_0z, v_1r, ..., v_3z)
  using ElementMatrix = Eigen::Matrix<double, 8, 8>;

  /// What the reference configuration fixes per element.
  struct ReferenceElement {
    double volume;                          ///< V0, m^3 (Pappus, as V)
    std::array<double, 4> point_jacobians;  ///< det(dX/dxi) at the Gauss points, m^2
    std::array<double, 4> point_radii;      ///< R at the Gauss points, m
    Q1<2>::NodalValues corner_masses;       ///< rho int_e N_a dV0, kg
    /// (x_(a+1) - x_a) x (x_(a+3) - x_a) at each corner a, m^2: 4 det(dX/dxi) there. A corner
    /// can fold while every Gauss point and J_bar stay positive (the plane kernel checks it too).
    std::array<double, 4> corner_jacobians;
  };
  /// The implicit operator of one element at the prepared positions.
  struct ElementOperator {
    ElementMatrix viscosity;        ///< C_e, N s/m
    ElementVector volume_gradient;  ///< b, m^2
    double bulk;                    ///< w_K kappa max(0, 1 + ln J_bar) / V, N s/m^5 (0 without the bulk)
  };

  /// The reference data of one element from its corners, every volume divided by `jacobian`
  /// (1 at construction, J_bar at a rezone). Throws for a clockwise or degenerate element.
  void set_reference(int element, const Q1<2>::NodalVectors& corners, double jacobian);
  /// Forces (into `forces` if non-null), energy, dissipation (if with_viscosity) and the
  /// inversion check of one pass over the elements.
  TermEvaluation evaluate(const BodyState<2>& body, std::vector<Vec<2>>* forces, bool with_viscosity) const;
  /// C_e at the element's current corners.
  ElementMatrix element_viscosity(const Q1<2>::NodalVectors& corners) const;
  Q1<2>::NodalVectors corners_of(std::span<const Vec<2>> nodal, int element) const;
  const BodyState<2>& checked_body(const SystemState<2>& state) const;
  void check_prepared(std::span<const Vec<2>> w, std::span<Vec<2>> f) const;

  int body_;
  CellFluid fluid_;
  double density_;
  std::vector<Mesh<2>::Element> elements_;
  int node_count_;
  std::vector<ReferenceElement> reference_;
  /// Work copy of the mesh for characteristic_length: step_limits overwrites its nodes.
  mutable Mesh<2> current_mesh_;
  std::vector<ElementOperator> operators_;
  bool operators_ready_ = false;
  bool implicit_viscosity_ = false;
  bool implicit_bulk_ = false;
};

}  // namespace cellspread
