#include "adhesion/axisymmetric_adhesion_term.hpp"

#include "adhesion/adhesion_term.hpp"
#include "fem/face.hpp"
#include "util/simd.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace cellspread {

namespace {

constexpr double pi = std::numbers::pi;
using KernelConstants = RingPairQuadrature::KernelConstants;
using NodeLanes = RingPairQuadrature::NodeLanes;

/// Ring pairs per evaluation below which their integrals are taken on one thread: a pair costs
/// about 0.4 us, so a team pays from about 0.4 ms of work, where its fork and barrier stay small
/// even when the cores are shared with other work.
constexpr std::size_t kParallelRingPairs = 1024;

// exp, sqrt, cos and sin on four lanes, lane by lane (out-parameters: a 32-byte vector returned
// from a function compiled for SSE2 changes the ABI).
[[gnu::always_inline]] inline void exponential(const Lanes4& x, Lanes4& y) {
  for (int l = 0; l < 4; ++l) y[l] = std::exp(x[l]);
}
[[gnu::always_inline]] inline void square_root(const Lanes4& x, Lanes4& y) {
  for (int l = 0; l < 4; ++l) y[l] = std::sqrt(x[l]);
}
[[gnu::always_inline]] inline void cosine_and_sine(const Lanes4& x, Lanes4& c, Lanes4& s) {
  for (int l = 0; l < 4; ++l) {
    c[l] = std::cos(x[l]);
    s[l] = std::sin(x[l]);
  }
}

/// Half-ring sums Int_0^pi K_c dphi ("plain") and Int_0^pi K_c cos(phi) dphi ("cosine") of the
/// rule, each with its derivatives by P = r1 r2 and Q = s_min^2: forward-mode differentiation
/// by hand, every quantity of a node carried with its two tangents, through the node positions
/// (which move with P and Q) as well as the integrand.
struct HalfRingSums {
  double plain = 0.0, plain_p = 0.0, plain_q = 0.0;
  double cosine = 0.0, cosine_p = 0.0, cosine_q = 0.0;
};

/// HalfRingSums over four nodes side by side.
struct HalfRingLanes {
  Lanes4 plain{}, plain_p{}, plain_q{};
  Lanes4 cosine{}, cosine_p{}, cosine_q{};
};

/// K_c(s) = K(s) - K(rc) - (s - rc) K'(rc) and K_c'(s) = K'(s) - K'(rc) from s and
/// x^2 = (s0 / s)^2, continued analytically beyond rc (the nodes lie inside it).
template <class Value>
[[gnu::always_inline]] inline void cutoff_kernel(const KernelConstants& kernel, const Value& s, const Value& x2,
                                                 Value& k, Value& slope) {
  const Value x4 = x2 * x2;
  const Value x6 = x4 * x2;
  k = x4 * (kernel.k_low + kernel.k_high * x6) - (s - kernel.cutoff) * kernel.dk_rc - kernel.k_rc;
  slope = s * x6 * (kernel.d_low + kernel.d_high * x6) - kernel.dk_rc;
}

/// Adds one batch of nodes to the half-ring sums: the kernel-weighted f and its tangents by P
/// and Q, plain and times cos(phi) (with the tangents of cos(phi)).
[[gnu::always_inline]] inline void accumulate(const Lanes4& f, const Lanes4& f_p, const Lanes4& f_q,
                                              const Lanes4& cosine, const Lanes4& cosine_p, const Lanes4& cosine_q,
                                              HalfRingLanes& sums) {
  sums.plain += f;
  sums.plain_p += f_p;
  sums.plain_q += f_q;
  sums.cosine += f * cosine;
  sums.cosine_p += f_p * cosine + f * cosine_p;
  sums.cosine_q += f_q * cosine + f * cosine_q;
}

/// What part 1's nodes share: c = s_min sinh t for t in [0, t_end], and the tangents by P, Q.
struct ChordPart {
  double s_min, s_min_q;          // s_min, d s_min / dQ
  double t_end, t_end_p, t_end_q;  // asinh(c_a / s_min) and its tangents
  double four_p, inv_p;            // 4 P, 1 / P
};

/// Part 1 at nodes u (in [0, 1]) with Gauss weights `weight`: s = s_min cosh t, c = s_min sinh t,
/// dphi/dt = 2 s / sqrt(4P - c^2), cos(phi) = 1 - c^2 / (2P).
[[gnu::always_inline]] inline void chord_nodes(const KernelConstants& kernel, const ChordPart& part, const Lanes4& u,
                                               const Lanes4& weight, HalfRingLanes& sums) {
  using Value = Lanes4;
  const Value t = part.t_end * u;
  const Value t_p = part.t_end_p * u;
  const Value t_q = part.t_end_q * u;
  Value e;
  exponential(t, e);
  const Value inv_e = 1.0 / e;
  const Value ch = 0.5 * (e + inv_e);
  const Value sh = 0.5 * (e - inv_e);
  const Value s = part.s_min * ch;
  const Value c = part.s_min * sh;
  const Value s_p = c * t_p;  // ds/dt = c, dc/dt = s
  const Value s_q = c * t_q + ch * part.s_min_q;
  const Value c_p = s * t_p;
  const Value c_q = s * t_q + sh * part.s_min_q;
  const Value c_sq = c * c;
  Value rho;  // sqrt(4P - c^2)
  square_root(part.four_p - c_sq, rho);
  const Value inv_s_rho = 1.0 / (s * rho);  // one division for 1/s and 1/rho
  const Value inv_s = rho * inv_s_rho;
  const Value inv_rho = s * inv_s_rho;
  const Value inv_rho_sq = inv_rho * inv_rho;
  const Value jacobian = 2.0 * s * inv_rho;  // dphi/dt
  // d ln(dphi/dt) = ds / s - d(rho^2) / (2 rho^2), d(rho^2) = 4 dP - 2 c dc.
  const Value log_jacobian_p = s_p * inv_s - (2.0 - c * c_p) * inv_rho_sq;
  const Value log_jacobian_q = s_q * inv_s + c * c_q * inv_rho_sq;
  const Value cosine = 1.0 - 0.5 * c_sq * part.inv_p;
  const Value cosine_p = (0.5 * c_sq * part.inv_p - c * c_p) * part.inv_p;
  const Value cosine_q = -(c * c_q) * part.inv_p;
  Value k, slope;
  cutoff_kernel(kernel, s, kernel.s0_sq * (inv_s * inv_s), k, slope);
  const Value omega = part.t_end * weight;  // the node's weight on [0, t_end]
  const Value k_jacobian = k * jacobian;
  const Value f = k_jacobian * omega;
  const Value slope_jacobian_omega = slope * jacobian * omega;
  const Value f_p = slope_jacobian_omega * s_p + f * log_jacobian_p + k_jacobian * (part.t_end_p * weight);
  const Value f_q = slope_jacobian_omega * s_q + f * log_jacobian_q + k_jacobian * (part.t_end_q * weight);
  accumulate(f, f_p, f_q, cosine, cosine_p, cosine_q, sums);
}

/// What part 2's nodes share: phi in [pi/3, pi/3 + span], and the tangents by P, Q.
struct AnglePart {
  double p, q;
  double span, span_p, span_q;
};

/// Part 2 at nodes u with weights `weight`: phi = pi/3 + span u, s^2 = Q + 2P (1 - cos phi).
[[gnu::always_inline]] inline void angle_nodes(const KernelConstants& kernel, const AnglePart& part, const Lanes4& u,
                                               const Lanes4& weight, HalfRingLanes& sums) {
  using Value = Lanes4;
  const Value phi = pi / 3.0 + part.span * u;
  Value cosine, sine;
  cosine_and_sine(phi, cosine, sine);
  const Value cosine_p = -(sine * (part.span_p * u));
  const Value cosine_q = -(sine * (part.span_q * u));
  const Value s_sq = part.q + 2.0 * part.p * (1.0 - cosine);
  Value s;
  square_root(s_sq, s);
  const Value inv_s = 1.0 / s;
  const Value s_p = (1.0 - cosine - part.p * cosine_p) * inv_s;  // (d s^2 / dP) / (2 s)
  const Value s_q = (0.5 - part.p * cosine_q) * inv_s;
  Value k, slope;
  cutoff_kernel(kernel, s, kernel.s0_sq * (inv_s * inv_s), k, slope);
  const Value omega = part.span * weight;
  const Value f = k * omega;
  const Value f_p = slope * omega * s_p + k * (part.span_p * weight);
  const Value f_q = slope * omega * s_q + k * (part.span_q * weight);
  accumulate(f, f_p, f_q, cosine, cosine_p, cosine_q, sums);
}

/// The lanes' sum, lane 0 first.
double lane_sum(const Lanes4& lanes) { return ((lanes[0] + lanes[1]) + lanes[2]) + lanes[3]; }

/// Both parts of the rule at P = r1 r2 > 0 and 0 < Q < rc^2: the half-ring sums. The nodes run
/// four at a time (padded with zero weights); compiled for AVX2 and the baseline (util/simd.hpp).
CELLSPREAD_SIMD_CLONES void half_ring_sums(const KernelConstants& kernel, double p, double q,
                                           const std::vector<NodeLanes>& chord_rule,
                                           const std::vector<NodeLanes>& angle_rule, HalfRingSums& out) {
  const double rc = kernel.cutoff;
  const double root_p = std::sqrt(p);               // the chord is c = 2 sqrt(P) sin(phi/2)
  const double s_min = std::sqrt(q);                // the rings' meridional distance
  const double chord_max = std::sqrt(rc * rc - q);  // the chord at which s = rc
  HalfRingLanes sums;

  // Part 1, chords 0 <= c <= c_a = min(c_max, sqrt(P)).
  double chord_end, chord_end_p, chord_end_q;
  if (chord_max < root_p) {
    chord_end = chord_max, chord_end_p = 0.0, chord_end_q = -0.5 / chord_max;
  } else {
    chord_end = root_p, chord_end_p = 0.5 / root_p, chord_end_q = 0.0;
  }
  const double ratio = chord_end / s_min;
  const double ratio_p = chord_end_p / s_min;
  const double ratio_q = chord_end_q / s_min - 0.5 * ratio / q;
  const double inv_hypot = 1.0 / std::sqrt(1.0 + ratio * ratio);  // d asinh(m) / dm
  const ChordPart chord{s_min, 0.5 / s_min, std::asinh(ratio), ratio_p * inv_hypot, ratio_q * inv_hypot, 4.0 * p, 1.0 / p};
  for (const NodeLanes& nodes : chord_rule) chord_nodes(kernel, chord, nodes.u, nodes.weight, sums);

  // Part 2, pi/3 <= phi <= phi_end, only when the range reaches beyond the chord sqrt(P).
  if (chord_max > root_p) {
    const double half_ratio = chord_max / (2.0 * root_p);  // sin(phi_end / 2)
    double phi_end = pi, phi_end_p = 0.0, phi_end_q = 0.0;   // the whole ring in range
    if (half_ratio < 1.0) {
      const double d_asin = 2.0 / std::sqrt(1.0 - half_ratio * half_ratio);
      phi_end = 2.0 * std::asin(half_ratio);
      phi_end_p = d_asin * (-0.5 * half_ratio / p);
      phi_end_q = d_asin * (-0.25 / (root_p * chord_max));
    }
    const AnglePart angle{p, q, phi_end - pi / 3.0, phi_end_p, phi_end_q};
    for (const NodeLanes& nodes : angle_rule) angle_nodes(kernel, angle, nodes.u, nodes.weight, sums);
  }
  out = {lane_sum(sums.plain),  lane_sum(sums.plain_p),  lane_sum(sums.plain_q),
         lane_sum(sums.cosine), lane_sum(sums.cosine_p), lane_sum(sums.cosine_q)};
}

/// The n-point Gauss-Legendre rule mapped onto [0, 1] (weights summing to 1), padded to a
/// multiple of four with nodes at 1/2 of weight 0, four to a Lanes4. Newton's method on P_n
/// from Tricomi's first guess converges to the last bit in a few steps.
std::vector<NodeLanes> gauss_legendre_lanes(int n) {
  std::vector<NodeLanes> rule((n + 3) / 4, NodeLanes{{0.5, 0.5, 0.5, 0.5}, {0.0, 0.0, 0.0, 0.0}});
  const auto legendre = [n](double x, double& p_n, double& p_n_minus_1) {
    double p0 = 1.0, p1 = x;
    for (int k = 2; k <= n; ++k) {
      const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
      p0 = p1;
      p1 = p2;
    }
    p_n = p1;
    p_n_minus_1 = p0;
  };
  for (int i = 0; i < n; ++i) {
    double x = std::cos(pi * (i + 0.75) / (n + 0.5));
    for (int iteration = 0; iteration < 100; ++iteration) {
      double p_n, p_previous;
      legendre(x, p_n, p_previous);
      const double step = p_n / (n * (x * p_n - p_previous) / (x * x - 1.0));
      x -= step;
      if (std::fabs(step) < 1e-17) break;
    }
    double p_n, p_previous;
    legendre(x, p_n, p_previous);
    const double derivative = n * (x * p_n - p_previous) / (x * x - 1.0);
    const int at = n - 1 - i;  // increasing u
    rule[at / 4].u[at % 4] = 0.5 * (1.0 + x);
    rule[at / 4].weight[at % 4] = 1.0 / ((1.0 - x * x) * derivative * derivative);  // half of 2 / ((1 - x^2) P_n'^2)
  }
  return rule;
}

}  // namespace

