#pragma once
// The cell's active nematic director and its stresses in an axisymmetric scene (Fan & Li,
// Eq. 25-29, 43-46; the plane/hex term is cell/nematic_term.hpp, whose header comment this one
// follows point by point). Meridional quad4 in (r, z), r >= 0 the first coordinate, revolved about
// r = 0 with no swirl: h = h_r e_r + h_z e_z (h_theta = 0), nodal Q1, dimensionless. Tensors are
// 3 x 3 with the hoop (theta) component last, as in fem/axisymmetric.hpp. Units as in
// cell/director.hpp; forces in N on whole nodal rings, volumes in m^3 of the revolved body.
//
// Frank energy and Laplacian. grad h of a field without swirl has the meridional block
// d(h_r, h_z)/d(r, z) and the hoop entry (grad h)_thth = h_r / r, so
//   F = int 1/2 |grad h|^2 + R(h) dV,   |grad h|^2 = |grad h_r|^2 + |grad h_z|^2 + (h_r / r)^2,
//   dV = 2 pi r dA,
// whose first variation gives the vector Laplacian without swirl,
//   (lap h)_r = lap(h_r) - h_r / r^2,  (lap h)_z = lap(h_z),  lap f = f_rr + f_r / r + f_zz.
// Discretely (2 x 2 Gauss on the current configuration, weight w_q = 2 pi r_q det J_q):
//   M_a = int N_a dV (lumped);
//   (K h)_a,r = int grad N_a . grad h_r dV + int N_a h_r / r^2 dV   (the hoop block),
//   (K h)_a,z = int grad N_a . grad h_z dV;
//   F[h] = 1/2 h^T K h + sum_a M_a R(h_a),  dF/dh_a = (K h)_a + M_a r(h_a),
//   lap(h)_a = -(K h)_a / M_a,
// exactly the plane term's discrete free energy with the hoop part int N_a N_b / r^2 dV added to
// the r-r block of K. The Gauss points lie inside the elements (r_q > 0): nothing divides by 0.
// The discrete lap is exact (to round-off) at interior nodes, on any mesh, for the fields
// (a r, 0) and (0, b z) whose continuum lap vanishes: the integrands r dN_a/dr det J and
// N_a (a r / r) det J are polynomials of degree <= 2 in each reference variable, which the rule
// integrates exactly, and their sum is int d(r N_a)/dr dA = 0 (tests/test_axisymmetric_nematic.cpp).
//
// The axis. Symmetry makes h_r odd in r: h_r = 0 on the axis, a Dirichlet condition on the nodes
// with R = 0 (node set "axis", or R = 0 exactly), enforced at construction, in set_director and
// after every (sub)step, so those nodes' h_r is 0 exactly at every step. The axis nodes' (K h)_r
// (the quadrature's int N_a^2 / r^2 dV there is finite but meaningless) is never used: lap_r and
// s_r are 0 there. On the axis the velocity gradient of a symmetric flow has l_rz = l_zr = 0
// (dv_r/dz and dv_z/dr are odd in r), which the nodal mean over the elements on one side of the
// axis does not see: the axis nodes take their l with those entries zeroed, so their spin is 0
// and their Cayley rotation the identity. A held (anchored) node on the axis, a pole of the
// surface, takes the normal along z that symmetry demands (its mean normal with n_r dropped).
// Pointwise consistency (measured for h = (r^3 / R^3, (r^2 + z^2) / R^2), lap h = (8 r / R, 6) / R^2,
// at the nodes off the outer surface): on uniform (r, z) grids of 4 x 8, 8 x 16, 16 x 32 cells the
// off-axis error is first order (1.3e-2, 6.4e-3, 3.2e-3 of |lap h|), but the axis nodes' z-component
// is off by 1/6 of it on every grid: the lumped mass of an axis node, M_a = pi dr^2 dz / 3 per unit
// of its column, exceeds its control disc's pi dr^2 dz / 4, so the f_rr part of lap f = 2 f_rr + f_zz
// reads 3/4 of itself there (K is right: it is the flux). On the cube-sphere meridian the error is
// O(1) at the inner square's corner (0.26, 0.24, 0.23 for n = 4, 8, 16), as the plane term's own is
// there (0.29 for lap(x^2 + y^2) on the full disc): the lumped Laplacian is consistent in the weak
// sense only, and the update stays the gradient flow of F. The axis column's volume share is O(dr),
// so the stresses' integrals feel the axis' error at that order.
//
// Velocity gradient (Eq. 27), 3 x 3 with theta last: the meridional block l_ij = dv_i/dx_j
// (i, j in r, z) and the hoop entry l_thth = v_r / r; d = sym(l), tr(l) = dv_r/dr + dv_z/dz +
// v_r / r, the spin w = skew(l) only in the meridional plane (w_rz). Per element at its centre
// (l = sum_b v_b (x) grad N_b, l_thth = v_r(c) / r(c), both exact for a linear velocity field),
// per node the mean over its elements weighted by the centre-point revolved volumes
// 2 pi r_c det J_c.
//
// Director update (Eq. 26 with Eq. 29, as the plane term): from t^n to t^(n+1), lap(h^n) at x^n,
// l at x^(n+1/2) = x^(n+1) - dt/2 v^(n+1/2),
//   h^(n+1) = R(w dt) (h^n + dt g^n),
//   g = -(1 + nu1) d h - nu2 tr(l) h + gamma (lap h - r(h))   (d h uses the meridional block of
//       d alone: d_rtheta = d_ztheta = 0 and h_theta = 0; tr(l) includes v_r / r),
// R the 2 x 2 Cayley rotation of w_rz, then the held nodes (those of the anchored faces free at
// x^(n+1), exactly the plane term's rule with its contact-weight source) are set to the outward
// unit normals of the current meridional boundary: at a node, the mean of its faces' normals
// weighted by their revolved areas pi (r_a + r_b) |x_b - x_a| (the 3D term's area weights on the
// surface of revolution); then h_r = 0 on the axis. The molecular field s = -eta lap h (Eq. 25)
// on the free nodes; on a held node the mean of s over the free corners of its elements
// (weighted by their corner masses), as the plane term's extend_bulk_field_to_anchored_nodes;
// s_r = 0 on the axis.
//
// Substeps (nematic.max_substeps = K > 1): as the plane term, step_limits reports
// "director_diffusion_substepped" = K kSubstepFraction times the diffusion limit and advance()
// takes ceil(dt / (kSubstepFraction limit)) substeps with the step's l, anchoring set and the
// element matrices of x^n (assembled once per step; every substep applies them, so K substeps of
// dt / K equal K plain steps of dt / K at fixed positions bit for bit).
// Implicit diffusion (nematic.implicit_diffusion): backward Euler in the diffusion with the
// rotation inside it,
//   h* = R (h^n + dt r_0(h^n, l)),   (M + dt gamma K) h^(n+1) = M h*,
// K with its hoop block, the held nodes and the axis nodes' r-components Dirichlet rows; conjugate
// gradients (solver/conjugate_gradients.hpp) with the Jacobi preconditioner to
// kDiffusionTolerance, serial. Why R before the solve (the plane and hex term,
// cell/director_update.cpp, does the same): applied after it, h^(n+1) = R y, the Cayley rotation of each node's own spin differs from node
// to node, and applied after the solve those differences reach s = eta K h / M undamped. The
// stress of h^(n+1) then answers v^(n+1/2) through w dt: an explicit stiffness of the velocity,
// growing like dt, which the leapfrog cannot hold at the twin's steps. Measured on
// studies/fig7_9_twin_director.toml (k = 1, safety 0.95, dt = 1.35e-8 s, t = 0.105 t0): the
// largest eigenvalue of -M^-1 df_nematic/dv^(n+1/2) was 1.67e9 1/s (dt times it 22; 1.5e7 at
// 0.05 t0), the step map's (finite differences of one whole step) had a sign-flipping velocity
// mode of |z| = 1.052 at the contact layer (r = 2.8 um), and the run inverted an element at
// 0.125 t0. Rotated first, that eigenvalue is 2.3e6 1/s and saturates in dt (4.1e-8 s: 2.5e6),
// the mode is gone, and the run goes to 0.8 t0 at the substrate's acoustic step. The splitting is
// first order either way; at explicit steps (dt gamma lambda_max << 1) the two orders agree to
// O(dt^2 gamma lambda |w|) (tests/test_axisymmetric_nematic.cpp checks the residual of the system
// above).
//
// Stress and forces (Eq. 25 terms 3-5). At each Gauss point h_q = sum_a N_a h_a, s_q likewise,
// sigma_q = nematic_stress<3>((h_r, h_z, 0), (s_r, s_z, 0)) (the full asymmetric tensor), and
//   f_a,r = -int (sigma_rr dN_a/dr + sigma_rz dN_a/dz + sigma_thth N_a / r) dV,
//   f_a,z = -int (sigma_zr dN_a/dr + sigma_zz dN_a/dz) dV,
// i.e. f_a = -int sigma : grad(N_a e_i) dV with grad(N_a e_r)_thth = N_a / r. sigma_thth =
// lambda h_th s_th - xi h_th^2 is 0 here (h_theta = s_theta = 0: (lap h)_theta = 0 without swirl):
// kept in the sum, it stays for a law with a hoop part. Sum_a f_a,z = 0 exactly (partition of
// unity); the radial ring forces carry no net force by symmetry.
//
// Dipole and order parameter (Eq. 43-46). In the right-handed basis (e_r, e_theta, e_z), with
// sigma_rtheta = sigma_thetar = sigma_ztheta = sigma_thetaz = 0,
//   m = e_ijk sigma_jk e_i = (sigma_thetaz - sigma_ztheta) e_r + (sigma_zr - sigma_rz) e_theta
//       + (sigma_rtheta - sigma_thetar) e_z = (sigma_zr - sigma_rz) e_theta:
// azimuthal, m_theta = sigma_zr - sigma_rz (azimuthal_dipole_moment). NOTE the sign: it is MINUS
// the plane term's m_3 = sigma_12 - sigma_21 of the (r, z) plane read as (x, y), whose normal
// e_r x e_z is -e_theta. DipoleMoment<2>'s one component holds m_theta. p = m - R m0 (Eq. 44) is
// azimuthal too: R, the element's rotation (polar decomposition of the meridional deformation
// gradient at its centre; the hoop stretch r / R > 0 is its own stretch), turns about e_theta
// and leaves an azimuthal axial vector unchanged, so p_theta = m_theta - m0_theta. The material
// axis n = R n0 (or h / |h| now) lies in the meridional plane. Hence the continuum statement: for
// an axisymmetric field without swirl, cos theta-bar = (p / |p|) . n (Eq. 46) VANISHES
// IDENTICALLY, since p is along e_theta and n is normal to it; the orientation order of the 3D
// paper has no content in this twin (only its |p| does). element_fields computes it honestly as
// orientation_order<3>(p, n) of p = (0, 0, p_theta) and n = (n_r, n_z, 0) in 3D components (theta
// last), so it comes out 0 to round-off, not set to 0 (0 also where p = 0, as in 3D).
//
// Energy: as the plane term, no stored energy (Eq. 25's stress is not variational); external_work
// the trapezoid sum of the forces' work on the nodes, 1/2 (f^n + f^(n+1)) . (x^(n+1) - x^n).
//
// Step limits (the plane term's names and formulas where they apply):
//   landau_ginzburg: 2 eps^2 / (gamma max(3 max|h|^2 - 1, 2)) (forward Euler on r(h));
//   director_diffusion: min_e 2 / (gamma lambda_e), lambda_e = max(lambda_z, lambda_r):
//     lambda_z = lambda_max(M_e^-1/2 K_e^grad M_e^-1/2) over the four corners,
//     lambda_r = lambda_max(M_e^-1/2 (K_e^grad + K_e^hoop) M_e^-1/2) restricted to the element's
//     corners off the axis (its principal submatrix: the axis' h_r is no unknown),
//   M_e the element's corner masses. A rigorous bound of forward Euler's 2 / (gamma lambda_max(
//   M^-1 K)) on the constrained space (h^T K h = sum_e h_e^T K_e h_e <= max_e lambda_e h^T M h,
//   M_a >= M_e,a), the hoop term included: next to the axis (N_b ~ r / dr) K^hoop is of the size
//   of K^grad, far from it 1 / r^2 << 1 / dr^2. Counting the axis corners' r-components would
//   take in their quadrature entries int N_a^2 / r^2 dV ~ 1 / r_q^2 and cut the limit for nothing.
//   Measured: 0.66 of the assembled operator's exact 2 / (gamma lambda_max) on a jittered n = 4
//   meridian (tests/test_axisymmetric_nematic.cpp); on the paper's meridian (n = 10, L = 5) it is
//   3.48e-10 s, set by a flat shell element at the inner square's corner (r = 1.8 um), within 0.2 %
//   of the plane term's limit on the same mesh: the hoop block does not bind there.
//
// Serial, in element order: results do not depend on the thread count. The element matrices
// (K^grad, K^hoop, corner masses, 4 x 4 each) are assembled once per configuration and applied
// for every K h of it (add_forces, the substeps, the implicit solve).
//
// Rezone: the term assumes Lagrangian nodes; after an ALE rezone of the twin's cell (cell/rezone.hpp)
// its director is carried to the moved nodes by remap_director_after_rezone below (the plane one of
// cell/director_remap.hpp takes a NematicTerm).

