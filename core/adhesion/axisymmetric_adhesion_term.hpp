#pragma once
// The cell-substrate adhesion of an axisymmetric scene (Fan & Li, Sec. 2.2.1, Eq. 6-12, in the
// exact surface form of adhesion/surface_energy_kernel.hpp) between SURFACES OF REVOLUTION: the
// cell's "outer" and the substrate's "top" segments of meridional (r, z) meshes, r >= 0,
// revolved about r = 0. Forces are N on whole nodal rings, the energy J of the whole revolved
// bodies. The plane-strain kernel K2 of the 2D AdhesionTerm is the wrong reduction here: a
// ring is not an infinite line, and near the axis the two differ at leading order.
//
// Reduction to ring pairs. Each quadrature point q of a segment (order-point Gauss rule,
// position (r, z), planar area vector a = w n dl = (a_r, a_z) from face_point<2>) stands for
// the ring it sweeps: at azimuth phi its points are (r cos phi, r sin phi, z), its surface
// element da = r dphi dl and its normal n = (n_r cos phi, n_r sin phi, n_z), so that
// n da = (a_r cos phi, a_r sin phi, a_z) r dphi. Two rings q1 (cell) and q2 (substrate) add to
// Pi = b1 b2 Int Int (n1 . n2) K_c(|x2 - x1|) da1 da2 (the 3D cutoff kernel K_c,
// CutoffSurfaceKernel<3>)
//     E_12 = b1 b2 r1 r2 Int_0^2pi Int_0^2pi K_c(s) (a1_r a2_r cos(phi2 - phi1) + a1_z a2_z) dphi1 dphi2,
//     s^2 = r1^2 + r2^2 - 2 r1 r2 cos(phi2 - phi1) + (z2 - z1)^2,
// whose integrand depends on phi = phi2 - phi1 alone: the phi1 integral gives 2 pi,
//     E_12 = 2 pi b1 b2 (a1_r a2_r W + a1_z a2_z V),
//     W = r1 r2 Int_0^2pi K_c(s(phi)) cos(phi) dphi,   V = r1 r2 Int_0^2pi K_c(s(phi)) dphi,
// and Pi = sum_q1 sum_q2 E_12. With the chord c = 2 sqrt(r1 r2) sin(phi/2),
//     s^2 = s_min^2 + c^2,   s_min^2 = (r1 - r2)^2 + (z2 - z1)^2,
// so the meridional distance s_min bounds every distance between the two rings from below:
// points farther apart than rc in the (r, z) plane never interact, and PairSearch<2> over
// the segments is a valid prefilter. The integrand is even in phi; only phi with s < rc counts.
//
// The azimuthal rule (RingPairQuadrature). Far from the axis (r >> s_min) K_c(s(phi)) is a
// peak of width s_min / r at phi = 0; near the axis, or for rings of radius below rc, the range
// covers the whole ring and the integrand is smooth. With P = r1 r2, Q = s_min^2 and the chord
// c_max = sqrt(rc^2 - Q) at which s = rc, Int_0^pi is taken in two parts:
//   1. chords 0 <= c <= c_a = min(c_max, sqrt(P)) (phi <= pi/3) with c = s_min sinh(t),
//      t in [0, asinh(c_a / s_min)], kChordPoints Gauss-Legendre nodes: s = s_min cosh(t),
//      dphi = 2 s dt / sqrt(4P - c^2), cos(phi) = 1 - c^2 / (2P). The map flattens the peak and
//      moves the singularities of K_c(s(c)) at c = +-i s_min (the poles of K and the branch
//      point of the shifted-force term's s) to t = +-i pi/2, away from the interval; the chord
//      factor stays smooth (c <= sqrt(P), half the chord 2 sqrt(P) at which it is singular);
//   2. if c_max > sqrt(P): pi/3 <= phi <= phi_end = 2 asin(min(1, c_max / (2 sqrt(P)))) in phi
//      itself, kAnglePoints nodes: s >= sqrt(Q + P) there, smooth. phi_end = pi (the whole ring
//      in range) near the axis.
// The range ends where K_c vanishes with its slope, so no kink lies inside either part. The
// rule is smooth in (P, Q) except where c_max crosses sqrt(P) (part 2 appears with zero length)
// or 2 sqrt(P) (phi_end reaches pi): the energy is continuous there, its derivative jumps by the
// quadrature error. A point on or beyond the axis (r_q <= 0: a segment lying on the axis, or a
// node pushed across it) sweeps no surface and adds nothing; the Gauss points of a segment that
// ends on the axis all have r > 0.
// Measured error against adaptive quadrature (GSL QAGP to 2e-14, the peak split off by
// breakpoints), the worst over r1 in [0.003, 1e4] s0, r2 - r1 in [0, 3] s0 and dz in
// [0.4, 8] s0, relative to r1 r2 Int |K_c| dphi, for the defaults 20 + 12 nodes:
//     rc = 2 s0: 7.4e-14,   3 s0: 4.1e-13,   5 s0: 2.6e-12,   10 s0: 1.0e-10;
// 16 + 12 nodes: 7.5e-12, 7.3e-11, 1.2e-9, 3.9e-8; 24 + 16: 3e-15 to 2e-13; 8, 12 chord nodes
// at rc = 5 s0: 4.8e-4, 5.0e-7. The worst cases are coaxial rings in the repulsive core
// (s_min = 0.4 s0): K's pole of order 10 at t = i pi/2 against the interval length
// asinh(c_a / s_min) ~ log(2 rc / s_min), hence the slower convergence at large rc / s_min.
//
// Forces, the exact negative gradient of the discrete energy. W and V are differentiated in
// forward mode by hand: every quantity of a node is carried with its tangents d/dP and d/dQ,
// through the integrand AND the positions of the nodes and the parts' ends, which move with P
// and Q; then dP = (r2, r1, 0) and dQ = 2 (dr, -dr, dz) by (r1, r2, dz), dr = r1 - r2. With
// g_q = dPi/dx_q and C_q = dPi/da_q (the a's enter linearly:
// C_q1 = 2 pi b1 b2 sum_q2 (a2_r W, a2_z V)), a segment's corner i gets
//     F_i = -sum_q [N_i(q) g_q + d(a_q . C_q)/dx_i]       (area_flux_gradient<2>, planar),
// on both bodies. The energy depends on z only through z2 - z1: the z forces sum to zero and a
// rigid shift of both bodies along the axis changes nothing; so does a mirror z -> -z (faces
// reversed). A shift in r is no symmetry (the radii change), nor is any rotation.
//
// Evaluation. The point pairs closer than rc in the meridional plane are listed in a fixed
// order (cell faces, each one's listed substrate faces in increasing index, point by point);
// their ring integrals are independent (on the OpenMP team from 1024 pairs), and their sums into
// the points are taken serially in the list's order: the result does not depend on the thread
// count, nor on when the Verlet list was rebuilt (a listed face pair out of range adds no entry),
// so the list is no state to checkpoint. It is rebuilt when a node has moved skin/2.
// Cost: a ring pair in range, 20 nodes four at a time (util/simd.hpp, AVX2 clone), 32 when
// part 2 applies, is about 0.43 us on one core of this VM (0.25 us on two threads). A sphere of
// radius 10 s0 resting 1 s0 above the top, 100 + 100 segments (0.31 and 0.3 s0), order 2:
// 2,742 ring pairs, 1.2 ms per evaluation at rc = 5 s0 (0.5 ms at 3 s0); 400 + 400 segments:
// 43,872 pairs, 19 ms (7.5 ms at 3 s0); on two threads 0.7 and 11 ms. With segments longer than
// rc, as when rc is a few tens of nm, a point meets a few others and 800 points cost ~1.5 ms.
// Checked by tests/test_axisymmetric_adhesion.cpp (rule, gradient, symmetries, flat discs,
// sphere against the 3D term) and verification/axisymmetric_adhesion_sphere_on_flat.cpp.