RingPairQuadrature::RingPairQuadrature(const LennardJones& lj, double cutoff, int chord_points, int angle_points)
    : cutoff_(cutoff), chord_points_(chord_points), angle_points_(angle_points) {
  if (!(cutoff > 0.0) || !(lj.sigma0 > 0.0) || !std::isfinite(cutoff)) {
    throw std::invalid_argument("RingPairQuadrature: need a finite rc > 0 and s0 > 0");
  }
  if (chord_points < 1 || chord_points > kMaxPoints || angle_points < 1 || angle_points > kMaxPoints) {
    throw std::invalid_argument("RingPairQuadrature: the node counts must be 1 to 64");
  }
  const double eps = lj.epsilon, s0 = lj.sigma0;
  kernel_ = {s0 * s0,          eps * s0 * s0 / 6.0,  -eps * s0 * s0 / 90.0, -2.0 * eps / 3.0, eps / 9.0,
             surface_kernel(lj, cutoff, 3), surface_kernel_derivative(lj, cutoff, 3), cutoff};
  chord_nodes_ = gauss_legendre_lanes(chord_points);
  angle_nodes_ = gauss_legendre_lanes(angle_points);
}

RingPairIntegrals RingPairQuadrature::operator()(double r1, double r2, double dz) const {
  const double dr = r1 - r2;
  const double q = dr * dr + dz * dz;
  const double p = r1 * r2;
  RingPairIntegrals result;
  if (!(q < cutoff_ * cutoff_) || !(r1 > 0.0 && r2 > 0.0)) return result;  // out of range, or a ring of no radius
  HalfRingSums half;
  half_ring_sums(kernel_, p, q, chord_nodes_, angle_nodes_, half);
  // The integrand is even in phi: Int_0^2pi = 2 Int_0^pi. W = 2 P Int_0^pi K_c cos, V = 2 P Int_0^pi K_c.
  const double w_p = 2.0 * (half.cosine + p * half.cosine_p), w_q = 2.0 * p * half.cosine_q;
  const double v_p = 2.0 * (half.plain + p * half.plain_p), v_q = 2.0 * p * half.plain_q;
  result.cos_weighted = 2.0 * p * half.cosine;
  result.plain = 2.0 * p * half.plain;
  // dP/d(r1, r2, dz) = (r2, r1, 0), dQ/d(r1, r2, dz) = 2 (dr, -dr, dz).
  result.cos_weighted_gradient = {w_p * r2 + 2.0 * dr * w_q, w_p * r1 - 2.0 * dr * w_q, 2.0 * dz * w_q};
  result.plain_gradient = {v_p * r2 + 2.0 * dr * v_q, v_p * r1 - 2.0 * dr * v_q, 2.0 * dz * v_q};
  result.in_range = true;
  return result;
}

