#pragma once
// The cell-substrate adhesion (Fan & Li, Sec. 2.2.1) as a force term: the exact surface form
// of the body-body energy Eq. 7 (derivation in adhesion/surface_energy_kernel.hpp), replacing
// the pair forces of Eq. 9/12 (and their use in Eq. 20), which coincide with it on flat facing
// surfaces but are not the gradient of any energy elsewhere.
//
// Energy. With q1 the quadrature points of the cell's "outer" faces, q2 those of the
// substrate's "top" faces, a_q their area vectors (fem/face.hpp: w n dA, outward) and
// s = |x_q2 - x_q1|,
//     Pi_ac = b1 b2 sum_q1 sum_q2 K_c(s) (a_q1 . a_q2),                         J (J/m in 2D)
// with the cutoff kernel K_c of dimension dim (3D: K of Eq. 10-11 via K' = s psi; 2D: the
// plane-strain K2). The substrate is treated as the half-space bounded by its top surface:
// its sides and bottom are not included, which is exact while the cell stays more than rc
// from them (the substrate is much wider and deeper than rc).
//
// Forces, the exact negative gradient. For a pair with d = x_q2 - x_q1:
//     f_q1 = b1 b2 (K_c'(s)/s) (a_q1 . a_q2) d = -f_q2                         (along s12)
// spread to the corners with the shape functions, plus the change of the area vectors:
//     F_i -= b1 b2 d(a_q1 . C_q1)/dx_i,   C_q1 = sum_q2 K_c(s) a_q2 held fixed,
// and likewise for the substrate's corners with C_q2 = sum_q1 K_c(s) a_q1 (area_flux_gradient).
// The energy depends on the points only through distances and dot products of area vectors,
// so the forces sum to zero and have no net torque, to round-off. On flat facing faces the
// normal forces per unit area are those of Eq. 9 and Eq. 12 (with the cutoff kernel).
//
// Evaluation. Face pairs come from PairSearch (Verlet list with a skin); listed pairs whose
// current bounding spheres are more than rc apart, and point pairs at s >= rc, are skipped.
// The cell faces are cut into 16 fixed chunks of consecutive faces (by index, whatever the
// thread count), processed in parallel: a chunk writes its own faces' point sums and its own
// copy of the sums of the substrate points it reaches; the copies are added per substrate
// point in chunk order, and nodal forces are scattered serially in face order. The result is
// bitwise independent of the thread count and of when the list was rebuilt (extra listed
// pairs add exact zeros). Buffers are sized at construction or when a rebuilt list reaches
// farther; add_forces allocates nothing per step. With four points per face (order 2 in 3D) a
// face pair's 16 point pairs run as four vectors of four, every sum held as lanes (the .cpp's
// four_point_face_pair): the forces bit for bit those of the scalar loop, the energy summed in
// another order (per cell point), equal to round-off.
//
// Far field (optional, off unless far_field_distance > 0). Most point pairs within rc lie
// between faces many face sizes apart, where K_c varies little across either face: such a
// face pair interacts through its centres c (the 1-point Gauss point) and total area vectors
// A = sum_q a_q (the 1-point rule integrates x_xi x x_eta of a bilinear face exactly), one
// kernel evaluation instead of order^(2(dim-1)). With D = |c2 - c1| and the smoothstep
// w(D) = 3t^2 - 2t^3, t = (D - d)/(d_hi - d) clamped to [0, 1], d_hi = 1.25 d, a listed pair's
// energy is
//     E_pair = (1 - w) sum_q1 sum_q2 K_c(s) (a_q1 . a_q2)  +  w K_c(D) (A1 . A2),
// a C1 function of the positions, and the forces are its exact gradient: both parts' forces
// scaled by their weights, plus w'(D) (E_1 - E_4) (c2 - c1)/D on c1 (minus on c2) in the band
// d < D < d_hi. The midpoint rule's relative error in a pair's energy is about (h/D)^2 for
// faces of size h (K ~ D^-4), so d of a few face sizes keeps the change of Pi_ac small:
// BENCHMARKS.md ("Far-field adhesion") gives the measured effect on the spreading runs.
// Each list build marks a cell face's far-only pairs: those whose centres were at least
// d_hi + skin apart at the build stay beyond d_hi until the next build (every node within skin/2
// of its build position, so each centre too): w = 1, no sphere test, no blend. Their centre
// pairs are evaluated first in a loop of their own and added to the face's sums where the pair
// stands in the list, the terms and their order bit for bit those of the general loop, so the
// result stays bitwise independent of the list's builds. Those of them at least rc + skin apart,
// whose centres never come within rc, are left out.

#include "adhesion/lennard_jones.hpp"
#include "adhesion/pair_search.hpp"
#include "adhesion/surface_energy_kernel.hpp"
#include "fem/face.hpp"
#include "solver/system.hpp"
#include "util/simd.hpp"

#include <array>
#include <string>
#include <vector>

