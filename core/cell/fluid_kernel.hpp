#pragma once
// The cell's bulk kernel on Q1 meshes (quad4 / hex8): kappa ln(J) 1 + 2 mu d (Eq. 25, first two
// terms; d from Eq. 27), one-point mean-dilatation integration plus viscous hourglass control.
// Built once from the reference mesh and then called every step with the nodal positions x (m)
// and velocities v (m/s). internal_forces OVERWRITES the caller's span with the nodal internal
// forces f_a = -dPi/dx_a (N; N per metre of depth in 2D, plane strain, see fem/q1.hpp).
// Determinism and the shared element routines: fem/element_assembly.hpp.

#include "cell/fluid_law.hpp"
#include "fem/element_assembly.hpp"
#include "fem/q1.hpp"
#include "mesh/mesh.hpp"
#include "util/simd.hpp"
#include "util/thread_partition.hpp"

#include <Eigen/Core>

#include <array>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace cellspread {

/// CellFluidKernel's stability limits (each with its element).
struct FluidTimeSteps {
  CriticalTimeStep acoustic;  ///< l / sqrt(kappa / rho)
  CriticalTimeStep viscous;   ///< l^2 / (2 dim mu / rho)
};

/// Element inversion check of the cell.
struct JacobianCheck {
  double min_mean_jacobian;    ///< smallest J_bar = V / V0 (what the stress uses)
  int mean_element;            ///< element of min_mean_jacobian
  double min_corner_jacobian;  ///< smallest det J(corner) / det J0(corner): catches a corner
                               ///< folding inside an element whose J_bar is still positive
  int corner_element;          ///< element of min_corner_jacobian
};

/// What CellFluidKernel::internal_forces_and_energy reports besides the forces.
struct FluidEvaluation {
  double volumetric_energy;  ///< as volumetric_energy(x) up to round-off (V from the force pass), J
  double dissipation_rate;   ///< as dissipation_rate(x, v), bit for bit, W
  JacobianCheck jacobian;    ///< as min_jacobian(x); J_bar from the force pass's V
};

/// Which parts of the cell fluid's forces a pass computes. The viscous parts (2 mu d and the
/// hourglass control) are linear in v at fixed x, f_visc = -C(x) v with C symmetric positive
/// semidefinite; an implicit-viscosity (IMEX) step takes them apart from the volumetric part.
enum class FluidForceParts {
  all,             ///< kappa ln J_bar 1 + 2 mu d, and the hourglass control
  hourglass_only,  ///< the hourglass control alone (diagnostics)
  volumetric,      ///< kappa ln J_bar 1 alone: the explicit part of an IMEX step
  viscous,         ///< 2 mu d and the hourglass control: -C(x) v, the implicit part
};

/// Cell kernel: one-point (mean-dilatation) integration with viscous hourglass control.
/// With V the current element volume and b_a = dV/dx_a = int grad_x N_a dV (exact, closed form),
///   B_bar_a = b_a / V,  J_bar = V / V0,  L_bar = sum_a v_a (x) B_bar_a,  d = sym(L_bar),
///   sigma = kappa ln(J_bar) 1 + 2 mu d                                    (Eq. 25, 27),
///   f_a = -sigma b_a - f_a^hg.
/// Hourglass control (Flanagan-Belytschko, viscous): for each hourglass pattern h (the
/// monomials of degree >= 2 at the corners, fem/q1.hpp),
///   gamma_a = h_a - ((sum_b h_b x_b) . B_bar_a),   q = sum_a gamma_a v_a (m/s),
///   f_a^hg = c_hg mu l sum_modes gamma_a q,        l = V0^(1/3) in 3D, l = 1 in 2D.
/// gamma is orthogonal to every linear field on any element shape (sum_a gamma_a = 0,
/// sum_a gamma_a x_a = 0), so f^hg vanishes for linear velocities. Units: gamma is
/// dimensionless and q a velocity, so mu q is N/m; a force needs one more length in 3D
/// (stress mu q / l times area l^2 = mu q l) and none in 2D (force per metre of depth). l uses
/// the reference volume because the fluid is nearly incompressible (|J_bar - 1| ~ p / kappa),
/// which saves a cube root per element and step. Hourglass dissipation c_hg mu l sum |q|^2.
/// Calibration: for the pure xi-eta mode v = U e_x xi eta on a square/cube of side h, full
/// 2^dim-point integration of 2 mu d : d dissipates 4 mu U^2 h^(dim-2); this control
/// dissipates c_hg mu l |q|^2 = 16 c_hg mu U^2 (2D) or 64 c_hg mu U^2 h (3D). The default
/// c_hg = 0.1 is therefore 0.4 (2D) and 1.6 (3D) times the fully integrated resistance.
template <int dim>
class CellFluidKernel {
 public:
  using Element = Q1<dim>;
  using Tensor = typename Element::Tensor;