AxisymmetricAdhesionTerm::AxisymmetricAdhesionTerm(int cell_body, int substrate_body, std::vector<Face> cell_faces,
                                                   std::vector<Face> substrate_faces, const FlatGapLaw& law,
                                                   double cutoff, double skin, int order)
    : cell_body_(cell_body),
      substrate_body_(substrate_body),
      law_(law),
      rings_(law.lj, cutoff),
      order_(order),
      points_per_face_(order),
      search_(std::move(cell_faces), std::move(substrate_faces), cutoff, skin) {
  if (cell_body < 0 || substrate_body < 0 || cell_body == substrate_body) {
    throw std::invalid_argument("AxisymmetricAdhesionTerm: the cell and substrate body indices must be distinct and >= 0");
  }
  if (order < 1 || order > kMaxFaceQuadratureOrder) {
    throw std::invalid_argument("AxisymmetricAdhesionTerm: the face quadrature order must be 1 to " +
                                std::to_string(kMaxFaceQuadratureOrder));
  }
  if (!(law.beta_1 > 0.0) || !(law.beta_2 > 0.0) || !(law.lj.epsilon > 0.0) || !(law.lj.sigma0 > 0.0)) {
    throw std::invalid_argument("AxisymmetricAdhesionTerm: beta_1, beta_2, epsilon and sigma0 must be > 0");
  }
  const FaceCorners<2> any{};
  for (int q = 0; q < points_per_face_; ++q) shape_[q] = face_point<2>(any, order_, q).shape;
  const std::size_t n1 = search_.faces_a().size() * points_per_face_;
  const std::size_t n2 = search_.faces_b().size() * points_per_face_;
  x1_.resize(n1);
  a1_.resize(n1);
  gradient1_.resize(n1);
  flux1_.resize(n1);
  x2_.resize(n2);
  a2_.resize(n2);
  gradient2_.resize(n2);
  flux2_.resize(n2);
  sphere1_.resize(search_.faces_a().size());
  sphere2_.resize(search_.faces_b().size());
  corner1_.resize(search_.faces_a().size());
  corner2_.resize(search_.faces_b().size());
}

