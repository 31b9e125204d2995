#pragma once
// Interface tensions of Fan & Li's triple system (Sec. 2.1 Eq. 1-3; Sec. 2.2.2-2.3.3 Eq. 13,
// 24, 32-42) as one energy-consistent force term: the nodal forces are minus the exact
// gradient of the discrete energy below, so the term stores energy and dissipates none.
//
// Energy (J; J per metre of depth in 2D). With a_q the area vectors of fem/face.hpp (length
// w_q dA, outward), e_up the vertical unit vector (the last coordinate), g_q the gap of the
// quadrature point x_q above the substrate's top surface and w(g) the contact weight,
//   E = sum_{cell outer faces} sum_q { [gamma_cm + (gamma_cs - gamma_cm) w(g_q)] |a_q|
//                                      + (gamma_ms + gamma_actin(X_q, t)) w(g_q) (a_q . e_up) }
//     + gamma_ms sum_{substrate top faces} sum_q |a_q|.
// A cell face carries +gamma_cs where it touches the substrate (w = 1) and +gamma_cm where it
// is free (w = 0): the surface stresses gamma I_S of Eq. 32-33, 38 whose weak form is Eq. 24
// (the variation of gamma |a| is the integral of dN/dx : gamma P, and its divergence
// 2 kappa gamma n of Eq. 42 is the Laplace pressure). The substrate's top carries gamma_ms
// everywhere: the constant part gamma_s I_S of the Gurtin-Murdoch stress, Eq. 34/37. The
// middle term is minus (gamma_ms + gamma_actin) times the substrate area that the contact
// faces cover: a downward face has a_q . e_up = -(projected area). It is the audit's stable
// split ("Which body carries gamma_ms matters for stability", notes/parameter-audit.md):
// every face tension stays positive, and the covered area changes only when the contact line
// moves, so the -gamma_ms acts as the outward pull gamma_ms at the line of Eq. 1-3 rather
// than as a negative tension that would crumple the contact faces.
//
// Contact weight: w(g) = 1 for g <= g_c, 0 for g >= g_c + T, and with u = (g - g_c) / T
//   w = 1 - 3 u^2 + 2 u^3 in between (C1: w' = -6 u (1 - u) / T vanishes at both ends).
// The gap: g_q = x_q . e_up - h(x_q), h the height of the substrate's top surface directly
// below (or above) x_q, read from the CURRENT positions of its "top" faces: the face whose
// horizontal projection contains x_q (TopSurfaceLocator) at the parametric point xi solving
// P X(xi) = P x_q, P the horizontal projection. Its derivative is exact, including the
// dependence of xi on x_q and on the face's nodes Y_a: with s = grad h = J_h^-T dZ/dxi
// (J_h = P dX/dxi) and n = e_up - s,
//   dg/dx_q = n,   dg/dY_a = -N_a(xi) n,
// so that E is exactly conservative (and translation invariant: the two sum to zero). h is
// continuous across the edges between top faces; its slope s is not, which makes E only C0
// there on a non-flat top (on a flat top s = 0 everywhere). A point beyond the substrate's
// edge sees no face: w = 0. Without a substrate body (a free drop) w = 0 everywhere and only
// gamma_cm acts.
//
// Young's balance at a straight 2D contact line (Eq. 1, and Eq. 3 with actin). Let the
// contact face end at the line node R, flat at gap <= g_c (w = 1, w' = 0), and the free face
// leave R at the contact angle theta (measured inside the cell) with its quadrature points
// beyond the band (w = 0). Moving R outward by dx lengthens the contact face by dx (energy
// +gamma_cs dx), covers dx more substrate (energy -(gamma_ms + gamma_actin) dx) and
// lengthens the free face by cos(theta) dx (the face runs from R along (-cos theta, sin theta),
// energy +gamma_cm cos(theta) dx). So
//   dE = (gamma_cs - gamma_ms - gamma_actin + gamma_cm cos theta) dx,
// and the horizontal force on R is gamma_ms + gamma_actin - gamma_cs - gamma_cm cos theta:
// zero exactly when Eq. 3 holds (Eq. 1 for gamma_actin = 0). Its vertical force is
// gamma_cm sin theta, as in the nodal force of Sec. 2.1. (tests/test_tension_term.cpp,
// TensionContactLine.*, checks both.)
//
// E depends on time through gamma_actin(t) alone: at actin_on_time it drops by gamma_actin
// covered_area() with no work done, which an energy ledger must book (see covered_area).
//
// A polarised actin tension (actin_asymmetry a > 0; not in the paper, a step towards a cell that
// crawls) varies across the footprint: gamma_actin(X_q) of actin_tension, X_q the REFERENCE
// position of the point's foot on the substrate's top (TopSurfaceLocator::Foot::material), so
// that E depends on the cell's points relative to the substrate's material. Its gradient adds
// w (a_q . e_up) M^T grad gamma to the point (M = dX_q/dx_q at fixed faces) and minus N_b(xi) times
// that to the foot's face nodes: the forces on the two bodies sum to zero, and the net force on
// the cell, int grad gamma dA over the covered area, is the line integral of gamma_actin n along
// the contact line (TensionTerm.PolarisedActinNetForceIsTheLineIntegralOfItsTension). Its frame
// (centre, radius) follows the cell's footprint (advance), and from actin_turn_time on its front
// points along actin_turn_polarity (a turning cell); each change of E at fixed positions that
// either makes is booked as the active cell's external work.
//
// Elsewhere: the surface Lame constants lambda^S, mu^S of Eq. 35-37 and the surface viscosity
// mu_S of Eq. 33/38 (the paper prints no values; default 0, off) are SurfaceElasticityTerm in
// substrate/surface_elasticity_term.hpp: with the gamma_ms |a_q| of the substrate loop here
// they linearise to Eq. 37. Not implemented: the grad_S gamma (Marangoni) terms of Eq. 33/38,
// which vanish for the uniform tensions here.
//
// Critical steps. The substrate's top under gamma_ms: a string (a membrane in 3D) on the top
// nodes' lumped masses, dt = 2 / sqrt(max_a sum_f 2 gamma_ms |a_f| / (h_f^2 m_a)), additive to the
// substrate's elastic limit (StepLimit::additive): on a fine twin substrate (0.14 um top faces,
// 0.2 um top layer) it is 7.4e-9 s against the shear limit's 9.8e-9 s of an implicit lambda part.
// Capillary waves on the cell's surface, dt = sqrt(rho h^3 / (2 pi gamma_max))
// with rho the cell density, h the smallest current edge of the cell's outer faces and
// gamma_max = max(gamma_cm, gamma_cs, gamma_ms + gamma_actin) (gamma_actin whether on or
// not, so the step does not jump when it switches on). With the cell's viscosity implicit
// (IMEX) and the damped capillary limit (time.scheme "imex_bulk_damped", "fast"), the same wave counted with its viscous damping
// (capillary_wave_critical_step below): 3-4x longer on the paper's cell.
//
// Determinism and cost: forces are computed per face into buffers owned by the term
// (parallel over faces), then gathered per node over its faces in increasing face order
// (parallel over nodes); the gap's reaction on the substrate is added serially in the fixed
// order (cell face, quadrature point). No atomics; results are bitwise independent of the
// number of OpenMP threads. All buffers are sized at construction except the locator's bin
// list, which keeps its capacity and grows only if the top faces spread over more bins.
// The buffers make the const methods use mutable work space: one term object must not be
// called from two threads at once (each call is itself parallel).