#include "cell/director.hpp"
#include "cell/nematic_term.hpp"
#include "fem/q1.hpp"
#include "mesh/mesh.hpp"
#include "params/parameters.hpp"
#include "solver/system.hpp"

#include <Eigen/Core>

#include <limits>
#include <span>
#include <string>
#include <vector>

namespace cellspread {

/// 3 x 3 tensors of the axisymmetric twin, components (r, z, theta): theta last.
using AxisymmetricTensor = Eigen::Matrix3d;

/// Eq. 25, terms 3-5, of a director and molecular field without swirl, h = (h_r, h_z, 0),
/// s = (s_r, s_z, 0): nematic_stress<3> of those, Pa (sigma_thth = 0, no rtheta/ztheta parts).
inline AxisymmetricTensor axisymmetric_nematic_stress(const Vec<2>& h, const Vec<2>& s, const NematicParams& c) {
  return nematic_stress<3>(DirectorVector<3>(h[0], h[1], 0.0), DirectorVector<3>(s[0], s[1], 0.0), c);
}

/// Eq. 43 without swirl: m = m_theta e_theta, m_theta = sigma_zr - sigma_rz, Pa (the header
/// comment's derivation; theta-last components, sigma(1, 0) = sigma_zr).
inline double azimuthal_dipole_moment(const AxisymmetricTensor& sigma) { return sigma(1, 0) - sigma(0, 1); }

/// Eq. 46 for an azimuthal p = p_theta e_theta and a meridional axis n = (n_r, n_z): computed as
/// orientation_order<3>((0, 0, p_theta), (n_r, n_z, 0)) in theta-last 3D components, which is
/// identically 0 (p is normal to the meridional plane), 0 also where p = 0 or n = 0.
inline double axisymmetric_orientation_order(double p_theta, const Vec<2>& n) {
  return orientation_order<3>(DipoleMoment<3>(0.0, 0.0, p_theta), DirectorVector<3>(n[0], n[1], 0.0));
}

/// Eq. 26 with Eq. 29 minus the spin part, without swirl, 1/s:
///   gamma (lap h - r(h)) - (1 + nu1) d h - nu2 tr(l) h,
/// d = sym(meridional l) (d_rtheta = d_ztheta = 0 and h_theta = 0), tr(l) = tr(meridional l) +
/// hoop_rate, hoop_rate = l_thth = v_r / r (1/s); laplacian_h the (r, z) components of lap h.
inline Vec<2> axisymmetric_director_rate_without_spin(const Vec<2>& h, const Vec<2>& laplacian_h,
                                                      const Eigen::Matrix2d& meridional_l, double hoop_rate,
                                                      const NematicParams& c) {
  const Eigen::Matrix2d d = 0.5 * (meridional_l + meridional_l.transpose());
  return c.gamma * (laplacian_h - landau_ginzburg_force<2>(h, c.epsilon)) - (1.0 + c.nu1) * (d * h) -
         (c.nu2 * (meridional_l.trace() + hoop_rate)) * h;
}

class AxisymmetricNematicTerm final : public DirectorField<2> {
 public:
  using Face = Mesh<2>::Face;
  using ElementMatrix = Eigen::Matrix4d;
  /// Per face of anchored_faces, its contact weight in [0, 1] (NematicTerm's type).
  using ContactWeightSource = NematicTerm<2>::ContactWeightSource;