bool AxisymmetricAdhesionTerm::positions_unchanged(const SystemState<2>& state) const {
  if (!evaluated_) return false;
  return state.bodies[cell_body_].x == remembered_cell_ && state.bodies[substrate_body_].x == remembered_substrate_;
}

double AxisymmetricAdhesionTerm::evaluate(const SystemState<2>& state) const {
  const std::vector<Vec<2>>& xc = state.bodies[cell_body_].x;
  const std::vector<Vec<2>>& xs = state.bodies[substrate_body_].x;
  search_.update(xc, xs);
  const std::vector<Face>& faces1 = search_.faces_a();
  const std::vector<Face>& faces2 = search_.faces_b();
  const int nq = points_per_face_;

  // Face points: position and planar area vector (the rings' radii enter through W and V).
  const auto face_points = [&](const std::vector<Face>& faces, const std::vector<Vec<2>>& x,
                               std::vector<FaceSphere<2>>& spheres, std::vector<Vec<2>>& points,
                               std::vector<Vec<2>>& areas) {
    for (std::size_t f = 0; f < faces.size(); ++f) {
      spheres[f] = face_bounding_sphere<2>(faces[f], x);
      const FaceCorners<2> corners = face_corners<2>(x, faces[f]);
      for (int q = 0; q < nq; ++q) {
        const FacePoint<2> point = face_point<2>(corners, order_, q);
        points[f * nq + q] = point.x;
        areas[f * nq + q] = point.area;
      }
    }
  };
  face_points(faces1, xc, sphere1_, x1_, a1_);
  face_points(faces2, xs, sphere2_, x2_, a2_);
  std::fill(gradient1_.begin(), gradient1_.end(), Vec<2>::Zero());
  std::fill(flux1_.begin(), flux1_.end(), Vec<2>::Zero());
  std::fill(gradient2_.begin(), gradient2_.end(), Vec<2>::Zero());
  std::fill(flux2_.begin(), flux2_.end(), Vec<2>::Zero());

  // The point pairs within rc in the meridional plane, in a fixed order: cell faces in order,
  // each one's listed partners in increasing index, point by point. Extra listed pairs add no
  // entry, so the list, and every sum below, does not depend on when the Verlet list was built.
  const double rc = rings_.cutoff();
  const double rc_sq = rc * rc;
  point_pairs_.clear();
  for (std::size_t f = 0; f < faces1.size(); ++f) {
    for (int p = search_.a_begin(static_cast<int>(f)); p < search_.a_begin(static_cast<int>(f) + 1); ++p) {
      const int g = search_.partner(p);
      // Spheres farther apart than rc in the meridional plane hold no ring pair in range (the
      // meridional distance bounds every 3D distance between two rings from below); the factor
      // keeps the test on the safe side of round-off, so the result is as without it.
      const double reach = sphere1_[f].radius + sphere2_[g].radius + rc;
      if ((sphere1_[f].centre - sphere2_[g].centre).squaredNorm() >= reach * reach * (1.0 + 1e-9)) continue;
      for (int q1 = 0; q1 < nq; ++q1) {
        const int i1 = static_cast<int>(f) * nq + q1;
        for (int q2 = 0; q2 < nq; ++q2) {
          const int i2 = g * nq + q2;
          if ((x2_[i2] - x1_[i1]).squaredNorm() < rc_sq) point_pairs_.push_back({i1, i2});
        }
      }
    }
  }

  // The ring pairs' integrals, independent of each other: on the team when there are enough.
  const std::size_t count = point_pairs_.size();
  rings_of_pairs_.resize(count);
#pragma omp parallel for schedule(static) if (count > kParallelRingPairs)
  for (std::size_t k = 0; k < count; ++k) {
    const Vec<2>& x1 = x1_[point_pairs_[k].cell];
    const Vec<2>& x2 = x2_[point_pairs_[k].substrate];
    rings_of_pairs_[k] = rings_(x1[0], x2[0], x2[1] - x1[1]);
  }

  // Their sums into the points, serially in the list's order.
  double energy = 0.0;  // sum of A W + B V, Pi over 2 pi b1 b2
  long long pairs = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const RingPairIntegrals& ring = rings_of_pairs_[k];
    if (!ring.in_range) continue;
    const int i1 = point_pairs_[k].cell, i2 = point_pairs_[k].substrate;
    const Vec<2>& a1 = a1_[i1];
    const Vec<2>& a2 = a2_[i2];
    const double radial = a1[0] * a2[0];  // A
    const double axial = a1[1] * a2[1];   // B
    energy += radial * ring.cos_weighted + axial * ring.plain;
    ++pairs;
    const Eigen::Vector3d gradient = radial * ring.cos_weighted_gradient + axial * ring.plain_gradient;
    gradient1_[i1] += Vec<2>(gradient[0], -gradient[2]);  // d/d(r1, z1): dz = z2 - z1
    gradient2_[i2] += Vec<2>(gradient[1], gradient[2]);
    flux1_[i1] += Vec<2>(a2[0] * ring.cos_weighted, a2[1] * ring.plain);  // d/da1
    flux2_[i2] += Vec<2>(a1[0] * ring.cos_weighted, a1[1] * ring.plain);
  }

  // Corner forces: F_i = -2 pi b1 b2 sum_q [N_i(q) g_q + d(a_q . C_q)/dx_i], g_q and C_q the
  // points' sums above (dPi/dx_q and dPi/da_q over 2 pi b1 b2).
  const double scale = 2.0 * pi * law_.beta_1 * law_.beta_2;
  const auto corner_forces = [&](const std::vector<Face>& faces, const std::vector<Vec<2>>& x,
                                 const std::vector<Vec<2>>& gradients, const std::vector<Vec<2>>& fluxes,
                                 std::vector<CornerForces>& corners_out) {
    for (std::size_t f = 0; f < faces.size(); ++f) {
      CornerForces& corner = corners_out[f];
      for (Vec<2>& value : corner) value.setZero();
      const FaceCorners<2> corners = face_corners<2>(x, faces[f]);
      for (int q = 0; q < nq; ++q) {
        const std::size_t i = f * nq + q;
        if (gradients[i].isZero(0.0) && fluxes[i].isZero(0.0)) continue;  // no ring in range
        const FaceGradient<2> area_gradient = area_flux_gradient<2>(corners, order_, q, fluxes[i]);
        for (int a = 0; a < Mesh<2>::nodes_per_face; ++a) {
          corner[a] -= scale * (shape_[q][a] * gradients[i] + area_gradient[a]);
        }
      }
    }
  };
  corner_forces(faces1, xc, gradient1_, flux1_, corner1_);
  corner_forces(faces2, xs, gradient2_, flux2_, corner2_);

  energy_ = scale * energy;
  ring_pairs_ = pairs;
  remembered_cell_ = xc;
  remembered_substrate_ = xs;
  evaluated_ = true;
  return energy_;
}

