#pragma once
// Bulk internal-force kernels of the two bodies on Q1 meshes (quad4 / hex8), for an explicit
// Lagrangian step whose state is the nodal positions x (m) and velocities v (m/s):
//   SvkKernel       the substrate, St. Venant-Kirchhoff (Eq. 30-31) or, as an option, the
//                   compressible neo-Hookean law with the same Lame constants (SvkMaterial::law,
//                   materials/st_venant_kirchhoff.hpp), total Lagrangian, full 2^dim-point
//                   Gauss integration (no hourglass modes);
//   CellFluidKernel the cell, kappa ln(J) 1 + 2 mu d (Eq. 25, first two terms; d from Eq. 27),
//                   one-point mean-dilatation integration plus viscous hourglass control.
// Both are built once from the reference mesh and then called every step. internal_forces
// OVERWRITES the caller's span with the nodal internal forces f_a = -dPi/dx_a (N; N per metre
// of depth in 2D, plane strain, see fem/q1.hpp).
//
// Determinism: each call first computes every element's nodal forces into a buffer owned by
// the kernel (parallel over elements), then sums per node over its adjacent elements in
// increasing element order (parallel over nodes). The result does not depend on the number
// of OpenMP threads, bit for bit; no atomics and no allocation per call. The kernels that
// compute four elements side by side (util/simd.hpp: the implicit operators' applies, the
// conjugate gradients' inner loop, and the St. Venant-Kirchhoff force pass) skip the buffer:
// each part adds its elements' forces straight into the nodes it owns, in increasing element
// order, which is the same sum in the same order. The buffers make the force and energy methods
// non-const: one kernel object must not be called from two threads at once (each call is itself
// parallel).
//
// The kernels know nothing of time integration: no boundary conditions, no gravity, no
// solver state.

#include "fem/q1.hpp"
#include "materials/cell_fluid.hpp"
#include "materials/st_venant_kirchhoff.hpp"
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

/// A term's explicit stability limit and the element that sets it.
struct CriticalTimeStep {
  double time_step;  ///< s
  int element;       ///< index of the limiting element
};

/// For every node, the (element, corner) slots of the elements around it, as flat indices
/// element * nodes_per_element + corner, sorted by element (CSR layout).
struct NodeElementAdjacency {
  std::vector<int> offsets;  ///< node n owns slots[offsets[n] .. offsets[n + 1])
  std::vector<int> slots;
};

/// Substrate kernel: St. Venant-Kirchhoff, total Lagrangian, 2^dim-point Gauss rule.
///   H = du/dX = sum_a u_a (x) grad_X N_a,  F = I + H,  E = (H + H^T + H^T H) / 2,
///   S = lambda tr(E) I + 2 mu E (Eq. 31),  P = F S,
///   f_a = -sum_q P grad_X N_a(X_q) w_q det J0_q,   Pi = sum_q W(E_q) w_q det J0_q (Eq. 30).
/// The displacement u = x - X is formed first so that small strains keep their digits.
template <int dim>
class SvkKernel {
 public:
  using Element = Q1<dim>;
  using Tensor = typename Element::Tensor;

  /// Precomputes J0^-1 and w det J0 of every Gauss point (grad_X N_a = J0^-T grad_xi N_a, with
  /// grad_xi N_a the same for all elements: 10 doubles per point in 3D instead of the 25 of
  /// w det J0 grad_X N_a, so the substrate's 2916 elements need 1.9 MB, inside L2), element
  /// reference volumes and nodal reference volumes (the threads' split is built on first use). Throws
  /// std::invalid_argument for a node index out of range or a Gauss point with det J0 <= 0.
  SvkKernel(const Mesh<dim>& reference, const SvkMaterial& material);

  /// Nodal internal forces at positions x, N (N/m in 2D), written over f. x and f have one
  /// entry per node; throws std::invalid_argument otherwise.
  void internal_forces(std::span<const Vec<dim>> x, std::span<Vec<dim>> f);

  /// Stored energy Pi = sum_e sum_q W(E_q) w_q det J0_q, J (J/m in 2D). f = -dPi/dx exactly.
  double stored_energy(std::span<const Vec<dim>> x);

  /// internal_forces and stored_energy in one pass (the integrator's per-step call): the
  /// energy density at each Gauss point costs a few flops once E is formed, against a second
  /// pass over the mesh. Returns Pi, bit for bit what stored_energy(x) returns.
  double internal_forces_and_energy(std::span<const Vec<dim>> x, std::span<Vec<dim>> f);