  /// body: the cell in the SystemState; reference: its meridional mesh (R >= 0, counter-clockwise
  /// quads); anchored_faces: the outer faces (outward) whose nodes hold h = n (empty: natural
  /// boundary); initial_director: h at t = 0 per node (held nodes overwritten by the reference
  /// normals, axis nodes' h_r by 0). The axis nodes are node set "axis" and every node at R = 0.
  /// m0 (Eq. 44) on the reference. params' max_substeps and implicit_diffusion are applied.
  /// Throws std::invalid_argument as NematicTerm does, and for a node at R < 0 or an element with
  /// r <= 0 or det J <= 0 at a Gauss point.
  AxisymmetricNematicTerm(int body, const Mesh<2>& reference, std::vector<Face> anchored_faces,
                          const NematicParams& params, std::vector<Vec<2>> initial_director);

  /// NematicTerm<2>::radial_director, h = (x - c) / |x - c|, for a centre ON the axis (c_r = 0:
  /// the hedgehog of a revolved cell; elsewhere the field would not be axisymmetric). Throws
  /// std::invalid_argument for c_r != 0.
  static std::vector<Vec<2>> radial_director(std::span<const Vec<2>> x, const Vec<2>& center,
                                             double core_radius = 0.0);

  std::string name() const override { return "nematic_axisymmetric"; }
  void add_forces(const SystemState<2>& state, BodyForces<2>& forces) override;
  std::vector<StepLimit> step_limits(const SystemState<2>& state) const override;
  TermEnergy energy(const SystemState<2>& state) const override;
  void advance(const SystemState<2>& state, double dt) override;
  /// "director" (2 per node), "initial_dipole" (m0_theta per element), "work" (1),
  /// "previous_forces", "previous_positions" (2 per node), "has_previous" (1), "diffusion_limit" (1).
  TermStateArrays internal_state() const override;
  void restore_internal_state(const TermStateArrays& arrays) override;

