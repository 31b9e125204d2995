#pragma once
// The cell's active nematic director field and its stresses as one force term (Fan & Li,
// Eq. 25-29, 43-46; point physics in cell/director.hpp).
//
// Field. h is a nodal Q1 vector field on the cell (dimensionless), owned by this term and
// advanced in advance() once per step. On the nodes of the anchored faces (the cell's "outer"
// surface, Sec. 2.4: h = n) it is set every step to the outward unit normal of the CURRENT
// surface, the area-weighted mean of the adjacent faces' normals. Initially h is radial
// (Sec. 2.4, radial_director), h = 0 at the centre (the hedgehog's core), optionally linear
// inside a core of radius nematic.core_radius.
//
// Anchoring on the FREE surface only (anchor_free_surface_only, wired by scene/dynamics.cpp
// to TensionTerm::contact_weights whenever the cell has a substrate). Each advance() re-reads
// the faces' contact weights at x^(n+1): a face with weight >= 1/2 (kFreeFaceContactWeight)
// is a contact face and holds no normal; a node is held while at least one of its faces is
// free, to the area-weighted normal of its free faces alone; the contact patch's inner nodes
// evolve by Eq. 26 with the natural (zero-flux) condition. Why: the paper's "h = n on the
// outer layer" is a statement about the cortex against the medium; the cortex pressed on the
// substrate is not normal-anchored (no interface would anchor it: its normal is the
// substrate's). Anchoring it too put a 90-140 deg turn of h across ONE element where the flat
// bottom meets the free surface, so s = -eta lap h ~ eta / h_e^2 grew with refinement (8e4 Pa
// quick mesh, 1.3e5 Pa paper mesh, against a Laplace pressure of 2.9e4 Pa) and inverted a
// contact-line element at 0.09 t0 (quick) / 0.037 t0 (paper). Measured with the free-surface
// anchoring on the quick scene (studies/fig7_9_spreading_quick.toml): element |m| at most
// 6.0e3 Pa to 0.15 t0 (1.3e5 Pa before), worst scaled Jacobian 0.20 there (0.03 before). The
// alternatives were not needed: a smoothed normal (b) keeps the turn, only spreads it over the
// smoothing width, a mesh parameter; a penalty anchoring (c) adds an anchoring strength the
// paper does not give. Without a contact source (no substrate, tests) every face is free:
// the whole outer surface is anchored, as before.
//
// Discretisation (full 2^dim-point Gauss rule on the current configuration):
//   lumped mass  M_a = int N_a dV;  stiffness (K h)_a = int grad(h) grad(N_a) dV;
//   lap(h)_a = -(K h)_a / M_a  (the weak Laplacian with the natural boundary term dropped: on
//   anchored nodes this keeps the flux dh/dn, zero only for the radial initial field);
//   l_a = volume-weighted mean over the adjacent elements of l_e = sum_b v_b (x) grad N_b at
//   the element centre (Eq. 27): exact for any linear velocity field (a rigid spin included)
//   on any element shape, since sum_b x_b (x) grad N_b = 1 at every point;
//   s_a = -eta lap(h)_a (Eq. 25) on the free nodes; on a held node (K h)_a / M_a is the
//   boundary flux over the first layer's volume, not lap(h) (~ 2 eta / (R h_e) along n for the
//   relaxed field x/R, a mesh-dependent normal stress that inverted the quick scene's apex at
//   0.30 t0), so s there is the mass-weighted mean of s over the free corners of its elements
//   (extend_bulk_field_to_anchored_nodes; exact for a linear h).
// Because M lumped and K are those of the discrete free energy
//   F[h] = 1/2 h^T K h + sum_a M_a R(h_a)   (= int 1/2 |grad h|^2 + R(h) dV, m),
// the relaxational part of Eq. 26 is exactly dh_a/dt = -gamma dF/dh_a / M_a, and
// s_a = eta dF_Frank/dh_a / M_a on the free nodes: director_free_energy and its gradient are tested against
// central differences (tests/test_nematic.cpp).
//
// Time step (advance, from t^n to t^(n+1)): lap(h^n) at x^n (computed by the add_forces of
// the step before and reused: one Gauss pass per step saved), l at the midpoint
// x^(n+1/2) = x^(n+1) - dt/2 v^(n+1/2) (where v^(n+1/2) is the exact rate of the drift, so a
// rigid spin gives a skew l and no stretch), h^n on the right-hand side,
//   h^(n+1) = R(w dt) (h^n + dt g^n),  g = -(1 + nu1) d h - nu2 tr(l) h + gamma (lap h - r(h)),
// R the Cayley rotation of the nodal spin w (director.hpp), then the anchored nodes (the set
// of x^(n+1), decided before the update) are reset to the normals at x^(n+1).
//
// Substeps (nematic.max_substeps = K > 1, off by default). The director's explicit diffusion
// limit (below) is then not the step's: step_limits reports K * kSubstepFraction times it
// ("director_diffusion_substepped") and each advance() takes ceil(dt / (kSubstepFraction *
// limit)) forward-Euler substeps (at most K while dt obeys the report), with the step's l,
// anchoring set and Laplacian geometry. Within the step the Laplacian is a fixed linear
// operator (positions x^n), so a substep after the first only evaluates K h again: with the
// Gauss geometry (J^-1, w det J) and M the pass at x^n cached (stiffness_pass_cached_geometry,
// bit for bit what a full pass at x^n gives), or, from kElementMatrixSubsteps
// substeps on, with per-element matrices K_e assembled once per step (one 3x8 by 8x8 product
// per element and substep, from the 36 entries of its upper triangle; equal to round-off, not
// bit for bit).
// Why: on the paper's mesh the fixed printed dt = 1.25e-10 s exceeds this limit once the
// contact-line elements flatten (measured 5.0e-11 s at 0.075 t0, Lagrangian), while the
// mechanical limits stay above dt.
//
// Implicit diffusion (nematic.implicit_diffusion, off by default; excludes substeps). The
// diffusion term of Eq. 26 backward Euler, the rest forward Euler, the spin by the rotation:
//     h* = R (h^n + dt r_0(h^n, l)),   (M + dt gamma K) h^(n+1) = M h*,
// r_0 the rate without spin and without gamma lap h (director_rate_without_spin with lap h = 0),
// K and M those of x^n (the element matrices K_e, as the substeps use), the held nodes' y the
// normals at x^(n+1) (Dirichlet rows). M + dt gamma K is symmetric positive definite on the
// free nodes: conjugate gradients with the Jacobi preconditioner to kDiffusionTolerance, split
// over the team by owner computes (DiffusionPart below), the dot products summed in fixed node
// blocks (solver/deterministic_sum.hpp: the result independent of the thread count).
// Unconditionally stable for the diffusion (the mode of eigenvalue lambda of M^-1 K decays by
// 1 / (1 + dt gamma lambda) per step), first order in dt like the substeps; the iterations grow
// as sqrt(dt / limit) instead of the substeps' dt / limit. R, the Cayley rotation by each node's
// spin, comes before the solve, as in the twin (cell/axisymmetric_nematic_term.hpp has the
// measured reason): applied after it, its node-to-node differences reach s = eta K h / M undamped
// and the stress answers v^(n+1/2) with a stiffness growing like dt; the 3D scene under the fast
// scheme (dt ~ 1e-8 s) then inverted a contact-line element at 0.12 t0.
//
// Stress and forces (add_forces, at x^(n+1) with h^(n+1)): at each Gauss point q,
// h_q = sum_a N_a h_a, s_q = sum_a N_a s_a, sigma_q = nematic_stress(h_q, s_q) (Eq. 25 terms
// 3-5, asymmetric), and f_a = -sum_q sigma_q grad N_a(q) w_q det J_q, i.e.
// f_a,i = -int sigma_ij dN_a/dx_j dV with the full tensor, never its symmetric part. Since
// sum_a x_a (x) grad N_a = 1 at every point, the assembled forces carry no net force and a
// net moment sum_a x_a x f_a = int m dV (Eq. 43): the torque balance the dipole describes.
//
// Energy. The stress of Eq. 25 is not the variational (Ericksen) stress of any energy of x,
// and the active term pumps energy in, so for the mechanical ledger this term is an external
// agent: energy() reports no stored energy and, as external_work, the work its forces have
// done on the nodes, sum over steps of 1/2 (f^n + f^(n+1)) . (x^(n+1) - x^n) (the trapezoid
// that the leapfrog kinetic form 1/2 m v^(n-1/2) . v^(n+1/2) balances exactly at fixed dt).
// The director's own free energy F is available separately.
//
// Stability: "director_diffusion" 2 / (gamma lambda_e), minimised over elements, lambda_e the
// largest eigenvalue of the element's M_e^-1 K_e in the current configuration (a rigorous
// bound of the assembled one on any shape, exact on a grid of cubes: a^2 / (2 gamma); the
// finite-difference a^2 / (2 dim gamma) is 3x low on cubes, yet high on the cube-sphere's flat
// corner elements), and "landau_ginzburg" 2 eps^2 / (gamma (3 max|h|^2 - 1)) (forward Euler on
// the radial rate of r(h); eps^2 / gamma at |h| = 1).
//
// Determinism: element passes write per-element buffers (parallel over elements), nodal sums
// gather them in element order (parallel over nodes; the implicit diffusion's over its
// partition's parts): results do not depend on the thread count, bit for bit.
//
// Batches. The Laplacian, stress and element-matrix passes compute four consecutive elements
// side by side (one SIMD lane each, util/simd.hpp, fem/element_lanes.hpp), each lane the
// element's own arithmetic; the Jacobian's inverse by cofactors. The per-element forms
// (element_forces, element_dipoles, the diffusion bound) use Eigen and agree to round-off.
//
// Rezone: the term itself assumes Lagrangian nodes; after an ALE rezone (cell/rezone.hpp)
// the scene remaps h to the moved nodes (scene/dynamics.cpp, remap_director_after_rezone).
//
// Sources: cell/director_update.cpp (construction, the director update of Eq. 26-29, step limits,
// anchoring, checkpoint state); cell/nematic_stress.cpp (the stress of Eq. 25 and its forces);
// cell/dipole_fields.cpp (the output fields of Eq. 43-46); shared helpers cell/nematic_kernels.hpp.