namespace cellspread {

/// Smallest areal mass (kg/m^2) over the nodes of `faces` that are free in some component:
/// lumped mass over tributary area (face area by the quadrature of `order`, shared equally by
/// its corners), current configuration. Infinite when no such node exists. The adhesion terms'
/// two-mass oscillator limit uses it. Revolved geometry (fem/face.hpp): ring masses over ring areas.
template <int dim>
double smallest_areal_mass(const BodyState<dim>& body, const std::vector<typename Mesh<dim>::Face>& faces, int order,
                           SurfaceGeometry geometry = SurfaceGeometry::planar);

/// The adhesion's critical step, both adhesion terms': two surface points held together by the
/// flat-gap stiffness k = dT/dg at g* per unit area (Eq. 11), each of the smallest areal mass of
/// its body's adhering faces: omega^2 = k (1/m_c + 1/m_s), the leapfrog's limit 2 / omega.
template <int dim>
StepLimit adhesion_step_limit(const SystemState<dim>& state, const FlatGapLaw& law, int cell_body,
                              const std::vector<typename Mesh<dim>::Face>& cell_faces, int substrate_body,
                              const std::vector<typename Mesh<dim>::Face>& substrate_faces, int order,
                              SurfaceGeometry geometry = SurfaceGeometry::planar);

/// A face's four quadrature points side by side (lane q = point q): positions and area vectors.
template <int dim>
struct AdhesionFourPoints {
  Lanes4 x[dim];
  Lanes4 a[dim];
};

/// A face's four points' sums f_q and C_q side by side (lane q = point q).
template <int dim>
struct AdhesionFourPointSums {
  Lanes4 force[dim];
  Lanes4 flux[dim];
};

template <int dim>
class AdhesionTerm final : public ForceTerm<dim> {
 public:
  using Face = typename Mesh<dim>::Face;

  /// cell_body, substrate_body: body indices in the SystemState (distinct).
  /// cell_faces: the cell's "outer" faces; substrate_faces: the substrate's "top" faces (from
  /// the reference meshes; node indices of the respective bodies).
  /// law: densities beta_c, beta_s (1/m^3) and the Lennard-Jones pair (Eq. 6).
  /// cutoff rc (m, > 0): the shifted-force cut lowers the flat work of adhesion by 19, 11, 7
  /// and 5 percent at rc = 3, 4, 5, 6 s0 in 3D (17, 10, 6, 4 in 2D; flat_adhesion_work_with_cutoff)
  /// and moves the equilibrium gap by under 1.5e-3. skin (m, >= 0): the Verlet list is rebuilt
  /// when a node has moved more than skin/2. order: Gauss points per face direction,
  /// 1..kMaxFaceQuadratureOrder; faces of at most about 0.5 s0 with order 2 keep the flat
  /// equilibrium gap within 2e-3; the sliding corrugation falls with the order (see the test
  /// AdhesionTerm.SlidingForceOfAFlatBlockIsTheQuadraturesCorrugation).
  /// Throws std::invalid_argument on bad input.
  /// far_field_distance d (m, >= 0): face pairs whose centres are farther apart than 1.25 d
  /// interact through their centres alone, blended over [d, 1.25 d] (see the file comment);
  /// 0 = off (every listed pair at full quadrature: the results are then those without it).
  /// substrate_strength: per substrate face s_g, its well depth s_g eps (the adhesion tied to a
  /// modulus profile, substrate/modulus_profile.hpp; not in the paper); empty: s = 1 (bit for bit
  /// the uniform term).
  AdhesionTerm(int cell_body, int substrate_body, std::vector<Face> cell_faces, std::vector<Face> substrate_faces,
               const FlatGapLaw& law, double cutoff, double skin, int order = 2, double far_field_distance = 0.0,
               std::vector<double> substrate_strength = {});

  std::string name() const override { return "adhesion"; }
  void add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  /// One limit, "adhesion": the two-mass oscillator of the flat-gap stiffness at equilibrium,
  ///   dt = 2 / sqrt(k (1/m_c + 1/m_s)),  k = flat_stiffness_at_equilibrium (Pa/m),
  /// m_c, m_s the smallest areal masses (kg/m^2) of the cell's outer and the substrate's top
  /// nodes: lumped nodal mass over tributary face area (sum over the node's faces in the set
  /// of face area / corners per face), current configuration. Nodes fixed in every component
  /// do not move and are left out (no free node: 1/m = 0). The repulsive core is stiffer than
  /// k below g* (3.5 k at 0.9 g*), which the integrator's safety factor covers near equilibrium.
  std::vector<StepLimit> step_limits(const SystemState<dim>& state) const override;
  /// stored = Pi_ac (J, J/m in 2D), dissipation 0. Reuses the last add_forces when the
  /// positions are bitwise the same, else evaluates.
  TermEnergy energy(const SystemState<dim>& state) const override;

  /// The pair list's build positions and count: restored, the list is rebuilt at the same
  /// positions and then on the same steps as in an uninterrupted run. (The forces do not
  /// depend on the list while it is valid, see above; restoring it makes that moot.)
  TermStateArrays internal_state() const override;
  void restore_internal_state(const TermStateArrays& arrays) override;