  // ---- the pieces, callable alone (tests, verification, output) ----

  /// Nodal forces f_a = -int sigma : grad(N_a e_i) dV of given nodal h and s at positions x, N,
  /// written over f.
  void nematic_forces(std::span<const Vec<2>> x, std::span<const Vec<2>> h, std::span<const Vec<2>> s,
                      std::span<Vec<2>> f) const;
  /// s = -eta lap(h) per node at (x, h) (held nodes extended, s_r = 0 on the axis), Pa.
  std::vector<Vec<2>> nodal_molecular_field(std::span<const Vec<2>> x, std::span<const Vec<2>> h);
  /// lap(h)_a = -(K h)_a / M_a, 1/m^2; its r-component 0 on the axis (Dirichlet).
  std::vector<Vec<2>> nodal_laplacian(std::span<const Vec<2>> x, std::span<const Vec<2>> h);
  /// F[h] = 1/2 h^T K h + sum_a M_a R(h_a) of the given h (axis h_r as given), m (eta times its
  /// first part is the Frank energy of the revolved body, J).
  double director_free_energy(std::span<const Vec<2>> x, std::span<const Vec<2>> h);
  /// dF/dh_a = (K h)_a + M_a r(h_a), m per node (every component, the axis' included).
  std::vector<Vec<2>> director_free_energy_gradient(std::span<const Vec<2>> x, std::span<const Vec<2>> h);
  /// Lumped masses M_a = int N_a dV at positions x, m^3.
  std::vector<double> lumped_masses(std::span<const Vec<2>> x);
  /// Outward unit normals at the anchored nodes (revolved-area weighted, along z on the axis),
  /// in the order of anchored_nodes().
  std::vector<Vec<2>> anchored_normals(std::span<const Vec<2>> x) const;
  /// The full 3 x 3 element-mean stress (theta last) of the term's h at a state, Pa.
  std::vector<AxisymmetricTensor> element_stresses(const SystemState<2>& state);