#include "cell/director.hpp"
#include "cell/director_field.hpp"
#include "fem/element_lanes.hpp"
#include "fem/q1.hpp"
#include "mesh/mesh.hpp"
#include "solver/system.hpp"
#include "util/thread_partition.hpp"

#include <array>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace cellspread {

template <int dim>
class NematicTerm final : public DirectorField<dim> {
 public:
  using Element = Q1<dim>;
  using Tensor = NematicTensor<dim>;
  using NodalVectors = typename Element::NodalVectors;
  using Face = typename Mesh<dim>::Face;

  /// body: index of the cell in the SystemState; reference: its mesh; anchored_faces: the
  /// faces (outward) whose nodes hold h = n (empty: no anchoring, natural boundary);
  /// initial_director: h at t = 0, one per node (anchored nodes are overwritten by the
  /// normals of the reference surface). The initial dipole m0 (Eq. 44) is taken on the
  /// reference configuration. `constants` is the [nematic] section; its max_substeps and
  /// implicit_diffusion are applied as set_max_substeps and set_implicit_diffusion do. Throws
  /// std::invalid_argument for sizes, constants out of range (gamma, epsilon > 0; eta, nu1,
  /// nu2, lambda >= 0), substeps with the implicit diffusion, or an inverted reference element.
  NematicTerm(int body, const Mesh<dim>& reference, std::vector<Face> anchored_faces,
              const NematicParams& constants, std::vector<Vec<dim>> initial_director);