#include "fem/face.hpp"
#include "solver/system.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace cellspread {

/// Interface tensions and the contact band (Eq. 1-3, 24, 32-38). All tensions are energies per
/// unit area, N/m = J/m^2.
struct TensionParams {
  double gamma_cm = 0.0;     ///< cell-medium tension on the free faces, N/m; > 0 (Eq. 1-3, 33)
  double gamma_cs = 0.0;     ///< cell-substrate tension on the contact faces, N/m; > 0 (Eq. 1-3, 38)
  double gamma_ms = 0.0;     ///< medium-substrate tension of the substrate's top, N/m; >= 0 (Eq. 1-3, 32, 37)
  double gamma_actin = 0.0;  ///< actin tension added to gamma_ms at the line, N/m; >= 0 (Eq. 2-3)
  /// Time from which gamma_actin acts (the late stage), s; before it gamma_actin(t) = 0 (Eq. 3).
  double actin_on_time = std::numeric_limits<double>::infinity();
  /// Front-rear asymmetry a of the actin tension, in [0, 1] (not in the paper; 0: uniform, Eq. 3):
  /// gamma_actin (1 + a xi) with xi = e_p . (X - c) / R_p clamped to [-1, 1] (actin_tension).
  double actin_asymmetry = 0.0;
  /// Polarity angle phi_p of the front, rad, from +x toward +y (plane strain: cos phi_p alone counts).
  double actin_polarity = 0.0;
  /// A turning cell (not in the paper): from the first frame update at or after this time, s, the
  /// front points along actin_turn_polarity instead (+inf: never).
  double actin_turn_time = std::numeric_limits<double>::infinity();
  double actin_turn_polarity = 0.0;  ///< rad, as actin_polarity
  double contact_gap = 0.0;         ///< g_c: w = 1 for gaps g <= g_c, m
  double contact_transition = 0.0;  ///< T: w falls to 0 over g_c < g < g_c + T, m; > 0
  int quadrature_order = 2;         ///< Gauss points per direction on a face, 1..4
};