  /// Lumped (row-sum) masses m_a = rho int N_a dV0, kg (kg/m in 2D); density rho in kg/m^3.
  std::vector<double> lumped_masses(double density) const;

  /// min_e l_e / c_p with l_e the characteristic length of element e in the current
  /// configuration (volume / largest face area in 3D, area / longest edge in 2D, as
  /// mesh/quality.hpp) and c_p = sqrt((lambda + 2 mu) / rho) (svk_wave_speed).
  CriticalTimeStep critical_time_step(std::span<const Vec<dim>> x, double density) const;

  /// As critical_time_step without the volumetric part of Eq. 31, for a substrate whose
  /// lambda tr(E) part is Newmark-corrected (time.implicit_substrate_bulk): min_e l_e / c with
  /// c = sqrt(2 mu / rho), the wave speed of the 2 mu E part alone (the law with lambda = 0).
  CriticalTimeStep critical_time_step_without_volumetric(std::span<const Vec<dim>> x, double density) const;
  /// The implicit step's volumetric operator (time.implicit_substrate_bulk; St. Venant-Kirchhoff
  /// with lambda > 0 only): caches at positions x, per Gauss point, S_q = sqrt(w_K lambda w_q
  /// det J0_q) F_q J0_q^-T, and writes the diagonal of w_K K_lambda per node and component over
  /// `diagonal` (N s/m; N s/m^2 in 2D), where
  ///   (K_lambda w)_a = lambda sum_q (F_q : grad_X w) F_q grad_X N_a w_q det J0_q
  /// is the tangent of the forces of the lambda tr(E) part of Eq. 31 (P = lambda tr(E) F)
  /// without their geometric term lambda tr(E) grad_X N_a . grad_X N_b: the term of order lambda
  /// is kept, the one of order the pressure (|tr E| ~ p / lambda) dropped, so K_lambda is
  /// symmetric positive semidefinite. weight w_K >= 0, s (theta dt: solver/explicit_integrator.hpp).
  /// A non-empty `off_diagonal` (sized node_count) also receives the off-diagonal entries of each
  /// node's dim x dim block (fem/nodal_block.hpp: the nodal-block preconditioner).
  void prepare_volumetric_operator(std::span<const Vec<dim>> x, double weight, std::span<Vec<dim>> diagonal,
                                   std::span<Vec<dim>> off_diagonal = {});
  /// -w_K K_lambda w at the positions of the last prepare_volumetric_operator, N (N/m in 2D),
  /// written over f: per element d = G w and f = -G^T d, G_(q, (a, i)) the i-th component of
  /// S_q grad_xi N_a (so d_q = sqrt(w_K lambda w_q det J0_q) F_q : grad_X w at point q).
  void volumetric_forces_prepared(std::span<const Vec<dim>> w, std::span<Vec<dim>> f);
  /// Deformation gradient F at Gauss point q of element e, as the force loop forms it (the
  /// batched St. Venant-Kirchhoff pass sums Eigen's small products in its own order: round-off).
  Tensor deformation_gradient(std::span<const Vec<dim>> x, int element, int gauss_point) const;
  /// Second Piola-Kirchhoff stress S at Gauss point q of element e, Pa, as the force loop (to round-off).
  Tensor second_piola_kirchhoff_stress(std::span<const Vec<dim>> x, int element, int gauss_point) const;

  const SvkMaterial& material() const { return material_; }
  int node_count() const { return static_cast<int>(reference_positions_.size()); }
  int element_count() const { return static_cast<int>(elements_.size()); }
  /// Reference volume of element e, m^3 (m^2 in 2D).
  double reference_volume(int element) const { return reference_volumes_[element]; }
  /// The owner-computes split of the mesh over the current OpenMP team that the force pass
  /// follows (util/thread_partition.hpp; one part up to 512 elements). Rebuilt when the team
  /// size changes; call outside a parallel region.
  const ThreadPartition& thread_partition();

 private:
  /// What the force loop needs of one Gauss point of the reference mesh.
  struct GaussPointGeometry {
    Tensor inverse_jacobian;  ///< J0^-1 = dxi/dX, 1/m; grad_X N_a = J0^-T grad_xi N_a
    double weighted_volume;   ///< w_q det J0_q, m^3 (m^2 in 2D)
  };