#include "adhesion/lennard_jones.hpp"
#include "adhesion/pair_search.hpp"
#include "adhesion/surface_energy_kernel.hpp"
#include "fem/face.hpp"
#include "solver/system.hpp"
#include "util/simd.hpp"

#include <Eigen/Core>

#include <array>
#include <string>
#include <vector>

namespace cellspread {

/// One ring pair's azimuthal integrals (file comment), without the densities and the area
/// vectors: W = r1 r2 Int_0^2pi K_c(s) cos(phi) dphi and V = r1 r2 Int_0^2pi K_c(s) dphi, J m^4,
/// with their gradients by (r1, r2, dz), J m^3: those of the discrete rule, node positions
/// included. The pair's energy is 2 pi b1 b2 (a1_r a2_r W + a1_z a2_z V).
struct RingPairIntegrals {
  double cos_weighted = 0.0;                                        ///< W
  double plain = 0.0;                                               ///< V
  Eigen::Vector3d cos_weighted_gradient = Eigen::Vector3d::Zero();  ///< dW/d(r1, r2, dz)
  Eigen::Vector3d plain_gradient = Eigen::Vector3d::Zero();         ///< dV/d(r1, r2, dz)
  bool in_range = false;  ///< false (and all zero): s_min >= rc, or r1 <= 0 or r2 <= 0
};

/// The azimuthal rule of the file comment for the 3D cutoff kernel K_c of a Lennard-Jones pair.
class RingPairQuadrature {
 public:
  static constexpr int kChordPoints = 20;  ///< part 1 (c = s_min sinh t), the default
  static constexpr int kAnglePoints = 12;  ///< part 2 (phi from pi/3), the default
  static constexpr int kMaxPoints = 64;

  /// cutoff rc (m, > 0); chord_points, angle_points: Gauss-Legendre nodes of the two parts,
  /// 1..64 (other counts only to measure the rule's convergence). Throws std::invalid_argument.
  RingPairQuadrature(const LennardJones& lj, double cutoff, int chord_points = kChordPoints,
                     int angle_points = kAnglePoints);

  /// Rings at radii r1, r2 (m) with dz = z2 - z1 (m).
  RingPairIntegrals operator()(double r1, double r2, double dz) const;