/// Throws std::invalid_argument unless gamma_cm, gamma_cs > 0 (every face tension positive),
/// gamma_ms, gamma_actin >= 0, contact_transition > 0, every value finite (actin_on_time may be
/// +inf) and quadrature_order in 1..4.
void validate(const TensionParams& params);

/// The frame of a polarised actin tension: its centre c and radius R_p (m), in the substrate's
/// reference coordinates (horizontal components; the vertical one unused).
template <int dim>
struct ActinFrame {
  Vec<dim> centre = Vec<dim>::Zero();
  double radius = 0.0;  ///< > 0 when the asymmetry is
  bool turned = false;  ///< the front along TensionParams::actin_turn_polarity (a turning cell)
};

/// The actin tension at a point and its gradient in the point's substrate coordinate X.
template <int dim>
struct ActinTension {
  double value = 0.0;                    ///< N/m
  Vec<dim> gradient = Vec<dim>::Zero();  ///< d value / dX, N/m^2 (horizontal)
};

/// The polarity direction e_p = (cos phi_p, sin phi_p[, 0]); in plane strain (cos phi_p, 0).
template <int dim>
inline Vec<dim> polarity_direction(double polarity) {
  Vec<dim> e = Vec<dim>::Zero();
  e[0] = std::cos(polarity);
  if constexpr (dim == 3) e[1] = std::sin(polarity);
  return e;
}

/// The actin tension gamma_actin(X, t) at time t (s) under a cell point whose foot on the
/// substrate's top has the reference position X (m), N/m (Eq. 2-3): the one place its form is set.
/// The paper's is uniform, gamma_actin from actin_on_time on. Polarised (asymmetry a > 0, not in
/// the paper):
///   gamma_actin(X) = gamma_actin (1 + a xi),   xi = clamp(e_p . (X - c) / R_p, -1, 1),
/// linear across the cell's footprint and, on the circle of radius R_p about c, the
/// gamma_actin (1 + a cos(phi - phi_p)) of a cell polarised towards phi_p (2D: gamma_actin (1 +- a)
/// at its front and rear); phi_p is actin_turn_polarity once the frame has turned. Its value lies
/// in [0, (1 + a) gamma_actin] (the capillary step limit's bound) and, at fixed frame, it changes
/// in time only at actin_on_time (the energy ledger books the switch's work
/// there, as -int gamma_actin(X) w dA over the covered substrate). It is a field on the
/// substrate's material, so its energy depends on the cell's points relative to the substrate's
/// and its forces on the two bodies sum to zero: the actin pulls the cell with its reaction on the
/// substrate, as focal adhesions do.
template <int dim>
inline ActinTension<dim> actin_tension(const TensionParams& params, const ActinFrame<dim>& frame, const Vec<dim>& X,
                                       double time) {
  ActinTension<dim> t;
  if (time < params.actin_on_time) return t;
  if (params.actin_asymmetry == 0.0) {
    t.value = params.gamma_actin;  // uniform (Eq. 3)
    return t;
  }
  const Vec<dim> e = polarity_direction<dim>(frame.turned ? params.actin_turn_polarity : params.actin_polarity);
  const double xi = e.dot(X - frame.centre) / frame.radius;
  t.value = params.gamma_actin * (1.0 + params.actin_asymmetry * std::clamp(xi, -1.0, 1.0));
  if (xi > -1.0 && xi < 1.0) t.gradient = (params.gamma_actin * params.actin_asymmetry / frame.radius) * e;
  return t;
}

/// The contact weight w(g) and its derivative dw/dg (1/m).
struct ContactWeight {
  double w = 0.0;
  double dw_dg = 0.0;
};