  void check_positions(std::span<const Vec<dim>> x) const;
  /// min_e l_e / wave_speed (the two critical steps), with its element.
  CriticalTimeStep smallest_transit_time(std::span<const Vec<dim>> x, double wave_speed) const;
  /// The force pass; with_energy also sums the stored energy (returned, else 0).
  template <bool with_energy>
  double force_pass(std::span<const Vec<dim>> x, std::span<Vec<dim>> f);
  Tensor displacement_gradient(std::span<const Vec<dim>> x, int element, int gauss_point) const;
  /// force_batches_ for the current partition_.
  void build_force_batches();

  SvkMaterial material_;
  std::vector<typename Mesh<dim>::Element> elements_;
  std::vector<Vec<dim>> reference_positions_;          ///< X, m
  std::vector<GaussPointGeometry> gauss_geometry_;     ///< element * gauss_point_count + q
  std::vector<double> reference_volumes_;              ///< per element, m^3
  std::vector<double> nodal_reference_volumes_;        ///< int N_a dV0 per node, m^3
  ThreadPartition partition_;
  std::vector<std::vector<Vec<dim>>> part_forces_;     ///< work buffer per part, per local element slot
  std::vector<std::vector<Vec<dim>>> part_off_diagonals_;  ///< the same for the nodal blocks' off-diagonals
  std::vector<double> element_values_;                 ///< work buffer, per element
  /// prepare_volumetric_operator's G for four consecutive elements of a part, side by side
  /// (structure of arrays, lane l = element 4 b + l of the part; unused lanes of a part's last
  /// batch all zero): 2^dim points x (2^dim nodes x dim) per element (1.5 KB per hex8), which the
  /// two matrix-vector products of an apply read once each, four elements per SIMD pass. The
  /// sum-factorised form (S_q per point, 576 bytes) costs 3.4x the flops and spent its time in
  /// table-indexed shuffles (BENCHMARKS.md).
  struct VolumetricBatch {
    static constexpr int lanes = 4;
    static constexpr int corners = Element::node_count;
    static constexpr int points = Element::gauss_point_count;
    Lanes4 operator_rows[points][corners * dim];  ///< G_(q, (a, i)), (N s / m)^(1/2)
    int nodes[lanes][corners];  ///< the elements' nodes (unused lanes: lane 0's)
    int count;                  ///< lanes in use, 1 ... 4
  };
  std::vector<std::vector<VolumetricBatch>> volumetric_cache_;  ///< per part, per four local elements
  /// What the force pass reads of four consecutive elements of a part, side by side (lane l =
  /// element 4 b + l of the part; unused lanes of a part's last batch all zero), for the St.
  /// Venant-Kirchhoff law: the pass computes four elements at a time (util/simd.hpp). Built with
  /// the partition (the reference geometry does not change).
  struct ForceBatch {
    static constexpr int lanes = 4;
    static constexpr int corners = Element::node_count;
    static constexpr int points = Element::gauss_point_count;
    Lanes4 inverse_jacobian[points][dim][dim];  ///< J0^-1 = dxi/dX per Gauss point, 1/m
    Lanes4 weighted_volume[points];             ///< w_q det J0_q, m^3 (m^2 in 2D)
    Lanes4 reference[corners][dim];             ///< X of the corners (binary order), m
    int nodes[lanes][corners];                  ///< VTK corner order (unused lanes: lane 0's)
    int elements[lanes];                        ///< element indices (unused lanes: lane 0's)
    bool owned[lanes];                          ///< this part owns the element (its energy)
    int count;                                  ///< lanes in use, 1 ... 4
  };
  std::vector<std::vector<ForceBatch>> force_batches_;  ///< per part, built with partition_
  bool volumetric_cache_ready_ = false;  ///< prepare_volumetric_operator ran on the current partition
};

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
  /// bulk (explicit_integrator.hpp); w_K = 0 leaves the operator bit for bit that of the viscosity.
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

  /// ALE rezone (solver/mesh_smoothing.hpp): the nodes moved from x_old to x_new with the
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

extern template class SvkKernel<2>;
extern template class SvkKernel<3>;
extern template class CellFluidKernel<2>;
extern template class CellFluidKernel<3>;

}  // namespace cellspread