  /// h(x) = (x - center) / max(|x - center|, core_radius), 0 at the centre itself (Sec. 2.4;
  /// core_radius > 0: a linear core, NematicParams::core_radius).
  static std::vector<Vec<dim>> radial_director(std::span<const Vec<dim>> x, const Vec<dim>& center,
                                               double core_radius = 0.0);

  std::string name() const override { return "nematic"; }
  void add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  std::vector<StepLimit> step_limits(const SystemState<dim>& state) const override;
  TermEnergy energy(const SystemState<dim>& state) const override;
  void advance(const SystemState<dim>& state, double dt) override;
  /// "director" (h, dim per node), "initial_dipole" (m0 per element), "work" (1),
  /// "previous_forces", "previous_positions" (dim per node), "has_previous" (1).
  TermStateArrays internal_state() const override;
  void restore_internal_state(const TermStateArrays& arrays) override;

  // ---- the pieces, callable alone (tests, verification, output) ----

  /// Nodal forces of the nematic stress at positions x with the term's director, N (N/m in
  /// 2D), written over f.
  void nematic_forces(std::span<const Vec<dim>> x, std::span<Vec<dim>> f);
  /// The same for a given director h and molecular field s (both nodal).
  void nematic_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h, std::span<const Vec<dim>> s,
                      std::span<Vec<dim>> f);
  /// Nodal forces of element e alone, f_a = -int sigma grad N_a dV, column a (VTK order).
  NodalVectors element_forces(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h,
                              std::span<const Vec<dim>> s, int element) const;
  /// s = -eta lap(h) at every node for positions x and director h, Pa.
  std::vector<Vec<dim>> nodal_molecular_field(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h);
  /// Discrete lap(h) = -(K h)_a / M_a, 1/m^2.
  std::vector<Vec<dim>> nodal_laplacian(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h);
  /// F[h] = 1/2 h^T K h + sum_a M_a R(h_a), m (eta times its first part is the Frank energy, J).
  double director_free_energy(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h);
  /// dF/dh_a = (K h)_a + M_a r(h_a), m^3 per node.
  std::vector<Vec<dim>> director_free_energy_gradient(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h);
  /// Outward unit normals at the anchored nodes (area-weighted over their faces), in the
  /// order of anchored_nodes().
  std::vector<Vec<dim>> anchored_normals(std::span<const Vec<dim>> x) const;

  /// Output at a snapshot: element means of the nematic stress, m, p and cos(theta-bar).
  NematicElementFields<dim> element_fields(const SystemState<dim>& state, NematicAxis axis = NematicAxis::initial) override;
  /// Output at a snapshot: nodal h and s.
  NematicNodalFields<dim> nodal_fields(const SystemState<dim>& state);

  const std::vector<Vec<dim>>& director() const override { return h_; }
  /// Replaces h (one per node); anchored nodes are not reset until the next advance().
  void set_director(std::vector<Vec<dim>> h);
  /// The candidate anchored nodes (the nodes of anchored_faces), sorted.
  const std::vector<int>& anchored_nodes() const { return anchored_nodes_; }
  /// Per face of anchored_faces, its contact weight in [0, 1] at a state (0 free, 1 in
  /// contact), written into the span (TensionTerm::contact_weights).
  using ContactWeightSource = typename DirectorField<dim>::ContactWeightSource;
  /// Anchors only the free surface (see the header comment): from the next advance() on, a
  /// face with contact weight >= kFreeFaceContactWeight holds no normal, and a node is held
  /// to the normal of its free faces while it has one. Without a source every face is free.
  void anchor_free_surface_only(ContactWeightSource contact_weights) override;
  /// A face counts as in contact from this mean contact weight on: the midpoint of the
  /// tension term's transition, where the face's energy is half cortex-medium, half
  /// cortex-substrate.
  static constexpr double kFreeFaceContactWeight = 0.5;
  /// Whether node n was held to the surface normal by the last advance() (the set follows
  /// the contact state; all candidate nodes before the first advance).
  bool is_anchored(int node) const;
  /// Per face of anchored_faces: 1 if free (held to the normal) at the last advance().
  const std::vector<char>& free_faces() const { return face_is_free_; }
  const NematicParams& constants() const { return constants_; }
  /// Director substeps (see the header comment): at most max_substeps per step while dt stays
  /// below the limit step_limits reports. 1 (the default) = one update per step.
  void set_max_substeps(int max_substeps);
  int max_substeps() const { return max_substeps_; }
  /// Substeps the last advance() took.
  int last_substeps() const { return last_substeps_; }
  /// A substep is at most this fraction of the director's own diffusion limit.
  static constexpr double kSubstepFraction = 0.8;
  /// From this many substeps on, the substeps after the first apply per-element matrices K_e
  /// (assembled once per step from the cached geometry) instead of the modal pass: measured on
  /// the paper cell with the passes four elements side by side (BENCHMARKS.md), the
  /// assembly costs 0.24 ms, a substep with K_e 0.16 ms and a cached-geometry one 0.36 ms, so K_e
  /// pays from 3 substeps on (a tie at 2).
  static constexpr int kElementMatrixSubsteps = 3;
  /// Implicit director diffusion (see the header comment; off by default): each advance() takes
  /// the diffusion backward Euler in one linear solve, the other terms of Eq. 26 forward Euler,
  /// and step_limits reports no diffusion limit. Excludes substeps (max_substeps 1).
  void set_implicit_diffusion(bool implicit);
  bool implicit_diffusion() const { return implicit_diffusion_; }
  /// Conjugate-gradient iterations of the last advance()'s diffusion solve (0 without it), and
  /// their total over the advances (solves) since construction.
  int last_diffusion_iterations() const { return last_diffusion_iterations_; }
  long long diffusion_iterations_total() const override { return diffusion_iterations_total_; }
  long long diffusion_solves() const override { return diffusion_solves_; }
  /// The diffusion solve stops at |r| <= kDiffusionTolerance |b| (Euclidean norms over the free
  /// nodes' components, b = M h*): far below the scheme's own O(dt) error. Measured on the paper
  /// scene (studies/fig7_9_paper.toml) to 0.1 t0: 1e-8 against 1e-10 moves h by
  /// at most 6e-8 and A by 1.4e-10 of itself, at 33.0 instead of 42.9 iterations per step.
  static constexpr double kDiffusionTolerance = 1e-8;
  /// More iterations than this fail the run (SimulationFailure).
  static constexpr int kDiffusionMaxIterations = 1000;
  int body() const override { return body_; }
  /// The rezone's remap (cell/director_remap.hpp), defined there.
  void remap_after_rezone(const Mesh<dim>& mesh, std::span<const Vec<dim>> x_old, std::span<const Vec<dim>> x_new) override;
  int element_count() const { return static_cast<int>(elements_.size()); }

 private:
  /// K h and M at (x, h) into stiffness_h_, mass_ (2^dim-point Gauss, deterministic gather).
  void laplacian_pass(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h);
  /// K h into stiffness_h_ at the Gauss geometry the last laplacian_pass cached (its
  /// positions), bit for bit what laplacian_pass gives there; M is left as it is.
  void stiffness_pass_cached_geometry(std::span<const Vec<dim>> h);
  /// Nodal sums of slot_vectors_ in element order (the deterministic gather) into nodal.
  void gather_slot_vectors(std::span<Vec<dim>> nodal) const;
  /// K_e of four elements side by side, its upper triangle (a <= b) column by column: 36 of the
  /// 64 entries of a hex8's (1.2 MB on the paper cell, where the full matrices would not fit L2).
  struct ElementMatrixBatch {
    static constexpr int corners = Element::node_count;
    static constexpr int entries = corners * (corners + 1) / 2;
    Lanes4 upper[entries];  ///< (a, b) at b (b + 1) / 2 + a, m (m^0 in 2D)
  };
  /// K_e = int grad N^T grad N dV per element at the cached Gauss geometry, into element_stiffness_.
  void assemble_element_stiffness_matrices();
  /// K h into stiffness_h_ from element_stiffness_ (the same operator as the modal pass, summed
  /// in another order: equal to round-off).
  void stiffness_pass_element_matrices(std::span<const Vec<dim>> h);
  /// Nodal l at positions x from v: element-centre gradients, volume-weighted nodal means.
  /// Nodal forces of the stress at (h, s) into f; geometry_cached: the Gauss geometry of the
  /// last laplacian_pass is that of x (molecular_field_into(x, ...) just ran).
  void stress_pass(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h, std::span<const Vec<dim>> s,
                   std::span<Vec<dim>> f, bool geometry_cached);
  /// Element forces of the stress with the Gauss geometry geometry_at(q) (J^-1, w det J).
  template <typename GeometryAt>
  NodalVectors stress_forces_of(int element, std::span<const Vec<dim>> h, std::span<const Vec<dim>> s,
                                const GeometryAt& geometry_at) const;
  void velocity_gradient_pass(std::span<const Vec<dim>> x, std::span<const Vec<dim>> v);
  void laplacian_at(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h);
  void molecular_field_into(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h);
  /// Sets the held nodes of a nodal field (h_, or the implicit diffusion's Dirichlet values) to
  /// the normals at x.
  void apply_anchoring(std::span<const Vec<dim>> x, std::vector<Vec<dim>>& field);
  /// Replaces the values of a nodal bulk field at the held nodes by the mean over the free
  /// corners of their elements (the reason in molecular_field_into's body).
  void extend_bulk_field_to_anchored_nodes(std::vector<Vec<dim>>& field) const;
  void anchored_normals_into(std::span<const Vec<dim>> x, std::vector<Vec<dim>>& normals) const;
  std::vector<DipoleMoment<dim>> element_dipoles(std::span<const Vec<dim>> x, std::span<const Vec<dim>> h,
                                                 std::span<const Vec<dim>> s, std::vector<Tensor>* stresses) const;
  void check_nodal(std::span<const Vec<dim>> values, const char* what) const;
  int substep_count(double dt) const;
  /// The implicit diffusion's update of h (advance() with implicit_diffusion_), positions x^(n+1).
  void advance_implicit_diffusion(const SystemState<dim>& state, double dt);
  /// (M + w K) y into product at the free nodes of `part`'s node range, 0 at the held ones (K
  /// from the part's copy of the element matrices; see DiffusionPart).
  void diffusion_operator_part(int part, std::span<const Vec<dim>> y, double weight, std::vector<Vec<dim>>& product);
  /// The diffusion solve's partition and per-part batches for the current team size (built
  /// once per team size), and the part's element matrices copied from element_stiffness_.
  void refresh_diffusion_partition();
  void copy_part_stiffness(int part);
  /// lambda_max(M_e^-1 K_e) of element e at positions x (lumped element masses), 1/m^2.
  double element_diffusion_eigenvalue_bound(std::span<const Vec<dim>> x, int element) const;
  /// R of the polar decomposition F = R U at the centre of element e (F from X to x).
  Tensor element_rotation(std::span<const Vec<dim>> x, int element) const;

  int body_;
  NematicParams constants_;
  std::vector<typename Mesh<dim>::Element> elements_;
  std::vector<Face> anchored_faces_;
  std::vector<int> anchored_nodes_;               ///< sorted, unique
  std::vector<int> anchored_slot_;                ///< per node: index in anchored_nodes_ or -1
  std::array<typename Element::NodalGradients, Element::gauss_point_count> reference_gradients_;
  std::array<typename Element::NodalValues, Element::gauss_point_count> shape_values_;
  std::vector<int> adjacency_offsets_;  ///< node n owns adjacency_slots_[offsets[n] .. offsets[n+1])
  std::vector<int> adjacency_slots_;    ///< element * 2^dim + corner, sorted by element
  std::vector<Vec<dim>> reference_nodes_;  ///< X, m (for the element rotations R of the output)

  std::vector<Vec<dim>> h_;               ///< the director, per node
  std::vector<Vec<dim>> initial_axis_;    ///< unit h(X, 0) per element (mean of its corners)
  std::vector<DipoleMoment<dim>> initial_dipole_;  ///< m0 per element (Eq. 44)
  double work_ = 0.0;                     ///< cumulative work of the forces on the nodes, J
  int max_substeps_ = 1;
  int last_substeps_ = 1;
  bool implicit_diffusion_ = false;
  int last_diffusion_iterations_ = 0;
  long long diffusion_iterations_total_ = 0;
  long long diffusion_solves_ = 0;
  // The diffusion solve's vectors (implicit_diffusion_ only; allocated once).
  std::vector<Vec<dim>> diffusion_rhs_, diffusion_residual_, diffusion_direction_, diffusion_product_;
  std::vector<double> diffusion_diagonal_;
  /// The director's own diffusion limit at the last step_limits (s); sizes the substeps.
  mutable double diffusion_limit_ = std::numeric_limits<double>::infinity();
  bool has_previous_ = false;
  std::vector<Vec<dim>> previous_forces_;
  std::vector<Vec<dim>> previous_positions_;

  // Work buffers (no allocation per step).
  std::vector<Vec<dim>> slot_vectors_;    ///< per slot: (K h) contribution, or forces
  std::vector<double> slot_masses_;       ///< per slot: int N_a dV
  std::vector<Tensor> element_velocity_gradients_;  ///< per element: det J_c l_e
  std::vector<double> element_weights_;   ///< per element: det J_c (centre-point volume / 2^dim)
  std::vector<Vec<dim>> stiffness_h_;     ///< (K h)_a
  std::vector<double> mass_;              ///< M_a
  bool laplacian_cached_ = false;         ///< stiffness_h_, mass_ hold (x^n, h^n) from add_forces
  std::vector<Tensor> nodal_velocity_gradient_;  ///< l_a
  std::vector<Tensor> nodal_rotation_;  ///< the Cayley rotation R(w_a, dt / substeps) of the current step
  std::vector<Vec<dim>> molecular_;       ///< s_a
  std::vector<Vec<dim>> midpoint_;        ///< x^(n+1/2)
  std::vector<Vec<dim>> next_h_;
  std::vector<Vec<dim>> forces_;
  /// The element passes run four consecutive elements side by side (util/simd.hpp, one SIMD
  /// lane each): element first + l in lane l; the last batch's unused lanes repeat lane 0's
  /// nodes (computed, never written).
  struct ElementBatch {
    static constexpr int lanes = 4;
    int nodes[lanes][Element::node_count];  ///< VTK corner order
    int first;                              ///< element of lane 0
    int count;                              ///< lanes in use, 1 ... 4
  };
  std::vector<ElementBatch> batches_;
  /// Batches of `count` elements four by four, lane l of batch b holding element element_of(4 b +
  /// l) (first: 4 b, the local index); the last batch's unused lanes repeat lane 0's nodes.
  template <class ElementOf>
  std::vector<ElementBatch> element_batches(int count, ElementOf element_of) const;
  /// Per batch, from the last laplacian_pass: J^-1 and w det J at each Gauss point at its
  /// positions, reused by the stress pass of the same add_forces and by the director substeps of
  /// the next advance() (2.6 MB on the paper cell; it saves the Jacobian and its inverse at
  /// every point of the later passes).
  struct BatchGeometry {
    LaneTensor<dim> inverse_jacobian[Element::gauss_point_count];  ///< dxi/dx, 1/m
    Lanes4 weighted_volume[Element::gauss_point_count];            ///< w_q det J_q, m^3 (m^2 in 2D)
  };
  std::vector<BatchGeometry> batch_geometry_;
  std::vector<ElementMatrixBatch> element_stiffness_;  ///< K_e per batch (substeps or the implicit diffusion)
  /// The implicit diffusion's conjugate gradients split over the team by owner computes
  /// (util/thread_partition.hpp): part t applies K_e of every element touching its node range,
  /// from its own copy of their matrices into its own slots, and gathers, updates and sums only
  /// its own nodes. Within an iteration no cache line one core writes is then read by the other
  /// but the border nodes' values. Split by element index with a serial gather, every apply's
  /// slots and vectors crossed cores and two threads were slower than one (BENCHMARKS.md).
  struct DiffusionPart {
    std::vector<ElementBatch> batches;            ///< the part's elements four by four; first: local index
    std::vector<int> elements;                    ///< global index of each local element
    std::vector<ElementMatrixBatch> stiffness;    ///< K_e of the part's elements, per batch
    std::vector<Vec<dim>> slots;                  ///< (K y) per local element * 2^dim + corner
  };
  ThreadPartition diffusion_partition_;
  std::vector<DiffusionPart> diffusion_parts_;
  std::vector<Vec<dim>> anchored_normals_;  ///< work buffer of apply_anchoring
  /// Free-surface anchoring: the source of the faces' contact weights (empty: all free), per
  /// anchored face 1 while free, per candidate node 1 while anchored, and the weights' buffer.
  /// All three are functions of the state at the last advance(), never checkpointed.
  ContactWeightSource contact_weights_;
  std::vector<char> face_is_free_;
  std::vector<char> node_is_anchored_;
  std::vector<double> contact_weight_buffer_;
  void update_free_faces(const SystemState<dim>& state);
};

extern template class NematicTerm<2>;
extern template class NematicTerm<3>;

}  // namespace cellspread