/// C1 smooth step: w = 1 for g <= g_c, 0 for g >= g_c + T, 1 - 3 u^2 + 2 u^3 with
/// u = (g - g_c) / T between. gap, contact_gap, transition in m (transition > 0).
ContactWeight contact_weight(double gap, double contact_gap, double transition);

/// The gap at which the contact weight is 1/2, m: g_c + T / 2 (the smooth step is symmetric
/// about u = 1/2). Where it is crossed is the contact line between the nodes (observe/contact_line.hpp).
inline double half_contact_weight_gap(double contact_gap, double transition) { return contact_gap + 0.5 * transition; }

/// One quadrature point of a cell face: its energy and the partial derivatives the force needs.
struct PointTension {
  double energy = 0.0;    ///< J (J/m in 2D)
  double d_length = 0.0;  ///< dE/d|a|, N/m
  double d_up = 0.0;      ///< dE/d(a . e_up), N/m
  double d_gap = 0.0;     ///< dE/dg, N (N/m in 2D)
};

/// e = [gamma_cm + (gamma_cs - gamma_cm) w] |a| + gamma_line w (a . e_up), gamma_line =
/// gamma_ms + gamma_actin(t) (N/m); area_length = |a| and area_up = a . e_up in m^2 (m in 2D).
///   de/d|a| = gamma_cm + (gamma_cs - gamma_cm) w,   de/d(a . e_up) = gamma_line w,
///   de/dg   = [(gamma_cs - gamma_cm) |a| + gamma_line (a . e_up)] dw/dg.
PointTension cell_point_tension(const TensionParams& params, double gamma_line, double area_length, double area_up,
                                const ContactWeight& contact);

/// The substrate's top surface at the current positions of its faces, and the face directly
/// below (or above) a point. Faces are binned by their horizontal bounding boxes on a uniform
/// grid over the surface's horizontal extent (N bins for N segments in 2D, ceil(sqrt N)^2 for
/// N quads in 3D); update() rebuilds the bins when any node has moved.
template <int dim>
class TopSurfaceLocator {
 public:
  using Face = typename Mesh<dim>::Face;
  static constexpr int nodes_per_face = Mesh<dim>::nodes_per_face;

  /// The foot of a point on the surface.
  struct Foot {
    int face = -1;  ///< index into the faces; -1 when no face lies below or above the point
    std::array<double, nodes_per_face> shape{};  ///< the face's shape functions N_a(xi) at the foot
    double height = 0.0;                         ///< h = e_up . X(xi), m
    Vec<dim> gap_gradient = Vec<dim>::Zero();    ///< n = dg/dx = e_up - grad h (dimensionless)
    /// With a reference (set_reference): the foot's reference position P X_ref(xi) (vertical 0), m,
    /// and M = d(P X_ref(xi)) / d(P x) at fixed faces, dim x dim with the vertical row and column 0
    /// (P X(xi) = P x gives d xi = J_h^-1 P (dx - sum_a N_a dY_a), so the reference position
    /// moves by M (dx - sum_a N_a dY_a)).
    Vec<dim> material = Vec<dim>::Zero();
    Eigen::Matrix<double, dim, dim> material_jacobian = Eigen::Matrix<double, dim, dim>::Zero();
  };

  /// faces: node indices of the substrate body, outward (upward) oriented.
  explicit TopSurfaceLocator(const std::vector<Face>& faces);

  /// Takes the current positions of the substrate body (all its nodes) and rebuilds the bins
  /// if any node of a face has moved since the last call.
  void update(std::span<const Vec<dim>> x);
  /// The substrate body's reference positions (all its nodes): from then on every foot carries its
  /// reference position and M (Foot::material).
  void set_reference(std::span<const Vec<dim>> reference);
  bool has_reference() const { return !reference_.empty(); }

  /// The first face, in increasing index order among the candidates of the point's bin, whose
  /// horizontal projection contains the point (within 1e-12 of its parametric square: a point
  /// on a shared edge is found in either face, both give the same h). Needs update() first.
  Foot locate(const Vec<dim>& point) const;

  int face_count() const { return static_cast<int>(faces_.size()); }

  /// An upper bound of the height h of every foot locate() can return (the faces' highest
  /// corner, padded for the 1e-12 parametric tolerance and round-off), m; +inf before the
  /// first update() with faces. A point higher than this by more than the contact band needs
  /// no foot: its contact weight is exactly 0.
  double highest_foot() const { return highest_foot_; }