  /// Output at a snapshot: element means (revolved-volume weighted) of the meridional block of the
  /// nematic stress, m_theta, p_theta and cos theta-bar (0 to round-off: the header comment).
  NematicElementFields<2> element_fields(const SystemState<2>& state, NematicAxis axis = NematicAxis::initial) override;
  /// Output at a snapshot: nodal h and s.
  NematicNodalFields<2> nodal_fields(const SystemState<2>& state);

  const std::vector<Vec<2>>& director() const override { return h_; }
  /// Replaces h (one per node); h_r is set to 0 on the axis at once, held nodes at the next advance().
  void set_director(std::vector<Vec<2>> h);
  /// The candidate anchored nodes (the nodes of anchored_faces), sorted.
  const std::vector<int>& anchored_nodes() const { return anchored_nodes_; }
  /// The nodes on the axis (h_r = 0), sorted.
  const std::vector<int>& axis_nodes() const { return axis_nodes_; }
  bool is_on_axis(int node) const { return on_axis_[node] != 0; }
  /// NematicTerm<2>::anchor_free_surface_only: from the next advance() on, a face with contact
  /// weight >= kFreeFaceContactWeight holds no normal.
  void anchor_free_surface_only(ContactWeightSource contact_weights) override;
  static constexpr double kFreeFaceContactWeight = NematicTerm<2>::kFreeFaceContactWeight;
  bool is_anchored(int node) const;
  const std::vector<char>& free_faces() const { return face_is_free_; }
  const NematicParams& constants() const { return constants_; }
  void set_max_substeps(int max_substeps);
  int max_substeps() const { return max_substeps_; }
  int last_substeps() const { return last_substeps_; }
  static constexpr double kSubstepFraction = NematicTerm<2>::kSubstepFraction;
  void set_implicit_diffusion(bool implicit);
  bool implicit_diffusion() const { return implicit_diffusion_; }
  int last_diffusion_iterations() const { return last_diffusion_iterations_; }
  long long diffusion_iterations_total() const override { return diffusion_iterations_total_; }
  long long diffusion_solves() const override { return diffusion_solves_; }
  static constexpr double kDiffusionTolerance = NematicTerm<2>::kDiffusionTolerance;
  static constexpr int kDiffusionMaxIterations = NematicTerm<2>::kDiffusionMaxIterations;
  int body() const override { return body_; }
  /// remap_director_after_rezone (below) on this term.
  void remap_after_rezone(const Mesh<2>& mesh, std::span<const Vec<2>> x_old, std::span<const Vec<2>> x_new) override;
  int element_count() const { return static_cast<int>(elements_.size()); }

