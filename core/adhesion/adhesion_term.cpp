#include "adhesion/adhesion_term.hpp"

#include "fem/face.hpp"
#include "util/simd.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cellspread {

namespace {

/// Point pairs per evaluation below which the pair loop runs on one thread: a thread team costs
/// a few microseconds, about a thousand pair evaluations.
constexpr long long kParallelPointPairs = 8192;

/// Faces per face-point loop above which it runs on the team: each face costs a bounding sphere
/// and nq face points (about a microsecond with the order-2 rule), so a team pays from a few
/// hundred faces (the paper's cell has 600 outer faces; serial, the loop was 2-3 % of a
/// two-thread run, the other core idle).
constexpr std::size_t kParallelFaces = 256;

/// What a comparison of two Lanes4 gives: per lane -1 (true) or 0 (false), 64-bit integers.
using LaneMask4 = decltype(Lanes4{} < Lanes4{});

/// sums[q] = ((v[q][0] + v[q][1]) + v[q][2]) + v[q][3]: the four vectors' own lane sums, lane
/// by lane in the order a scalar loop adds them, by a 4 x 4 transpose and three vertical adds.
[[gnu::always_inline]] inline void sum_each_vector_lanes(const Lanes4 (&v)[4], Lanes4& sums) {
  const LaneMask4 even = {0, 4, 2, 6}, odd = {1, 5, 3, 7}, low = {0, 1, 4, 5}, high = {2, 3, 6, 7};
  const Lanes4 t0 = __builtin_shuffle(v[0], v[1], even);  // v00 v10 v02 v12
  const Lanes4 t1 = __builtin_shuffle(v[0], v[1], odd);   // v01 v11 v03 v13
  const Lanes4 t2 = __builtin_shuffle(v[2], v[3], even);
  const Lanes4 t3 = __builtin_shuffle(v[2], v[3], odd);
  sums = ((__builtin_shuffle(t0, t2, low) + __builtin_shuffle(t1, t3, low)) + __builtin_shuffle(t0, t2, high)) +
         __builtin_shuffle(t1, t3, high);
}

/// The 16 point pairs of one face pair of four points each (quadrature order 2 in 3D), as four
/// vectors of four (lanes: the substrate face's points q2, one vector per cell point q1): the
/// general loop of AdhesionTerm::evaluate with each lane the scalar arithmetic (Eigen's 3-vector
/// sums associate left, as written here). The sums stay lanes: the substrate face's over its
/// points (sums2, each lane receiving its pairs in q1 order) and the cell face's over its points
/// (sums1, each lane the sum over q2 in order, by sum_each_vector_lanes), so the forces are bit
/// for bit those of the scalar loop. A pair out of range (s >= rc) enters with K_c and K_c'/s set
/// to 0, i.e. as a signed zero, which leaves every sum as it is (a sum that starts at +0.0 never
/// becomes -0.0, and x + (+-0.0) = x otherwise): the scalar loop skips such a pair. The energy
/// is summed in lanes (per cell point), a different order than the scalar loop's: it agrees
/// with it to round-off, not bit for bit. in_range_negated counts -1 per pair in range.
template <int dim>
CELLSPREAD_SIMD_CLONES void four_point_face_pair(const Vec<dim>* x1, const Vec<dim>* a1,
                                                 const AdhesionFourPoints<dim>& points2,
                                                 const CutoffSurfaceKernel<dim>& kernel, double rc_sq,
                                                 AdhesionFourPointSums<dim>& sums1,
                                                 AdhesionFourPointSums<dim>& sums2, Lanes4& energy,
                                                 LaneMask4& in_range_negated) {
  // In three passes, so that few vectors are live at a time: the distances and the range test;
  // the kernel per cell point; then per component the pair forces and fluxes, summed at once.
  Lanes4 s_sq[4];
  LaneMask4 inside[4];
  for (int q1 = 0; q1 < 4; ++q1) {
    const Lanes4 d0 = points2.x[0] - x1[q1][0];
    s_sq[q1] = d0 * d0;
    for (int c = 1; c < dim; ++c) {
      const Lanes4 d = points2.x[c] - x1[q1][c];
      s_sq[q1] += d * d;
    }
    inside[q1] = s_sq[q1] < rc_sq;
  }
  const LaneMask4 any = (inside[0] | inside[1]) | (inside[2] | inside[3]);
  if ((any[0] | any[1] | any[2] | any[3]) == 0) return;
  const Lanes4 zero = {};
  Lanes4 k_in[4], scale[4];  // per cell point, lanes q2: K_c and (K_c'/s)(a_q1 . a_q2), 0 out of range
#pragma GCC unroll 4
  for (int q1 = 0; q1 < 4; ++q1) {
    in_range_negated += inside[q1];
    Lanes4 k, dk_over_s;
    kernel.lanes(s_sq[q1], k, dk_over_s);
    Lanes4 a_dot = a1[q1][0] * points2.a[0];
    for (int c = 1; c < dim; ++c) a_dot += a1[q1][c] * points2.a[c];
    k_in[q1] = inside[q1] ? k : zero;
    scale[q1] = inside[q1] ? dk_over_s * a_dot : zero;
    energy += k_in[q1] * a_dot;
  }
  for (int c = 0; c < dim; ++c) {
    Lanes4 force1[4], flux1[4];  // per cell point, lanes q2
#pragma GCC unroll 4
    for (int q1 = 0; q1 < 4; ++q1) {
      force1[q1] = scale[q1] * (points2.x[c] - x1[q1][c]);  // on q1, / (b1 b2)
      sums2.force[c] -= force1[q1];
      sums2.flux[c] += k_in[q1] * a1[q1][c];
      flux1[q1] = k_in[q1] * points2.a[c];
    }
    Lanes4 force_sums, flux_sums;
    sum_each_vector_lanes(force1, force_sums);
    sum_each_vector_lanes(flux1, flux_sums);
    sums1.force[c] += force_sums;
    sums1.flux[c] += flux_sums;
  }
}

}  // namespace

