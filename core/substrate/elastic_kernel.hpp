#pragma once
// The substrate's bulk kernel on Q1 meshes (quad4 / hex8): St. Venant-Kirchhoff (Eq. 30-31) or, as
// an option, the compressible neo-Hookean law with the same Lame constants (SvkMaterial::law,
// substrate/svk_law.hpp), total Lagrangian, full 2^dim-point Gauss integration (no hourglass
// modes). Built once from the reference mesh and then called every step with the nodal positions
// x (m). internal_forces OVERWRITES the caller's span with the nodal internal forces
// f_a = -dPi/dx_a (N; N per metre of depth in 2D, plane strain, see fem/q1.hpp). Determinism and
// the shared element routines: fem/element_assembly.hpp.

#include "fem/element_assembly.hpp"
#include "fem/q1.hpp"
#include "mesh/mesh.hpp"
#include "substrate/substrate_laws.hpp"
#include "util/simd.hpp"
#include "util/thread_partition.hpp"

#include <Eigen/Core>

#include <array>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace cellspread {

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
  /// reference volumes and nodal reference volumes (the threads' split is built on first use).
  /// stiffness_scales: per element s_e = E_e / E (substrate/modulus_profile.hpp), its Lame
  /// constants s_e lambda, s_e mu; empty = 1 everywhere (bit for bit the uniform kernel). Throws
  /// std::invalid_argument for a node index out of range, a Gauss point with det J0 <= 0, or scales
  /// not one finite positive value per element.
  SvkKernel(const Mesh<dim>& reference, const SvkMaterial& material, std::span<const double> stiffness_scales = {});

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
  /// mesh/quality.hpp) and c_p = sqrt(s_e (lambda + 2 mu) / rho) (svk_wave_speed; s_e its
  /// stiffness scale).
  CriticalTimeStep critical_time_step(std::span<const Vec<dim>> x, double density) const;

  /// As critical_time_step without the volumetric part, for a substrate whose lambda part is
  /// Newmark-corrected (a time.scheme with the substrate bulk): min_e l_e / c with c = sqrt(2 mu /
  /// rho), the small-strain wave speed of either law with lambda = 0.
  CriticalTimeStep critical_time_step_without_volumetric(std::span<const Vec<dim>> x, double density) const;
  /// The implicit step's volumetric operator (a time.scheme with the substrate bulk; lambda > 0):
  /// caches at positions x, per Gauss point, S_q = sqrt(w_K lambda w_q det J0_q) D_q J0_q^-T, and
  /// writes the diagonal of w_K K_lambda per node and component over `diagonal` (N s/m; N s/m^2 in
  /// 2D), where
  ///   (K_lambda w)_a = lambda sum_q (D_q : grad_X w) D_q grad_X N_a w_q det J0_q
  /// is the tangent of the forces of the law's lambda part, D its volumetric rate direction
  /// (volumetric_rate_direction in substrate/substrate_laws.hpp): St. Venant-Kirchhoff D = F
  /// (P = lambda tr(E) F, Eq. 31), neo-Hookean D = F^-T (P = lambda ln J F^-T), each without the
  /// geometric term of order the pressure (lambda tr(E) grad_X N_a . grad_X N_b, resp.
  /// -lambda ln J F^-T dF^T F^-T; |tr E|, |ln J| ~ p / lambda): the term of order lambda is kept,
  /// so K_lambda is symmetric positive semidefinite. weight w_K >= 0, s (theta dt:
  /// solver/implicit_kick.hpp). A non-empty `off_diagonal` (sized node_count) also receives the
  /// off-diagonal entries of each node's dim x dim block (fem/nodal_block.hpp: the nodal-block
  /// preconditioner).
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
  /// The per-element stiffness scales s_e (empty: 1 everywhere).
  const std::vector<double>& stiffness_scales() const { return stiffness_scales_; }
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
  /// The one-point pass of any law of SubstrateLawList (the St. Venant-Kirchhoff law has its
  /// batched pass instead).
  template <class Law, bool with_energy>
  double law_force_pass(std::span<const Vec<dim>> x, std::span<Vec<dim>> f);
  template <class Law>
  double law_stored_energy(std::span<const Vec<dim>> x);
  Tensor displacement_gradient(std::span<const Vec<dim>> x, int element, int gauss_point) const;
  /// force_batches_ for the current partition_.
  void build_force_batches();

  SvkMaterial material_;
  std::vector<double> stiffness_scales_;               ///< s_e per element; empty: 1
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

extern template class SvkKernel<2>;
extern template class SvkKernel<3>;

}  // namespace cellspread