 private:
  bool invert(int face, const Vec<dim>& point, Foot& foot) const;
  int bin_along(int axis, double coordinate) const;  ///< the bin column of a horizontal coordinate
  void rebuild();

  std::vector<std::array<int, nodes_per_face>> faces_;  ///< corners as indices into nodes_
  std::vector<int> nodes_;                              ///< body node of each local node
  std::vector<Vec<dim>> positions_;                     ///< positions at the last rebuild, m
  std::vector<Vec<dim>> reference_;                     ///< reference positions (set_reference), m
  bool built_ = false;
  int bins_per_axis_ = 1;
  std::array<double, dim - 1> lower_{};  ///< horizontal bounding box, m
  std::array<double, dim - 1> upper_{};
  std::array<double, dim - 1> bin_size_{};
  double padding_ = 0.0;                 ///< m, the bounding box's tolerance
  double highest_foot_ = std::numeric_limits<double>::infinity();  ///< m, see highest_foot()
  std::vector<int> bin_offsets_;         ///< bin b holds bin_faces_[bin_offsets_[b] .. [b + 1])
  std::vector<int> bin_faces_;
  std::vector<std::array<int, 2 * (dim - 1)>> face_bins_;  ///< per face: first and last bin per axis
  /// Per face: its corners' horizontal box (lower, upper per axis), widened past the parametric
  /// tolerance, m: a point outside has no foot on the face.
  std::vector<std::array<double, 2 * (dim - 1)>> face_boxes_;
};

/// Critical step of the grid-scale capillary wave on a surface edge of length h (m), tension
/// gamma (N/m), fluid density rho (kg/m^3), s. The wave of wavenumber k = (2 pi)^(1/3) / h has
/// omega^2 = gamma k^3 / rho (capillary waves on deep liquid, Lamb's Hydrodynamics), i.e.
/// 1 / omega = sqrt(rho h^3 / (2 pi gamma)): the step reported without damping (half of
/// leapfrog's 2 / omega; measured on the paper's free drop, the true limit is 1.3-1.6x this).
/// implicit_viscosity mu (Pa s) > 0, when the fluid's viscosity is backward Euler in the kick:
/// the wave is damped at the rate nu k^2 (nu = mu / rho; half the weak-damping rate 2 nu k^2 of
/// a free-surface wave, Lamb's: the discrete wave is damped less than the continuum's), and the
/// step is half of damped_leapfrog_critical_step(omega, nu k^2) (solver/system.hpp), the same
/// margin as without damping; it reduces to 1 / omega as mu -> 0. Measured on the paper's free
/// drop (BENCHMARKS.md, "The damped capillary limit"): the true limit is 1.3-2.3x this step for
/// mu = 1e-4 ... 1e-1 Pa s.
double capillary_wave_critical_step(double density, double edge, double tension, double implicit_viscosity);

/// The interface tensions as a force term (see the header comment for E and its gradient).
template <int dim>
class TensionTerm final : public ForceTerm<dim> {
 public:
  using Face = typename Mesh<dim>::Face;
  static constexpr int nodes_per_face = Mesh<dim>::nodes_per_face;

  /// cell_faces: the cell's "outer" faces (node indices of body cell_body); substrate_faces:
  /// the substrate's "top" faces (body substrate_body), empty with substrate_body = -1 (a
  /// free drop). cell_density rho in kg/m^3 (> 0) sets the capillary step;
  /// implicit_viscosity mu (Pa s, >= 0) counts the damping of the capillary wave in it when the
  /// cell's viscosity is implicit (capillary_wave_critical_step; 0: the undamped step). Throws
  /// std::invalid_argument for invalid params (validate), a negative cell_body, an empty
  /// cell face list, or top faces given without a substrate body (or the reverse).
  /// geometry SurfaceGeometry::revolved (dim 2): the segments are surfaces of revolution about
  /// r = 0 (fem/face.hpp), E in J of the whole revolved surfaces, forces on whole nodal rings;
  /// the covered area is then the disc the contact faces cover, and the -(gamma_ms +
  /// gamma_actin) term its line tension on the contact-line ring of length 2 pi r (Eq. 2-3).
  TensionTerm(int cell_body, std::vector<Face> cell_faces, int substrate_body, std::vector<Face> substrate_faces,
              const TensionParams& params, double cell_density, double implicit_viscosity = 0.0,
              SurfaceGeometry geometry = SurfaceGeometry::planar);