template <int dim>
double smallest_areal_mass(const BodyState<dim>& body, const std::vector<typename Mesh<dim>::Face>& faces, int order,
                           SurfaceGeometry geometry) {
  std::vector<double> area(body.x.size(), 0.0);
  for (const auto& face : faces) {
    const FaceCorners<dim> corners = face_corners<dim>(body.x, face);
    double face_area = 0.0;
    for (int q = 0; q < face_point_count<dim>(order); ++q) {
      face_area += face_point<dim>(corners, order, q, geometry).area.norm();
    }
    for (const int node : face) area[node] += face_area / Mesh<dim>::nodes_per_face;
  }
  constexpr unsigned all = (1u << dim) - 1u;  // every component of this dimension
  double smallest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < area.size(); ++i) {
    const bool held = (body.fixed[i] & all) == all;
    if (area[i] > 0.0 && !held) smallest = std::min(smallest, body.mass[i] / area[i]);
  }
  return smallest;
}

template double smallest_areal_mass<2>(const BodyState<2>&, const std::vector<Mesh<2>::Face>&, int, SurfaceGeometry);
template double smallest_areal_mass<3>(const BodyState<3>&, const std::vector<Mesh<3>::Face>&, int, SurfaceGeometry);

template <int dim>
StepLimit adhesion_step_limit(const SystemState<dim>& state, const FlatGapLaw& law, int cell_body,
                              const std::vector<typename Mesh<dim>::Face>& cell_faces, int substrate_body,
                              const std::vector<typename Mesh<dim>::Face>& substrate_faces, int order,
                              SurfaceGeometry geometry) {
  const double m_cell = smallest_areal_mass<dim>(state.bodies[cell_body], cell_faces, order, geometry);
  const double m_substrate = smallest_areal_mass<dim>(state.bodies[substrate_body], substrate_faces, order, geometry);
  const double inverse_mass = 1.0 / m_cell + 1.0 / m_substrate;
  StepLimit limit;
  limit.mechanism = "adhesion";
  limit.dt = inverse_mass > 0.0 ? 2.0 / std::sqrt(flat_stiffness_at_equilibrium(law) * inverse_mass)
                                : std::numeric_limits<double>::infinity();
  limit.body = m_cell <= m_substrate ? cell_body : substrate_body;
  limit.formula = "2 / sqrt(k (1/m_c + 1/m_s)), k = dT/dg at g*, m the smallest areal mass of a face point";
  return limit;
}

template StepLimit adhesion_step_limit<2>(const SystemState<2>&, const FlatGapLaw&, int, const std::vector<Mesh<2>::Face>&,
                                          int, const std::vector<Mesh<2>::Face>&, int, SurfaceGeometry);
template StepLimit adhesion_step_limit<3>(const SystemState<3>&, const FlatGapLaw&, int, const std::vector<Mesh<3>::Face>&,
                                          int, const std::vector<Mesh<3>::Face>&, int, SurfaceGeometry);