 private:
  /// One element's diffusion operator at one configuration.
  struct ElementOperator {
    ElementMatrix gradient;  ///< int grad N_a . grad N_b dV, m
    ElementMatrix hoop;      ///< int N_a N_b / r^2 dV, m
    Eigen::Vector4d masses;  ///< int N_a dV, m^3
  };

  /// The element operators at x into operators_ (serial, element order).
  void assemble_operators(std::span<const Vec<2>> x);
  /// K h and M into stiffness_h_, mass_ from operators_.
  void apply_stiffness(std::span<const Vec<2>> h);
  /// assemble_operators(x) then apply_stiffness(h); clears the step cache.
  void laplacian_at(std::span<const Vec<2>> x, std::span<const Vec<2>> h);
  /// s into molecular_ from stiffness_h_ and mass_ (the buffers of (x, h)).
  void molecular_field_from_buffers();
  void extend_bulk_field_to_anchored_nodes(std::vector<Vec<2>>& field) const;
  void velocity_gradient_pass(std::span<const Vec<2>> x, std::span<const Vec<2>> v);
  void anchored_normals_into(std::span<const Vec<2>> x, std::vector<Vec<2>>& normals) const;
  void apply_anchoring(std::span<const Vec<2>> x, std::vector<Vec<2>>& field);
  void enforce_axis(std::vector<Vec<2>>& field) const;
  void update_free_faces(const SystemState<2>& state);
  std::vector<double> element_dipoles(std::span<const Vec<2>> x, std::span<const Vec<2>> h,
                                      std::span<const Vec<2>> s, std::vector<AxisymmetricTensor>* stresses) const;
  Eigen::Matrix2d element_rotation(std::span<const Vec<2>> x, int element) const;
  double element_diffusion_eigenvalue_bound(std::span<const Vec<2>> x, int element) const;
  int substep_count(double dt) const;
  void advance_implicit_diffusion(const SystemState<2>& state, double dt);
  /// (M + weight K) y at the free components, 0 at the Dirichlet ones.
  void diffusion_operator(std::span<const Vec<2>> y, double weight, std::vector<Vec<2>>& product);
  void check_nodal(std::size_t size, const char* what) const;