  std::string name() const override { return "interface_tension"; }
  /// Adds -dE/dx to the cell's outer nodes and the substrate's top nodes.
  void add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  /// {"capillary_wave", capillary_wave_critical_step(rho, shortest edge, gamma_max, mu), cell
  /// body, element -1}.
  std::vector<StepLimit> step_limits(const SystemState<dim>& state) const override;
  /// "substrate_surface_tension": the explicit limit gamma_ms |a| of the top faces puts on the
  /// substrate's top nodes (a Gershgorin bound, tension_term.cpp), additive to the substrate's own.
  StepLimit substrate_tension_limit(const SystemState<dim>& state) const;
  /// sum_q |a_q| of top face f at the substrate's positions y, m^2 (m in 2D): its gamma_ms energy
  /// over gamma_ms, and the area its tension limit weighs.
  double top_face_area(const std::vector<Vec<dim>>& y, std::size_t f) const;
  /// stored = E at state.time (gamma_actin(t)), dissipation 0.
  TermEnergy energy(const SystemState<dim>& state) const override;
  /// add_forces and energy in one call: the energy reuses the face energies the force pass
  /// computed (each point's foot on the substrate found once, not twice), bit for bit.
  TermEvaluation add_forces_and_evaluate(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  /// With a polarised actin tension, after each drift: its frame moves to the footprint's
  /// centroid, radius sqrt(A / pi) (3D; A / 2 in plane strain), A the covered area, in the
  /// substrate's reference coordinates; E's change at these positions is the active cell's work,
  /// booked as external work (a cell that keeps its front ahead of it keeps pulling: not a
  /// potential force). No contact: the frame stays. Nothing otherwise.
  void advance(const SystemState<dim>& state, double dt) override;
  /// {"actin_switch": {seen, was_on, work J}}: the switch's bookkeeping (its bins follow x); with
  /// a polarised actin tension also {"actin_frame": {centre (dim), radius m, its work J}}.
  TermStateArrays internal_state() const override;
  void restore_internal_state(const TermStateArrays& arrays) override;

  /// Per cell outer face, the mean of w(g_q) over its quadrature points at the current state
  /// (0 free, 1 in contact), written into `weights` (size cell_faces().size()).
  void contact_weights(const SystemState<dim>& state, std::span<double> weights) const;
  std::vector<double> contact_weights(const SystemState<dim>& state) const;
  /// The substrate area the contact faces cover, -sum_q w(g_q) (a_q . e_up), m^2 (m in 2D):
  /// dE/d(gamma_ms + gamma_actin) at fixed positions, so switching gamma_actin on at
  /// actin_on_time changes E by -gamma_actin covered_area without any work being done.
  /// With weighted_by_actin, each point's area weighted by gamma_actin(x, t) / gamma_actin (0
  /// without actin): the switch's work is -gamma_actin times it.
  double covered_area(const SystemState<dim>& state, bool weighted_by_actin = false) const;
  /// The gap g of a point above the substrate's current top surface, m; +inf without a
  /// substrate or when no top face lies below or above the point.
  double gap(const SystemState<dim>& state, const Vec<dim>& point) const;
  /// The gap of every node of the cell, m (+inf where gap() is, and at nodes off its surface).
  std::vector<double> node_gaps(const SystemState<dim>& state) const;
  /// The gap at which the contact weight is 1/2, m (half_contact_weight_gap of the band).
  double half_weight_gap() const { return half_contact_weight_gap(params_.contact_gap, params_.contact_transition); }

  /// The polarised actin tension's frame (actin_tension), held until set again. Throws
  /// std::invalid_argument for a radius not > 0 while params().actin_asymmetry > 0.
  void set_actin_frame(const ActinFrame<dim>& frame);
  const ActinFrame<dim>& actin_frame() const { return actin_frame_; }

  const TensionParams& params() const { return params_; }
  int cell_body() const { return cell_body_; }
  int substrate_body() const { return substrate_body_; }
  const std::vector<Face>& cell_faces() const { return cell_faces_; }
  const std::vector<Face>& substrate_faces() const { return substrate_faces_; }
  double cell_density() const { return cell_density_; }
  SurfaceGeometry geometry() const { return geometry_; }

 private:
  /// The faces around each node: node i = nodes[i] owns slots[offsets[i] .. offsets[i + 1]),
  /// flat indices face * nodes_per_face + corner in increasing face order.
  struct SurfaceAdjacency {
    std::vector<int> nodes;
    std::vector<int> offsets;
    std::vector<int> slots;
  };
  /// What one cell quadrature point passes to the substrate: force N_a(xi) coefficient on
  /// node a of top face `face`, coefficient = dE/dg n (N; N/m in 2D).
  struct GapLink {
    int face = -1;
    std::array<double, nodes_per_face> shape{};
    Vec<dim> coefficient = Vec<dim>::Zero();
  };

  static SurfaceAdjacency adjacency_of(const std::vector<Face>& faces);
  /// out[node] -= sum of the node's face-corner gradients, in increasing face order (the same
  /// sums for any thread count).
  static void subtract_gathered(const SurfaceAdjacency& adjacency, const std::vector<FaceGradient<dim>>& gradients,
                                std::vector<Vec<dim>>& out);
  void check_state(const SystemState<dim>& state) const;
  void update_locator(const SystemState<dim>& state) const;
  /// What the polarised actin's frame follows: the covered area -sum w (a . e_up) (m^2; m in 2D),
  /// its moment of the feet's reference positions, and, for a next frame, the change of E to it.
  struct Footprint {
    double area = 0.0;
    Vec<dim> moment = Vec<dim>::Zero();
    double frame_change = 0.0;  ///< J (J/m in 2D)
  };
  /// What cell_face computes beside the energy, each when its pointer is set: dE/dx of the
  /// face's corners and its gap links (links[q]), the mean contact weight, the covered area.
  struct FaceOutputs {
    FaceGradient<dim>* gradient = nullptr;
    GapLink* links = nullptr;
    double* weight = nullptr;
    double* covered = nullptr;
    double* actin_covered = nullptr;  ///< the covered area weighted by gamma_actin(x, t) / gamma_actin
    Footprint* footprint = nullptr;                  ///< a polarised actin's footprint sums
    const ActinFrame<dim>* next_frame = nullptr;     ///< with footprint: E's change to this frame
  };
  Footprint footprint(const SystemState<dim>& state, const ActinFrame<dim>* next_frame) const;
  /// Energy of cell face f at time t: line tension gamma_ms + gamma_actin(x, t) at each point.
  double cell_face(const std::vector<Vec<dim>>& x, int f, double time, const FaceOutputs& out) const;
  /// energy() with cell face f's energy given by face_energy(f).
  template <typename FaceEnergy>
  TermEnergy energy_from(const SystemState<dim>& state, const FaceEnergy& face_energy) const;

  int cell_body_;
  int substrate_body_;
  std::vector<Face> cell_faces_;
  std::vector<Face> substrate_faces_;
  TensionParams params_;
  double cell_density_;
  double implicit_viscosity_;  ///< Pa s: the capillary step's damping, 0 = undamped
  SurfaceGeometry geometry_;   ///< planar, or revolved about r = 0 (an axisymmetric scene)
  int points_per_face_;
  int max_cell_node_ = -1;
  int max_substrate_node_ = -1;
  SurfaceAdjacency cell_adjacency_;
  SurfaceAdjacency substrate_adjacency_;
  mutable TopSurfaceLocator<dim> locator_;        // work space: its bins follow the positions
  std::vector<FaceGradient<dim>> cell_gradients_;  // per cell face, work buffer
  std::vector<FaceGradient<dim>> top_gradients_;   // per top face, work buffer
  mutable std::vector<double> top_row_sums_;      // per substrate node, substrate_tension_limit's work buffer
  std::vector<GapLink> links_;                     // per cell face and point, work buffer
  std::vector<double> face_energies_;              // per cell face, from the last add_forces
  // Height above locator_.highest_foot() beyond which a point's contact weight is exactly 0:
  // the band g_c + T, padded for the round-off of g and u (contact_weight), m.
  double no_contact_height_ = 0.0;
  // The actin switch's work (TermEnergy::external_work): whether energy() has been called,
  // whether actin was on at the last call, and the work booked when it came on, J.
  ActinFrame<dim> actin_frame_;  // the polarised actin tension's frame (set_actin_frame)
  double frame_work_ = 0.0;      // J: the frame's moves' work so far (advance)
  mutable bool switch_seen_ = false;
  mutable bool actin_was_on_ = false;
  mutable double switch_work_ = 0.0;
};

}  // namespace cellspread