template <int dim>
AdhesionTerm<dim>::AdhesionTerm(int cell_body, int substrate_body, std::vector<Face> cell_faces,
                                std::vector<Face> substrate_faces, const FlatGapLaw& law, double cutoff,
                                double skin, int order, double far_field_distance,
                                std::vector<double> substrate_strength)
    : cell_body_(cell_body),
      substrate_body_(substrate_body),
      law_(law),
      kernel_(law.lj, cutoff),
      order_(order),
      points_per_face_(face_point_count<dim>(order)),
      search_(std::move(cell_faces), std::move(substrate_faces), cutoff, skin) {
  if (cell_body < 0 || substrate_body < 0 || cell_body == substrate_body) {
    throw std::invalid_argument("AdhesionTerm: the cell and substrate body indices must be distinct and >= 0");
  }
  if (order < 1 || order > kMaxFaceQuadratureOrder) {
    throw std::invalid_argument("AdhesionTerm: the face quadrature order must be 1 to " +
                                std::to_string(kMaxFaceQuadratureOrder));
  }
  if (!(law.beta_1 > 0.0) || !(law.beta_2 > 0.0) || !(law.lj.epsilon > 0.0) || !(law.lj.sigma0 > 0.0)) {
    throw std::invalid_argument("AdhesionTerm: beta_1, beta_2, epsilon and sigma0 must be > 0");
  }
  if (!(far_field_distance >= 0.0) || !std::isfinite(far_field_distance)) {
    throw std::invalid_argument("AdhesionTerm: the far-field distance must be finite and >= 0 (0 = off)");
  }
  far_lo_ = far_field_distance;
  far_hi_ = 1.25 * far_field_distance;
  if (!substrate_strength.empty()) {
    if (substrate_strength.size() != search_.faces_b().size()) {
      throw std::invalid_argument("AdhesionTerm: " + std::to_string(substrate_strength.size()) + " strengths for " +
                                  std::to_string(search_.faces_b().size()) + " substrate faces");
    }
    for (const double strength : substrate_strength) {
      if (!(strength > 0.0) || !std::isfinite(strength)) {
        throw std::invalid_argument("AdhesionTerm: substrate strengths must be finite and > 0");
      }
      strongest_ = std::max(strongest_, strength);
    }
    strength2_ = std::move(substrate_strength);
  }
  const FaceCorners<dim> any{};
  for (int q = 0; q < points_per_face_; ++q) shape_[q] = face_point<dim>(any, order_, q).shape;
  centre_shape_ = face_point<dim>(any, 1, 0).shape;
  const std::size_t n1 = search_.faces_a().size() * points_per_face_;
  const std::size_t n2 = search_.faces_b().size() * points_per_face_;
  x1_.resize(n1);
  a1_.resize(n1);
  force1_.resize(n1);
  flux1_.resize(n1);
  x2_.resize(n2);
  a2_.resize(n2);
  if (points_per_face_ == 4) points2_.resize(search_.faces_b().size());
  force2_.resize(n2);
  flux2_.resize(n2);
  sphere1_.resize(search_.faces_a().size());
  sphere2_.resize(search_.faces_b().size());
  if (far_lo_ > 0.0) {
    for (auto* buffer : {&centre1_, &area1_}) buffer->resize(search_.faces_a().size());
    for (auto* buffer : {&centre2_, &area2_}) buffer->resize(search_.faces_b().size());
  }
  face_energy_.resize(search_.faces_a().size());
  face_point_pairs_.resize(search_.faces_a().size());
  corner1_.resize(search_.faces_a().size());
  corner2_.resize(search_.faces_b().size());
  cell_nodes_ = face_set_nodes<dim>(search_.faces_a());
  substrate_nodes_ = face_set_nodes<dim>(search_.faces_b());
  pair_begin_.resize(search_.faces_a().size() + 1);
  far_begin_.resize(search_.faces_a().size() + 1);
  remembered_.resize(cell_nodes_.size() + substrate_nodes_.size());
}

template <int dim>
bool AdhesionTerm<dim>::positions_unchanged(const SystemState<dim>& state) const {
  if (!evaluated_) return false;
  const std::vector<Vec<dim>>& xc = state.bodies[cell_body_].x;
  const std::vector<Vec<dim>>& xs = state.bodies[substrate_body_].x;
  std::size_t k = 0;
  for (const int node : cell_nodes_) {
    if (xc[node] != remembered_[k++]) return false;
  }
  for (const int node : substrate_nodes_) {
    if (xs[node] != remembered_[k++]) return false;
  }
  return true;
}

template <int dim>
void AdhesionTerm<dim>::remember_positions(const SystemState<dim>& state) const {
  const std::vector<Vec<dim>>& xc = state.bodies[cell_body_].x;
  const std::vector<Vec<dim>>& xs = state.bodies[substrate_body_].x;
  std::size_t k = 0;
  for (const int node : cell_nodes_) remembered_[k++] = xc[node];
  for (const int node : substrate_nodes_) remembered_[k++] = xs[node];
  evaluated_ = true;
}