  int body_;
  NematicParams constants_;
  std::vector<Mesh<2>::Element> elements_;
  std::vector<Vec<2>> reference_nodes_;
  std::vector<Face> anchored_faces_;
  std::vector<int> anchored_nodes_;  ///< sorted, unique
  std::vector<int> anchored_slot_;   ///< per node: index in anchored_nodes_ or -1
  std::vector<int> axis_nodes_;      ///< sorted
  std::vector<char> on_axis_;        ///< per node
  std::vector<int> adjacency_offsets_;  ///< node n's (element, corner) slots: [offsets[n], offsets[n+1])
  std::vector<int> adjacency_slots_;    ///< element * 4 + corner, in element order

  std::vector<Vec<2>> h_;
  std::vector<Vec<2>> initial_axis_;   ///< unit mean h(X, 0) per element
  std::vector<double> initial_dipole_;  ///< m0_theta per element (Eq. 44), Pa
  double work_ = 0.0;
  int max_substeps_ = 1;
  int last_substeps_ = 1;
  bool implicit_diffusion_ = false;
  int last_diffusion_iterations_ = 0;
  long long diffusion_iterations_total_ = 0;
  long long diffusion_solves_ = 0;
  mutable double diffusion_limit_ = std::numeric_limits<double>::infinity();
  bool has_previous_ = false;
  std::vector<Vec<2>> previous_forces_;
  std::vector<Vec<2>> previous_positions_;

  // Work buffers (sized at construction).
  std::vector<ElementOperator> operators_;
  std::vector<Vec<2>> stiffness_h_;   ///< (K h)_a
  std::vector<double> mass_;          ///< M_a
  bool laplacian_cached_ = false;     ///< operators_, stiffness_h_, mass_ hold (x^n, h^n) from add_forces
  std::vector<Eigen::Matrix2d> nodal_velocity_gradient_;  ///< meridional l_a, 1/s
  std::vector<double> nodal_hoop_rate_;                   ///< (v_r / r)_a, 1/s
  std::vector<double> velocity_gradient_weights_;         ///< per node: the sum of its elements' weights, m^3
  std::vector<Eigen::Matrix2d> nodal_rotation_;
  std::vector<Vec<2>> molecular_;
  std::vector<Vec<2>> midpoint_;
  std::vector<Vec<2>> next_h_;
  std::vector<Vec<2>> forces_;
  std::vector<Vec<2>> anchored_normals_;
  std::vector<Vec<2>> diffusion_rhs_, diffusion_residual_, diffusion_direction_, diffusion_product_;
  std::vector<Vec<2>> diffusion_diagonal_;  ///< per component, M_a + w K_aa
  std::vector<Vec<2>> free_components_;     ///< per component 1 (an unknown of the solve) or 0 (Dirichlet)
  ContactWeightSource contact_weights_;
  std::vector<char> face_is_free_;
  std::vector<char> node_is_anchored_;
  std::vector<double> contact_weight_buffer_;
};

/// Carries the twin's director through an ALE rezone, as cell/director_remap.hpp does for the plane
/// term: h_a <- h_a + G_a (x_new,a - x_old,a), G_a the mean over the node's elements of the meridional
/// grad h at the element centre on the old mesh, weighted by the centre-point revolved volumes
/// 2 pi r_c det J_c (exact for a linear h); then h_r = 0 on the axis again (set_director).
void remap_director_after_rezone(AxisymmetricNematicTerm& nematic, const Mesh<2>& mesh, std::span<const Vec<2>> x_old,
                                 std::span<const Vec<2>> x_new);

}  // namespace cellspread