  /// Precomputes V0, the hourglass viscosity c_hg mu l per element, the reference corner
  /// Jacobians, the nodal reference volumes and the adjacency. hourglass_coefficient c_hg is
  /// dimensionless, >= 0. Throws std::invalid_argument for negative constants, a node index
  /// out of range or an inverted reference element.
  CellFluidKernel(const Mesh<dim>& reference, const CellFluid& fluid, double hourglass_coefficient = 0.1);

  /// Nodal internal forces (volumetric + viscous + hourglass) at (x, v), N (N/m in 2D),
  /// written over f.
  void internal_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v, std::span<Vec<dim>> f);

  /// internal_forces, volumetric_energy, dissipation_rate and min_jacobian in one pass over
  /// the elements (the integrator's per-step call): the element state the forces need is
  /// what the other three need, so the ledger and the inversion check cost a few flops per
  /// element instead of three more passes.
  FluidEvaluation internal_forces_and_energy(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v,
                                             std::span<Vec<dim>> f);

  /// internal_forces_and_energy restricted to `parts`: the evaluation's dissipation counts the
  /// viscous parts only where they are computed (0 for FluidForceParts::volumetric).
  FluidEvaluation internal_forces_and_energy(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v,
                                             std::span<Vec<dim>> f, FluidForceParts parts);

  /// The viscous forces -C(x) w of a velocity field w (2 mu d and the hourglass control), N,
  /// written over f: the operator an implicit-viscosity step solves with.
  void viscous_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> w, std::span<Vec<dim>> f);

  /// Caches what C(x) needs at positions x (per element V, B_a = b_a / V and the hourglass
  /// vectors gamma^k) for viscous_forces_prepared, and writes the diagonal of C(x) per node and
  /// component, N s/m (N s/m^2 in 2D), over `diagonal`: element e adds
  /// mu V (|B_a|^2 + B_ai^2) + c_hg mu l sum_k (gamma_a^k)^2 to node a's component i.
  /// The Jacobi preconditioner of the implicit step, and the set-up of its operator.
  /// bulk_weight w_K >= 0 (s) adds the material tangent of the volumetric force to the operator,
  /// C(x) + w_K K(x): K w is -d f_vol / dx along w at fixed pressure,
  ///   (K w)_a = kappa (1 + ln J_bar) V tr(L) B_a,   L = sum_b w_b (x) B_b,
  /// a bulk viscosity zeta = w_K kappa (1 + ln J_bar) (clamped at 0) in the same sym(L) pass; its
  /// diagonal adds zeta V B_ai^2. With w_K = theta dt it is the Newmark correction of an implicit
  /// bulk (solver/implicit_kick.hpp); w_K = 0 leaves the operator bit for bit that of the viscosity.
  /// A non-empty `off_diagonal` (sized node_count) also receives the off-diagonal entries of each
  /// node's dim x dim block, (mu V + zeta V) B_a B_a^T's (fem/nodal_block.hpp: the nodal-block
  /// preconditioner; the hourglass part is isotropic per node).
  void prepare_viscous_operator(std::span<const Vec<dim>> x, std::span<Vec<dim>> diagonal, double bulk_weight = 0.0,
                                std::span<Vec<dim>> off_diagonal = {});

  /// viscous_forces at the positions of the last prepare_viscous_operator, from its cache:
  ///   L = sum_a w_a (x) B_a,  f_a = -2 mu V sym(L) B_a - c_hg mu l sum_k gamma_a^k (sum_b gamma_b^k . w_b),
  /// the same forces up to round-off at about a third of the flops (the conjugate gradients
  /// apply C several times per step at fixed x). With a bulk weight, also - zeta V tr(L) B_a.
  void viscous_forces_prepared(std::span<const Vec<dim>> w, std::span<Vec<dim>> f);

  /// Only the bulk part -w_K K w of viscous_forces_prepared, N (N/m in 2D), written over f
  /// (zeros if the last prepare_viscous_operator had bulk_weight 0).
  void bulk_forces_prepared(std::span<const Vec<dim>> w, std::span<Vec<dim>> f);

  /// Only the hourglass part -f^hg of internal_forces, N, written over f (diagnostics, tests).
  void hourglass_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v, std::span<Vec<dim>> f);

  /// sum_e U(J_bar_e) V0_e with U = volumetric_energy_density, J (J/m in 2D). With mu = 0
  /// the internal forces are exactly minus its gradient.
  double volumetric_energy(std::span<const Vec<dim>> x);

  /// sum_e (2 mu d:d V + c_hg mu l sum_modes |q|^2), W (W/m in 2D); equals -sum_a f_a . v_a
  /// minus the rate of volumetric_energy.
  double dissipation_rate(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v);

  /// Lumped (row-sum) masses m_a = rho int N_a dV0, kg (kg/m in 2D); density in kg/m^3.
  std::vector<double> lumped_masses(double density) const;

  /// Acoustic limit l / sqrt(kappa / rho) and viscous limit l^2 / (2 dim mu / rho), each the
  /// minimum over elements of the current characteristic length l (as SvkKernel). Neither
  /// depends on v; it is taken (and size-checked) so every term is called alike. A zero
  /// constant gives an infinite limit.
  FluidTimeSteps critical_time_step(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v,
                                    double density) const;

  /// Smallest J_bar and smallest corner Jacobian ratio; <= 0 means an inverted element.
  JacobianCheck min_jacobian(std::span<const Vec<dim>> x) const;

  /// ALE rezone (cell/rezone.hpp): the nodes moved from x_old to x_new with the
  /// fluid's state unchanged. The state is J_bar_e = V_e / V0_e alone (the stress is
  /// kappa ln J_bar + 2 mu d, d from v), so each element keeps it: V0_e <- V_e(x_new) / J_bar_e(x_old).
  /// Everything derived from V0 follows: the hourglass length (3D), the reference corner
  /// Jacobians (those of x_new divided by J_bar_e, so every corner ratio equals J_bar_e right
  /// after) and the nodal reference volumes sum_e int N_a dV(x_new) / J_bar_e that
  /// lumped_masses scales. No allocation; deterministic for any thread count. Throws
  /// std::invalid_argument for a size mismatch or an element with V <= 0 in x_old or x_new
  /// (the kernel is then unchanged).
  void rezone(std::span<const Vec<dim>> x_old, std::span<const Vec<dim>> x_new);

  /// lumped_masses written into `masses` (sized node_count), no allocation.
  void lumped_masses_into(double density, std::span<double> masses) const;

  /// What rezone changes, as named flat arrays (a checkpoint): V0, the hourglass viscosities,
  /// the reference corner Jacobians and the nodal reference volumes.
  std::vector<std::pair<std::string, std::vector<double>>> rezone_state() const;
  /// Restores rezone_state's arrays (names and sizes must match; unknown names are ignored).
  /// Throws std::invalid_argument for a missing array or a size mismatch.
  void restore_rezone_state(const std::vector<std::pair<std::string, std::vector<double>>>& arrays);

  const CellFluid& fluid() const { return fluid_; }
  double hourglass_coefficient() const { return hourglass_coefficient_; }
  int node_count() const { return node_count_; }
  int element_count() const { return static_cast<int>(elements_.size()); }
  double reference_volume(int element) const { return reference_volumes_[element]; }
  /// The owner-computes split of the mesh over the current OpenMP team that the force passes and
  /// the implicit operator follow, and the conjugate gradients' node loops with them
  /// (util/thread_partition.hpp; one part up to 512 elements). Rebuilt when the team size
  /// changes, which discards the implicit operator's cache; call outside a parallel region.
  const ThreadPartition& thread_partition();

 private:
  void check_positions(std::span<const Vec<dim>> x) const;
  void check_state(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v) const;
  /// The force pass; with `evaluation` non-null it also fills it (internal_forces_and_energy).
  template <FluidForceParts parts>
  void compute_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v, std::span<Vec<dim>> f,
                      FluidEvaluation* evaluation);

  CellFluid fluid_;
  double hourglass_coefficient_;
  int node_count_;
  std::vector<typename Mesh<dim>::Element> elements_;
  std::vector<double> reference_volumes_;     ///< V0 per element, m^3
  std::vector<double> hourglass_viscosity_;   ///< c_hg mu l per element, N s/m (N s/m^2 in 2D)
  std::vector<std::array<double, Element::node_count>> reference_corner_jacobians_;
  std::vector<double> nodal_reference_volumes_;
  NodeElementAdjacency adjacency_;
  ThreadPartition partition_;
  std::vector<std::vector<Vec<dim>>> part_forces_;  ///< work buffer per part, per local element slot
  std::vector<std::vector<Vec<dim>>> part_off_diagonals_;  ///< the same for the nodal blocks' off-diagonals
  std::vector<double> element_values_;
  std::vector<double> element_dissipation_;  ///< work buffer of the fused pass, per element
  std::vector<double> element_slot_values_;  ///< rezone work buffer, per element slot
  /// The implicit viscosity's operator at fixed x (prepare_viscous_operator) for four
  /// consecutive elements of a part, side by side (structure of arrays, lane l = element 4 b + l
  /// of the part; a part's last batch may have fewer, its unused lanes all zero): the conjugate
  /// gradients' apply computes four elements in one pass (util/simd.hpp: one AVX2 or two SSE2
  /// registers per quantity). Every array holds only what the apply reads, once per iteration.
  struct ViscousBatch {
    static constexpr int lanes = 4;
    static constexpr int corners = Element::node_count;
    static constexpr int modes = Q1<dim>::hourglass_mode_count;  ///< 4 in 3D, 1 in 2D
    Lanes4 gradients[corners][dim];    ///< B_a = b_a / V, VTK corner order, 1/m
    Lanes4 hourglass[modes][corners];  ///< gamma_a^k of the hourglass modes
    Lanes4 shear;                      ///< 2 mu V, N s
    Lanes4 bulk;                       ///< zeta V = w_K kappa (1 + ln J_bar) V, N s m
    Lanes4 hourglass_viscosity;        ///< c_hg mu l, N s/m (N s/m^2 in 2D)
    int nodes[lanes][corners];         ///< the elements' nodes (unused lanes: lane 0's)
    int count;                         ///< lanes in use, 1 ... 4
  };
  std::vector<std::vector<ViscousBatch>> viscous_cache_;  ///< per part, per four local elements
  bool viscous_cache_ready_ = false;     ///< prepare_viscous_operator ran on the current partition
  bool viscous_cache_has_bulk_ = false;  ///< the last prepare_viscous_operator had bulk_weight > 0
};

extern template class CellFluidKernel<2>;
extern template class CellFluidKernel<3>;

}  // namespace cellspread