template <int dim>
void AdhesionTerm<dim>::layout_chunks() const {
  // Each chunk's copy spans the substrate faces its pairs reach, [lo, hi] (empty: lo > hi).
  const int count1 = static_cast<int>(search_.faces_a().size());
  std::size_t offset = 0;
  for (int c = 0; c < kChunks; ++c) {
    int lo = std::numeric_limits<int>::max();
    int hi = -1;
    for (int p = search_.a_begin(chunk_begin(c, count1)); p < search_.a_begin(chunk_begin(c + 1, count1)); ++p) {
      lo = std::min(lo, search_.partner(p));
      hi = std::max(hi, search_.partner(p));
    }
    chunk_lo_[c] = hi >= 0 ? lo : 0;
    chunk_hi_[c] = hi;
    chunk_offset_[c] = offset;
    if (hi >= 0) offset += static_cast<std::size_t>(hi - lo + 1) * points_per_face_;
  }
  chunk_offset_[kChunks] = offset;
  // Each cell face's pairs in list order, a far-only one marked -1 - g (see the header), and its
  // far-only partners alone, by the face centres at the list's build (the build's bounding
  // spheres): a resumed run, whose list is rebuilt at the saved positions, marks its pairs as the
  // uninterrupted run did.
  const bool far = far_lo_ > 0.0;
  const std::vector<FaceSphere<dim>>& built1 = search_.built_spheres_a();
  const std::vector<FaceSphere<dim>>& built2 = search_.built_spheres_b();
  // A far-only pair contributes its centre pair alone, so one whose centres stay beyond rc adds
  // nothing (a general pair's face points may come within rc when its centres do not). The
  // factor 1 + 1e-9 keeps both tests on the safe side of round-off in the centres.
  const double far_only_sq = (far_hi_ + search_.skin()) * (far_hi_ + search_.skin()) * (1.0 + 1e-9);
  const double never_sq = (kernel_.cutoff() + search_.skin()) * (kernel_.cutoff() + search_.skin()) * (1.0 + 1e-9);
  pair_partner_.resize(static_cast<std::size_t>(search_.pair_count()));
  far_partner_.resize(static_cast<std::size_t>(search_.pair_count()));
  std::size_t next = 0;
  std::size_t next_far = 0;
  std::array<std::size_t, kChunks> most_far{};
  for (int c = 0; c < kChunks; ++c) {
    for (int f = chunk_begin(c, count1); f < chunk_begin(c + 1, count1); ++f) {
      pair_begin_[f] = static_cast<int>(next);
      far_begin_[f] = static_cast<int>(next_far);
      for (int p = search_.a_begin(f); p < search_.a_begin(f + 1); ++p) {
        const int g = search_.partner(p);
        const double distance_sq = far ? (built2[g].centre - built1[f].centre).squaredNorm() : 0.0;
        const bool far_only = distance_sq >= far_only_sq;
        if (far_only && distance_sq >= never_sq) continue;  // its centre pair stays beyond rc
        pair_partner_[next++] = far_only ? -1 - g : g;
        if (far_only) far_partner_[next_far++] = g;
      }
      most_far[c] = std::max(most_far[c], next_far - static_cast<std::size_t>(far_begin_[f]));
    }
  }
  pair_begin_[count1] = static_cast<int>(next);
  far_begin_[count1] = static_cast<int>(next_far);
  for (int c = 0; c < kChunks; ++c) {
    if (far_terms_[c].size() < most_far[c]) far_terms_[c].resize(most_far[c]);  // only when it grows
  }
  if (points_per_face_ == 4) {
    if (chunk_sums_.size() < offset / 4) chunk_sums_.resize(offset / 4);  // only when it grows
  } else if (chunk_force_.size() < offset) {  // only when a rebuilt list reaches farther
    chunk_force_.resize(offset);
    chunk_flux_.resize(offset);
  }
  if (far_lo_ > 0.0 && chunk_centre_force_.size() < offset / points_per_face_) {
    chunk_centre_force_.resize(offset / points_per_face_);
    chunk_centre_flux_.resize(offset / points_per_face_);
  }
  chunk_build_ = search_.build_count();
}