  double cutoff() const { return cutoff_; }
  int chord_points() const { return chord_points_; }
  int angle_points() const { return angle_points_; }

  /// What the node loops of the .cpp read. K = x^4 (k_low + k_high x^6) (J m^2) and
  /// K' = s x^6 (d_low + d_high x^6) (J m) with x = s0 / s; K(rc) (J m^2), K'(rc) (J m).
  struct KernelConstants {
    double s0_sq = 0.0;
    double k_low = 0.0, k_high = 0.0;
    double d_low = 0.0, d_high = 0.0;
    double k_rc = 0.0, dk_rc = 0.0;
    double cutoff = 0.0;
  };

  /// Four nodes u of a Gauss-Legendre rule on [0, 1] and their weights (summing to 1 over the
  /// rule; padding nodes at u = 1/2 weigh 0).
  struct NodeLanes {
    Lanes4 u;
    Lanes4 weight;
  };

 private:
  double cutoff_;
  int chord_points_, angle_points_;
  KernelConstants kernel_;
  std::vector<NodeLanes> chord_nodes_, angle_nodes_;
};

class AxisymmetricAdhesionTerm final : public ForceTerm<2> {
 public:
  using Face = Mesh<2>::Face;

  /// cell_body, substrate_body: distinct body indices of (r, z) bodies. cell_faces: the
  /// cell's "outer" segments, substrate_faces: the substrate's "top" segments (outward
  /// oriented; node indices of the respective bodies). law: densities b1, b2 (1/m^3) and the
  /// Lennard-Jones pair. cutoff rc (m, > 0), skin (m, >= 0: the Verlet list is rebuilt when a
  /// node has moved skin/2), order: Gauss points per segment, 1..4. Throws
  /// std::invalid_argument on bad input.
  AxisymmetricAdhesionTerm(int cell_body, int substrate_body, std::vector<Face> cell_faces,
                           std::vector<Face> substrate_faces, const FlatGapLaw& law, double cutoff, double skin,
                           int order = 2);

  std::string name() const override { return "adhesion_axisymmetric"; }
  void add_forces(const SystemState<2>& state, BodyForces<2>& forces) override;
  /// One pass: the forces and the energy of add_forces.
  TermEvaluation add_forces_and_evaluate(const SystemState<2>& state, BodyForces<2>& forces) override;
  /// stored = Pi (J of the revolved bodies), dissipation 0. Reuses the last evaluation when
  /// the positions are bitwise the same.
  TermEnergy energy(const SystemState<2>& state) const override;
  /// One limit, "adhesion", AdhesionTerm's (adhesion_step_limit, revolved):
  /// dt = 2 / sqrt(k (1/m_c + 1/m_s)) with k = flat_stiffness_at_equilibrium (Pa/m) and m_c,
  /// m_s the smallest areal masses of the cell's outer and the substrate's top nodes: a node's
  /// ring mass (kg) over half the ring area of each of its segments (m^2).
  std::vector<StepLimit> step_limits(const SystemState<2>& state) const override;

  const PairSearch<2>& pair_search() const { return search_; }
  const RingPairQuadrature& ring_quadrature() const { return rings_; }
  /// Ring pairs in range (s_min < rc) at the last evaluation.
  long long ring_pairs_in_range() const { return ring_pairs_; }
  int quadrature_order() const { return order_; }
  const FlatGapLaw& law() const { return law_; }

 private:
  /// Energy, per-point sums and per-face corner forces into the buffers; returns Pi.
  double evaluate(const SystemState<2>& state) const;
  void scatter(BodyForces<2>& forces) const;
  bool positions_unchanged(const SystemState<2>& state) const;

  using CornerForces = std::array<Vec<2>, Mesh<2>::nodes_per_face>;

  int cell_body_;
  int substrate_body_;
  FlatGapLaw law_;
  RingPairQuadrature rings_;
  int order_;
  int points_per_face_;
  std::array<std::array<double, Mesh<2>::nodes_per_face>, kMaxFaceQuadratureOrder> shape_{};  // N_a at each face point

  // Caches: the pair list and the work buffers depend on the positions alone.
  mutable PairSearch<2> search_;
  mutable std::vector<Vec<2>> x1_, a1_, x2_, a2_;                      // per face x point
  mutable std::vector<Vec<2>> gradient1_, flux1_, gradient2_, flux2_;  // per point: g_q, C_q (.cpp)
  mutable std::vector<FaceSphere<2>> sphere1_, sphere2_;              // current bounding spheres
  /// A cell point and a substrate point closer than rc in the meridional plane (indices into
  /// x1_ and x2_).
  struct PointPair {
    int cell;
    int substrate;
  };
  mutable std::vector<PointPair> point_pairs_;             // in the fixed order of evaluate()
  mutable std::vector<RingPairIntegrals> rings_of_pairs_;  // their W, V and gradients
  mutable std::vector<CornerForces> corner1_, corner2_;    // per face corner forces
  mutable std::vector<Vec<2>> remembered_cell_, remembered_substrate_;  // positions at the last evaluation
  mutable bool evaluated_ = false;
  mutable double energy_ = 0.0;
  mutable long long ring_pairs_ = 0;
};

}  // namespace cellspread