  const PairSearch<dim>& pair_search() const { return search_; }
  /// Kernel evaluations in range at the last evaluation: point pairs closer than rc, plus the
  /// centre pairs of the far field.
  long long point_pairs_in_range() const { return point_pairs_; }
  double far_field_distance() const { return far_lo_; }
  int quadrature_order() const { return order_; }
  const FlatGapLaw& law() const { return law_; }

 private:
  /// Evaluates energy, per-point sums and per-face corner forces into the buffers; returns Pi_ac.
  double evaluate(const SystemState<dim>& state) const;
  bool positions_unchanged(const SystemState<dim>& state) const;
  void remember_positions(const SystemState<dim>& state) const;

  static constexpr int kCorners = Mesh<dim>::nodes_per_face;
  /// Fixed chunks of consecutive cell faces, the unit of parallel work: the substrate sums are
  /// added chunk by chunk in order, so the result does not depend on the thread count.
  static constexpr int kChunks = 16;

  /// Lays out the chunks' substrate copies for the current pair list and lists each cell face's
  /// far-only pairs.
  void layout_chunks() const;
  /// First cell face of chunk c (c = kChunks: one past the last).
  static int chunk_begin(int c, int count) { return static_cast<int>(static_cast<long long>(count) * c / kChunks); }
  using CornerForces = std::array<Vec<dim>, kCorners>;

  int cell_body_;
  int substrate_body_;
  FlatGapLaw law_;
  std::vector<double> strength2_;  // per substrate face s_g (eps_g = s_g eps); empty: 1
  double strongest_ = 1.0;         // max s_g, for the step limit
  CutoffSurfaceKernel<dim> kernel_;
  int order_;
  int points_per_face_;
  std::array<std::array<double, kCorners>, max_face_point_count<dim>()> shape_{};  // N_a at each face point
  std::array<double, kCorners> centre_shape_{};          // N_a at the face centre (1-point rule)
  double far_lo_ = 0.0;                                  // far-field blend from d (m; 0 = off) ...
  double far_hi_ = 0.0;                                  // ... to 1.25 d

  // Caches: the pair list and the work buffers depend on the positions alone.
  mutable PairSearch<dim> search_;
  mutable std::vector<Vec<dim>> x1_, a1_, x2_, a2_;              // face points, per face x point
  mutable std::vector<Vec<dim>> force1_, flux1_, force2_, flux2_;  // per point: f_q and C_q
  // Per chunk of cell faces: its copy of the substrate points' sums over faces [lo, hi].
  mutable std::array<int, kChunks> chunk_lo_{}, chunk_hi_{};
  mutable std::array<std::size_t, kChunks + 1> chunk_offset_{};
  mutable std::vector<Vec<dim>> chunk_force_, chunk_flux_;
  // Four points per face (quadrature order 2 in 3D): the substrate faces' points side by side,
  // and the chunks' copies of the substrate sums in that form (in place of chunk_force_, _flux_).
  mutable std::vector<AdhesionFourPoints<dim>> points2_;
  mutable std::vector<AdhesionFourPointSums<dim>> chunk_sums_;
  // Far field: per face its centre and total area vector; per chunk its copy of the substrate
  // centres' sums f_c, C_c (offset chunk_offset_[c] / points per face).
  mutable std::vector<Vec<dim>> centre1_, area1_, centre2_, area2_;
  mutable std::vector<Vec<dim>> chunk_centre_force_, chunk_centre_flux_;
  mutable long long chunk_build_ = -1;                             // list build they were laid out for
  // Per cell face f, the listed pairs that can reach rc, [pair_begin_[f], pair_begin_[f + 1]) of
  // pair_partner_ in list order, a far-only one marked -1 - g; and its far-only partners alone,
  // [far_begin_[f], far_begin_[f + 1]) of far_partner_, in the same order (see layout_chunks).
  mutable std::vector<int> pair_begin_, pair_partner_, far_begin_, far_partner_;
  /// A far-only pair's centre-pair terms, computed ahead and added in list order.
  struct FarTerms {
    double energy;
    Vec<dim> force;  // on c1, / (b1 b2)
    Vec<dim> flux;
    bool in_range;
  };
  mutable std::array<std::vector<FarTerms>, kChunks> far_terms_;  // per chunk: one face's at a time
  mutable std::vector<FaceSphere<dim>> sphere1_, sphere2_;        // current bounding spheres
  mutable std::vector<double> face_energy_;                      // per cell face
  mutable std::vector<long long> face_point_pairs_;
  mutable std::vector<CornerForces> corner1_, corner2_;           // per face corner forces
  std::vector<int> cell_nodes_, substrate_nodes_;                 // the nodes of each face set
  mutable std::vector<Vec<dim>> remembered_;                      // their positions at the last evaluation
  mutable bool evaluated_ = false;
  mutable double energy_ = 0.0;
  mutable long long point_pairs_ = 0;
};

}  // namespace cellspread