template <int dim>
double AdhesionTerm<dim>::evaluate(const SystemState<dim>& state) const {
  const std::vector<Vec<dim>>& xc = state.bodies[cell_body_].x;
  const std::vector<Vec<dim>>& xs = state.bodies[substrate_body_].x;
  const std::vector<Face>& faces1 = search_.faces_a();
  const std::vector<Face>& faces2 = search_.faces_b();
  const int count1 = static_cast<int>(faces1.size());
  const int count2 = static_cast<int>(faces2.size());
  const int nq = points_per_face_;
  const bool far = far_lo_ > 0.0;
  const bool four = nq == 4;  // the four-lane face pairs (four_point_face_pair)
  search_.update(xc, xs);

  // Face points and bounding spheres at the current positions, for each side; the substrate's
  // points also into the four-lane layout of four_point_face_pair.
  // A substrate face of strength s_g (eps_g = s_g eps) enters with its area vectors s_g a_q: the
  // energy is bilinear in the two sides' area vectors, so every pair's energy and force scale
  // with s_g, and the area change's force on its corners is s_g d(a_q . C_q)/dY (below).
  const auto face_points = [&](const auto& faces, const std::vector<Vec<dim>>& x, auto& spheres, auto& points,
                               auto& areas, auto& centres, auto& centre_areas, auto* lanes,
                               const std::vector<double>& strength) {
    const int count = static_cast<int>(faces.size());
#pragma omp parallel for schedule(static) if (faces.size() > kParallelFaces)
    for (int f = 0; f < count; ++f) {
      spheres[f] = face_bounding_sphere<dim>(faces[f], x);
      const FaceCorners<dim> corners = face_corners<dim>(x, faces[f]);
      const double s = strength.empty() ? 1.0 : strength[f];
      for (int q = 0; q < nq; ++q) {
        const FacePoint<dim> point = face_point<dim>(corners, order_, q);
        const Vec<dim> area = s * point.area;
        points[f * nq + q] = point.x;
        areas[f * nq + q] = area;
        if (lanes != nullptr && four) {
          for (int c = 0; c < dim; ++c) {
            (*lanes)[f].x[c][q] = point.x[c];
            (*lanes)[f].a[c][q] = area[c];
          }
        }
      }
      if (far) {
        const FacePoint<dim> centre = face_point<dim>(corners, 1, 0);
        centres[f] = centre.x;
        centre_areas[f] = s * centre.area;
      }
    }
  };
  face_points(faces1, xc, sphere1_, x1_, a1_, centre1_, area1_, static_cast<decltype(&points2_)>(nullptr),
              std::vector<double>{});
  face_points(faces2, xs, sphere2_, x2_, a2_, centre2_, area2_, &points2_, strength2_);

  if (search_.build_count() != chunk_build_) layout_chunks();
  const double b1b2 = law_.beta_1 * law_.beta_2;
  const double rc_sq = kernel_.cutoff_squared();

  // Pair loop over the fixed chunks of cell faces (see the header): each chunk owns its cell
  // faces' point sums f_q1, C_q1 and its own copy of the substrate points it reaches.
  const long long work = static_cast<long long>(search_.pair_count()) * nq * nq;
#pragma omp parallel for schedule(dynamic, 1) if (work > kParallelPointPairs)
  for (int c = 0; c < kChunks; ++c) {
    const int lo = chunk_lo_[c];
    Vec<dim>* chunk_force = nullptr;
    Vec<dim>* chunk_flux = nullptr;
    AdhesionFourPointSums<dim>* chunk_sums = nullptr;
    if (four) {
      chunk_sums = chunk_sums_.data() + chunk_offset_[c] / 4;
      std::fill(chunk_sums, chunk_sums + (chunk_offset_[c + 1] - chunk_offset_[c]) / 4, AdhesionFourPointSums<dim>{});
    } else {
      chunk_force = chunk_force_.data() + chunk_offset_[c];
      chunk_flux = chunk_flux_.data() + chunk_offset_[c];
      std::fill(chunk_force, chunk_force + (chunk_offset_[c + 1] - chunk_offset_[c]), Vec<dim>::Zero());
      std::fill(chunk_flux, chunk_flux + (chunk_offset_[c + 1] - chunk_offset_[c]), Vec<dim>::Zero());
    }
    Vec<dim>* chunk_centre_force = nullptr;
    Vec<dim>* chunk_centre_flux = nullptr;
    if (far) {
      const std::size_t first = chunk_offset_[c] / nq;
      const std::size_t count = (chunk_offset_[c + 1] - chunk_offset_[c]) / nq;
      chunk_centre_force = chunk_centre_force_.data() + first;
      chunk_centre_flux = chunk_centre_flux_.data() + first;
      std::fill(chunk_centre_force, chunk_centre_force + count, Vec<dim>::Zero());
      std::fill(chunk_centre_flux, chunk_centre_flux + count, Vec<dim>::Zero());
    }
    for (int f = chunk_begin(c, count1); f < chunk_begin(c + 1, count1); ++f) {
      double energy = 0.0;
      long long in_range = 0;
      Vec<dim>* force = &force1_[static_cast<std::size_t>(f) * nq];
      Vec<dim>* flux = &flux1_[static_cast<std::size_t>(f) * nq];
      const Vec<dim>* x1 = &x1_[static_cast<std::size_t>(f) * nq];
      const Vec<dim>* a1 = &a1_[static_cast<std::size_t>(f) * nq];
      for (int q = 0; q < nq; ++q) {
        force[q].setZero();
        flux[q].setZero();
      }
      // Four points: the face's point sums as lanes (lane q1), and the four-lane pairs' energy
      // and count of pairs in range.
      AdhesionFourPointSums<dim> sums1{};
      Lanes4 energy_lanes = {};
      LaneMask4 in_range_negated = {};
      Vec<dim> centre_force = Vec<dim>::Zero();
      Vec<dim> centre_flux = Vec<dim>::Zero();
      // The far-only pairs' centre pairs first (the general loop's w = 1 branch, without the
      // tests before it), their substrate sums written as there; the face's sums take them below,
      // in list order.
      FarTerms* far_terms = far_terms_[c].data();
      for (int k = far_begin_[f]; k < far_begin_[f + 1]; ++k) {
        const int g = far_partner_[k];
        FarTerms& terms = far_terms[k - far_begin_[f]];
        const Vec<dim> dc = centre2_[g] - centre1_[f];
        const double dc_sq = dc.squaredNorm();
        terms.in_range = dc_sq < rc_sq;
        if (!terms.in_range) continue;
        const KernelValue k_c = kernel_(dc_sq);
        const double a_dot = area1_[f].dot(area2_[g]);
        terms.energy = k_c.k * a_dot;
        terms.force = (k_c.dk_over_s * a_dot) * dc;
        terms.flux = k_c.k * area2_[g];
        chunk_centre_force[g - lo] -= terms.force;
        chunk_centre_flux[g - lo] += k_c.k * area1_[f];
      }
      int far_seen = 0;
      for (int p = pair_begin_[f]; p < pair_begin_[f + 1]; ++p) {
        if (pair_partner_[p] < 0) {
          const FarTerms& terms = far_terms[far_seen++];
          if (terms.in_range) {
            energy += terms.energy;
            ++in_range;
            centre_force += terms.force;
            centre_flux += terms.flux;
          }
          continue;
        }
        const int g = pair_partner_[p];
        // A listed pair whose current spheres are farther apart than rc has no point pair in
        // range (s >= |c1 - c2| - r1 - r2): skip it. The factor 1 + 1e-9 keeps the test on the
        // safe side of round-off in the centres and radii, so the result is as without it.
        const double reach = sphere1_[f].radius + sphere2_[g].radius + kernel_.cutoff();
        if ((sphere1_[f].centre - sphere2_[g].centre).squaredNorm() >= reach * reach * (1.0 + 1e-9)) continue;
        const Vec<dim>* x2 = &x2_[static_cast<std::size_t>(g) * nq];
        const Vec<dim>* a2 = &a2_[static_cast<std::size_t>(g) * nq];
        Vec<dim>* force2 = four ? nullptr : chunk_force + static_cast<std::size_t>(g - lo) * nq;
        Vec<dim>* flux2 = four ? nullptr : chunk_flux + static_cast<std::size_t>(g - lo) * nq;
        AdhesionFourPointSums<dim>* sums2 = four ? chunk_sums + (g - lo) : nullptr;
        if (far) {
          const Vec<dim> dc = centre2_[g] - centre1_[f];
          const double dc_sq = dc.squaredNorm();
          if (dc_sq > far_lo_ * far_lo_) {
            // Far field (header): weight w of the centre pair, 1 - w of the point pairs.
            const double distance = std::sqrt(dc_sq);
            double w = 1.0;
            double dw = 0.0;  // dw/dD, 1/m
            if (distance < far_hi_) {
              const double t = (distance - far_lo_) / (far_hi_ - far_lo_);
              w = t * t * (3.0 - 2.0 * t);
              dw = 6.0 * t * (1.0 - t) / (far_hi_ - far_lo_);
            }
            double centre_energy = 0.0;
            if (dc_sq < rc_sq) {
              const KernelValue k = kernel_(dc_sq);
              const double a_dot = area1_[f].dot(area2_[g]);
              centre_energy = k.k * a_dot;
              ++in_range;
              const Vec<dim> f12 = (w * k.dk_over_s * a_dot) * dc;
              centre_force += f12;
              chunk_centre_force[g - lo] -= f12;
              centre_flux += (w * k.k) * area2_[g];
              chunk_centre_flux[g - lo] += (w * k.k) * area1_[f];
            }
            if (w == 1.0) {
              energy += centre_energy;
              continue;
            }
            const double near = 1.0 - w;
            double point_energy = 0.0;
            for (int q1 = 0; q1 < nq; ++q1) {
              for (int q2 = 0; q2 < nq; ++q2) {
                const Vec<dim> d = x2[q2] - x1[q1];
                const double s_sq = d.squaredNorm();
                if (s_sq >= rc_sq) continue;
                const KernelValue k = kernel_(s_sq);
                const double a_dot = a1[q1].dot(a2[q2]);
                point_energy += k.k * a_dot;
                ++in_range;
                const Vec<dim> f12 = (near * k.dk_over_s * a_dot) * d;
                const Vec<dim> flux12 = (near * k.k) * a2[q2];
                const Vec<dim> flux21 = (near * k.k) * a1[q1];
                if (four) {
                  for (int i = 0; i < dim; ++i) {
                    sums1.force[i][q1] += f12[i];
                    sums2->force[i][q2] -= f12[i];
                    sums1.flux[i][q1] += flux12[i];
                    sums2->flux[i][q2] += flux21[i];
                  }
                } else {
                  force[q1] += f12;
                  force2[q2] -= f12;
                  flux[q1] += flux12;
                  flux2[q2] += flux21;
                }
              }
            }
            energy += w * centre_energy + near * point_energy;
            const Vec<dim> blend = (dw * (centre_energy - point_energy) / distance) * dc;  // on c1
            centre_force += blend;
            chunk_centre_force[g - lo] -= blend;
            continue;
          }
        }
        if (four) {
          four_point_face_pair<dim>(x1, a1, points2_[g], kernel_, rc_sq, sums1, *sums2, energy_lanes, in_range_negated);
          continue;
        }
        for (int q1 = 0; q1 < nq; ++q1) {
          const Vec<dim> x_q1 = x1[q1];
          const Vec<dim> a_q1 = a1[q1];
          Vec<dim> force_q1 = Vec<dim>::Zero();
          Vec<dim> flux_q1 = Vec<dim>::Zero();
          for (int q2 = 0; q2 < nq; ++q2) {
            const Vec<dim> d = x2[q2] - x_q1;
            const double s_sq = d.squaredNorm();
            if (s_sq >= rc_sq) continue;
            const KernelValue k = kernel_(s_sq);
            const double a_dot = a_q1.dot(a2[q2]);
            energy += k.k * a_dot;
            ++in_range;
            const Vec<dim> f12 = (k.dk_over_s * a_dot) * d;  // on q1, / (b1 b2)
            force_q1 += f12;
            force2[q2] -= f12;
            flux_q1 += k.k * a2[q2];
            flux2[q2] += k.k * a_q1;
          }
          force[q1] += force_q1;
          flux[q1] += flux_q1;
        }
      }
      if (four) {
        for (int q = 0; q < 4; ++q) {
          for (int i = 0; i < dim; ++i) {
            force[q][i] = sums1.force[i][q];
            flux[q][i] = sums1.flux[i][q];
          }
        }
        energy += ((energy_lanes[0] + energy_lanes[1]) + energy_lanes[2]) + energy_lanes[3];
        in_range -= ((in_range_negated[0] + in_range_negated[1]) + in_range_negated[2]) + in_range_negated[3];
      }
      face_energy_[f] = energy;
      face_point_pairs_[f] = in_range;
      // Corner forces: -dPi/dx_i = b1 b2 sum_q [ N_i(q) f_q - d(a_q . C_q)/dx_i ].
      CornerForces& corner = corner1_[f];
      for (int a = 0; a < kCorners; ++a) corner[a].setZero();
      if (search_.a_begin(f + 1) > search_.a_begin(f)) {
        const FaceCorners<dim> corners = face_corners<dim>(xc, faces1[f]);
        for (int q = 0; q < nq; ++q) {
          const FaceGradient<dim> gradient = area_flux_gradient<dim>(corners, order_, q, flux[q]);
          for (int a = 0; a < kCorners; ++a) corner[a] += b1b2 * (shape_[q][a] * force[q] - gradient[a]);
        }
        if (far) {
          const FaceGradient<dim> gradient = area_flux_gradient<dim>(corners, 1, 0, centre_flux);
          for (int a = 0; a < kCorners; ++a) corner[a] += b1b2 * (centre_shape_[a] * centre_force - gradient[a]);
        }
      }
    }
  }

  // Substrate points: the chunks' copies summed in chunk order.
#pragma omp parallel for schedule(static) if (work > kParallelPointPairs)
  for (int g = 0; g < count2; ++g) {
    CornerForces& corner = corner2_[g];
    for (int a = 0; a < kCorners; ++a) corner[a].setZero();
    if (search_.b_begin(g + 1) == search_.b_begin(g)) continue;
    Vec<dim>* force = &force2_[static_cast<std::size_t>(g) * nq];
    Vec<dim>* flux = &flux2_[static_cast<std::size_t>(g) * nq];
    for (int q = 0; q < nq; ++q) {
      force[q].setZero();
      flux[q].setZero();
    }
    Vec<dim> centre_force = Vec<dim>::Zero();
    Vec<dim> centre_flux = Vec<dim>::Zero();
    for (int c = 0; c < kChunks; ++c) {
      if (g < chunk_lo_[c] || g > chunk_hi_[c]) continue;
      const std::size_t at = chunk_offset_[c] + static_cast<std::size_t>(g - chunk_lo_[c]) * nq;
      if (four) {
        const AdhesionFourPointSums<dim>& sums = chunk_sums_[at / 4];
        for (int q = 0; q < 4; ++q) {
          for (int i = 0; i < dim; ++i) {
            force[q][i] += sums.force[i][q];
            flux[q][i] += sums.flux[i][q];
          }
        }
      } else {
        for (int q = 0; q < nq; ++q) {
          force[q] += chunk_force_[at + q];
          flux[q] += chunk_flux_[at + q];
        }
      }
      if (far) {
        centre_force += chunk_centre_force_[at / nq];
        centre_flux += chunk_centre_flux_[at / nq];
      }
    }
    const FaceCorners<dim> corners = face_corners<dim>(xs, faces2[g]);
    const double strength = strength2_.empty() ? 1.0 : strength2_[g];  // d(s a . C)/dY = s d(a . C)/dY
    for (int q = 0; q < nq; ++q) {
      const FaceGradient<dim> gradient = area_flux_gradient<dim>(corners, order_, q, Vec<dim>(strength * flux[q]));
      for (int a = 0; a < kCorners; ++a) corner[a] += b1b2 * (shape_[q][a] * force[q] - gradient[a]);
    }
    if (far) {
      const FaceGradient<dim> gradient = area_flux_gradient<dim>(corners, 1, 0, Vec<dim>(strength * centre_flux));
      for (int a = 0; a < kCorners; ++a) corner[a] += b1b2 * (centre_shape_[a] * centre_force - gradient[a]);
    }
  }

  double energy = 0.0;
  long long in_range = 0;
  for (int f = 0; f < count1; ++f) {
    energy += face_energy_[f];
    in_range += face_point_pairs_[f];
  }
  energy_ = b1b2 * energy;
  point_pairs_ = in_range;
  remember_positions(state);
  return energy_;
}