void AxisymmetricAdhesionTerm::scatter(BodyForces<2>& forces) const {
  // Serial, in face order: a node's sum does not depend on the thread count.
  const std::vector<Face>& faces1 = search_.faces_a();
  const std::vector<Face>& faces2 = search_.faces_b();
  std::vector<Vec<2>>& cell = forces[cell_body_];
  std::vector<Vec<2>>& substrate = forces[substrate_body_];
  for (std::size_t f = 0; f < faces1.size(); ++f) {
    for (int a = 0; a < Mesh<2>::nodes_per_face; ++a) cell[faces1[f][a]] += corner1_[f][a];
  }
  for (std::size_t g = 0; g < faces2.size(); ++g) {
    for (int a = 0; a < Mesh<2>::nodes_per_face; ++a) substrate[faces2[g][a]] += corner2_[g][a];
  }
}

void AxisymmetricAdhesionTerm::add_forces(const SystemState<2>& state, BodyForces<2>& forces) {
  evaluate(state);
  scatter(forces);
}

TermEvaluation AxisymmetricAdhesionTerm::add_forces_and_evaluate(const SystemState<2>& state, BodyForces<2>& forces) {
  const double stored = evaluate(state);
  scatter(forces);
  return {TermEnergy{stored, 0.0, 0.0}, std::nullopt};
}

TermEnergy AxisymmetricAdhesionTerm::energy(const SystemState<2>& state) const {
  if (positions_unchanged(state)) return {energy_, 0.0};
  return {evaluate(state), 0.0};
}

std::vector<StepLimit> AxisymmetricAdhesionTerm::step_limits(const SystemState<2>& state) const {
  return {adhesion_step_limit<2>(state, law_, cell_body_, search_.faces_a(), substrate_body_, search_.faces_b(), order_,
                                 SurfaceGeometry::revolved)};
}

}  // namespace cellspread