template <int dim>
void AdhesionTerm<dim>::add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) {
  evaluate(state);
  // Serial scatter in face order: a node's sum does not depend on the thread count.
  const std::vector<Face>& faces1 = search_.faces_a();
  const std::vector<Face>& faces2 = search_.faces_b();
  std::vector<Vec<dim>>& cell = forces[cell_body_];
  std::vector<Vec<dim>>& substrate = forces[substrate_body_];
  for (std::size_t f = 0; f < faces1.size(); ++f) {
    for (int a = 0; a < kCorners; ++a) cell[faces1[f][a]] += corner1_[f][a];
  }
  for (std::size_t g = 0; g < faces2.size(); ++g) {
    for (int a = 0; a < kCorners; ++a) substrate[faces2[g][a]] += corner2_[g][a];
  }
}

template <int dim>
TermEnergy AdhesionTerm<dim>::energy(const SystemState<dim>& state) const {
  if (positions_unchanged(state)) return {energy_, 0.0};
  return {evaluate(state), 0.0};
}

template <int dim>
std::vector<StepLimit> AdhesionTerm<dim>::step_limits(const SystemState<dim>& state) const {
  // The strongest substrate face's well: the flat-gap stiffness is linear in eps.
  FlatGapLaw strongest = law_;
  strongest.lj.epsilon *= strongest_;
  return {adhesion_step_limit<dim>(state, strongest, cell_body_, search_.faces_a(), substrate_body_, search_.faces_b(),
                                   order_)};
}

template <int dim>
TermStateArrays AdhesionTerm<dim>::internal_state() const {
  if (search_.build_count() == 0) return {};  // never built: the next update builds it
  return {{"pair_list_built_cell_m", flatten_vectors<dim>(search_.built_positions_a())},
          {"pair_list_built_substrate_m", flatten_vectors<dim>(search_.built_positions_b())},
          {"pair_list_builds", {static_cast<double>(search_.build_count())}}};
}

template <int dim>
void AdhesionTerm<dim>::restore_internal_state(const TermStateArrays& arrays) {
  const std::vector<double>* cell = find_state_array(arrays, "pair_list_built_cell_m");
  const std::vector<double>* substrate = find_state_array(arrays, "pair_list_built_substrate_m");
  const std::vector<double>* builds = find_state_array(arrays, "pair_list_builds");
  if (!cell || !substrate || !builds || builds->size() != 1) return;
  search_.restore_build(unflatten_vectors<dim>(*cell), unflatten_vectors<dim>(*substrate),
                        static_cast<long long>((*builds)[0]));
  evaluated_ = false;  // the cached evaluation belongs to no state now
}

template class AdhesionTerm<2>;
template class AdhesionTerm<3>;

}  // namespace cellspread
