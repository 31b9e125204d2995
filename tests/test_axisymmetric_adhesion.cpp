// Unit tests of the adhesion between surfaces of revolution (adhesion/axisymmetric_adhesion_term.hpp):
// the azimuthal ring-pair rule against adaptive quadrature and against its own derivative, the
// nodal forces against central differences of the energy, the symmetries the energy keeps,
// flat discs against the cutoff flat-gap law, and a sphere over a flat against the closed
// surface-surface integral and against the 3D AdhesionTerm on the same surfaces.

#include "adhesion/adhesion_term.hpp"
#include "adhesion/axisymmetric_adhesion_term.hpp"
#include "adhesion/surface_energy_kernel.hpp"
#include "fem/face.hpp"
#include "helpers/adhesion_law.hpp"
#include "helpers/bodies.hpp"
#include "helpers/threads.hpp"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

namespace {

using namespace cellspread;
using fixtures::body_at_rest;
using fixtures::with_threads;
using fixtures::zero_forces;

constexpr double pi = std::numbers::pi;
constexpr double s0 = 1.0e-6;  // m

// The shared law (helpers/adhesion_law.hpp): w = 0.01 J/m^2 at sigma0 = s0.
FlatGapLaw test_law() { return fixtures::adhesion_test_law(s0); }

// ---------------------------------------------------------------------------------------------
// The ring-pair rule

/// W and V by adaptive quadrature in phi (GSL QAGP, the peak of width s_min / sqrt(r1 r2)
/// split off by breakpoints), and r1 r2 Int |K_c| dphi, the scale of the rule's error.
struct ReferenceIntegrals {
  double cos_weighted, plain, magnitude;
};

ReferenceIntegrals adaptive_ring_integrals(const LennardJones& lj, double rc, double r1, double r2, double dz) {
  struct Integrand {
    const LennardJones* lj;
    double rc, r1, r2, dz;
    int weight;  // 0: cos(phi), 1: 1, 2: |K_c|
  };
  const auto evaluate = [](double phi, void* parameters) {
    const Integrand& in = *static_cast<Integrand*>(parameters);
    const double half_sine = std::sin(0.5 * phi);  // s^2 without the cancellation of r^2 - 2 r r cos
    const double s = std::sqrt((in.r1 - in.r2) * (in.r1 - in.r2) + 4.0 * in.r1 * in.r2 * half_sine * half_sine +
                               in.dz * in.dz);
    const double k = cutoff_surface_kernel(*in.lj, s, in.rc, 3);
    return in.weight == 0 ? k * std::cos(phi) : in.weight == 1 ? k : std::fabs(k);
  };
  const double s_min = std::hypot(r1 - r2, dz);
  const double ratio = (rc * rc - s_min * s_min) / (4.0 * r1 * r2);
  const double phi_end = ratio >= 1.0 ? pi : 2.0 * std::asin(std::sqrt(ratio));
  std::vector<double> breaks{0.0};
  for (double m = 0.3; m * s_min / std::sqrt(r1 * r2) < phi_end; m *= 2.0) breaks.push_back(m * s_min / std::sqrt(r1 * r2));
  breaks.push_back(phi_end);
  gsl_error_handler_t* previous = gsl_set_error_handler_off();
  gsl_integration_workspace* workspace = gsl_integration_workspace_alloc(20000);
  double values[3];
  for (int weight = 0; weight < 3; ++weight) {
    Integrand integrand{&lj, rc, r1, r2, dz, weight};
    gsl_function function{evaluate, &integrand};
    double error = 0.0;
    // GSL_EROUND (round-off caps the estimate near 1e-15) is expected; the value stands.
    gsl_integration_qagp(&function, breaks.data(), breaks.size(), 0.0, 2e-14, 20000, workspace, &values[weight], &error);
    values[weight] *= 2.0 * r1 * r2;  // Int_0^2pi = 2 Int_0^pi
  }
  gsl_integration_workspace_free(workspace);
  gsl_set_error_handler(previous);
  return {values[0], values[1], values[2]};
}

/// The grid of ring pairs the rule is measured on (units of s0): from near the axis to far
/// from it, coaxial to 3 s0 apart in r, gaps from the repulsive core (0.4 s0) to 4 s0.
template <class Visit>
void for_each_ring_pair(double rc, Visit&& visit) {
  for (const double r1 : {0.003, 0.05, 0.3, 1.0, 2.0, 3.0, 5.0, 10.0, 30.0, 1e4}) {
    for (const double dr : {0.0, 0.2, 0.7, 1.5, 3.0}) {
      for (const double dz : {0.4, 0.5, 0.6, 0.8, 1.0, 1.5, 2.5, 4.0}) {
        if ((dr * dr + dz * dz) * s0 * s0 < rc * rc) visit(r1 * s0, (r1 + dr) * s0, dz * s0);
      }
    }
  }
}

TEST(AxisymmetricAdhesion, RingPairRuleMatchesAdaptiveQuadrature) {
  const LennardJones lj = test_law().lj;
  // Bounds a few times the worst errors measured for the header (7.4e-14, 4.1e-13, 2.6e-12 at
  // rc = 2, 3, 5 s0, on this grid as on a wider one).
  const std::pair<double, double> cases[] = {{2.0, 5e-13}, {3.0, 2e-12}, {5.0, 1e-11}};
  for (const auto& [rc_over_s0, bound] : cases) {
    const double rc = rc_over_s0 * s0;
    const RingPairQuadrature rule(lj, rc);
    double worst = 0.0;
    int count = 0;
    for_each_ring_pair(rc, [&](double r1, double r2, double dz) {
      const ReferenceIntegrals reference = adaptive_ring_integrals(lj, rc, r1, r2, dz);
      const RingPairIntegrals ring = rule(r1, r2, dz);
      ASSERT_TRUE(ring.in_range);
      const double error = std::max(std::fabs(ring.cos_weighted - reference.cos_weighted),
                                    std::fabs(ring.plain - reference.plain)) / reference.magnitude;
      worst = std::max(worst, error);
      ++count;
    });
    std::printf("  rc = %.0f s0: %d ring pairs, worst |rule - adaptive| / r1 r2 Int|K_c| = %.2e\n", rc_over_s0, count,
                worst);
    EXPECT_LT(worst, bound) << rc_over_s0;
  }
}

TEST(AxisymmetricAdhesion, RingPairRuleConvergesWithItsNodes) {
  // The rule's error falls with the node counts (the defaults are not a lucky point).
  const LennardJones lj = test_law().lj;
  const double rc = 5.0 * s0;
  double previous = std::numeric_limits<double>::infinity();
  for (const int chord_points : {8, 12, 16, 20}) {
    const RingPairQuadrature rule(lj, rc, chord_points, 12);
    double worst = 0.0;
    for_each_ring_pair(rc, [&](double r1, double r2, double dz) {
      const ReferenceIntegrals reference = adaptive_ring_integrals(lj, rc, r1, r2, dz);
      const RingPairIntegrals ring = rule(r1, r2, dz);
      worst = std::max(worst, std::fabs(ring.plain - reference.plain) / reference.magnitude);
    });
    std::printf("  %2d chord nodes: worst relative error %.2e\n", chord_points, worst);
    EXPECT_LT(worst, 0.05 * previous) << chord_points;
    previous = worst;
  }
}

TEST(AxisymmetricAdhesion, RingPairGradientIsTheRulesDerivative) {
  // The rule's gradient against central differences of the rule itself (nodes move with the
  // rings), at h = 1e-6 of the smallest length scale plus 1e-9 r (the round-off of r - r at
  // r = 1e4 s0): truncation ~1e-10, round-off ~1e-9.
  const LennardJones lj = test_law().lj;
  const double rc = 3.0 * s0;
  const RingPairQuadrature rule(lj, rc);
  double worst = 0.0;
  for_each_ring_pair(rc, [&](double r1, double r2, double dz) {
    const RingPairIntegrals ring = rule(r1, r2, dz);
    const double h = 1e-6 * std::min({r1, dz, s0}) + 1e-9 * r2;
    const double args[3] = {r1, r2, dz};
    double scale = 0.0;
    for (int k = 0; k < 3; ++k) {
      scale = std::max({scale, std::fabs(ring.cos_weighted_gradient[k]), std::fabs(ring.plain_gradient[k])});
    }
    for (int k = 0; k < 3; ++k) {
      double plus[3] = {args[0], args[1], args[2]}, minus[3] = {args[0], args[1], args[2]};
      plus[k] += h;
      minus[k] -= h;
      const RingPairIntegrals up = rule(plus[0], plus[1], plus[2]);
      const RingPairIntegrals down = rule(minus[0], minus[1], minus[2]);
      const double d_w = (up.cos_weighted - down.cos_weighted) / (2.0 * h);
      const double d_v = (up.plain - down.plain) / (2.0 * h);
      worst = std::max(worst, std::max(std::fabs(d_w - ring.cos_weighted_gradient[k]),
                                       std::fabs(d_v - ring.plain_gradient[k])) / scale);
    }
  });
  std::printf("  worst |dW, dV - central differences| / largest component = %.2e\n", worst);
  EXPECT_LT(worst, 1e-6);
}

TEST(AxisymmetricAdhesion, RingPairIsZeroOutOfRangeAndALineIntegralFarFromTheAxis) {
  const RingPairQuadrature rule(test_law().lj, 3.0 * s0);
  EXPECT_FALSE(rule(10.0 * s0, 10.0 * s0, 3.0 * s0).in_range);  // s_min = rc
  EXPECT_FALSE(rule(0.0, 1.0 * s0, 1.0 * s0).in_range);         // a ring of no radius
  EXPECT_EQ(rule(0.0, 1.0 * s0, 1.0 * s0).plain, 0.0);
  // Far from the axis the ring is locally a straight line: W -> V (cos phi ~ 1 over a peak of
  // width s_min / r) and V / r -> the line integral of K_c(sqrt(gap^2 + x^2)) dx, to (rc / r)^2.
  const LennardJones lj = test_law().lj;
  const double rc = 3.0 * s0, r = 1e5 * s0, gap = 1.0 * s0;
  const RingPairIntegrals ring = rule(r, r, gap);
  struct Line {
    const LennardJones* lj;
    double rc, gap;
  } line{&lj, rc, gap};
  gsl_function kernel_along_line{[](double x, void* p) {
                                   const Line& l = *static_cast<Line*>(p);
                                   return cutoff_surface_kernel(*l.lj, std::hypot(l.gap, x), l.rc, 3);
                                 },
                                 &line};
  gsl_integration_workspace* workspace = gsl_integration_workspace_alloc(1000);
  double line_integral = 0.0, error = 0.0;
  const double half_length = std::sqrt(rc * rc - gap * gap);
  gsl_integration_qag(&kernel_along_line, -half_length, half_length, 0.0, 1e-13, 1000, GSL_INTEG_GAUSS61, workspace,
                      &line_integral, &error);
  gsl_integration_workspace_free(workspace);
  EXPECT_NEAR(ring.cos_weighted / ring.plain, 1.0, 1e-9);
  EXPECT_NEAR(ring.plain / (r * line_integral), 1.0, 1e-8);
}

// ---------------------------------------------------------------------------------------------
// Meridional scenes

/// A body that is a polyline of nodes (no elements): the faces join consecutive nodes,
/// `reversed` swaps each face's corners (its outward normal).
struct Polyline {
  std::vector<Vec<2>> nodes;
  std::vector<Mesh<2>::Face> faces;
};

Polyline polyline(std::vector<Vec<2>> nodes, bool reversed) {
  Polyline line;
  line.nodes = std::move(nodes);
  for (int i = 0; i + 1 < static_cast<int>(line.nodes.size()); ++i) {
    line.faces.push_back(reversed ? Mesh<2>::Face{i + 1, i} : Mesh<2>::Face{i, i + 1});
  }
  return line;
}

/// A flat top z = height from r = 0 to r = radius, outward +z (faces from larger to smaller r:
/// the normal of (a, b) is (t_z, -t_r)), `segments` equal segments.
Polyline flat_top(double radius, double height, int segments) {
  std::vector<Vec<2>> nodes;
  for (int i = 0; i <= segments; ++i) nodes.emplace_back(radius * i / segments, height);
  return polyline(std::move(nodes), true);
}

/// A flat bottom z = height, outward -z (the cell's underside).
Polyline flat_bottom(double radius, double height, int segments) {
  std::vector<Vec<2>> nodes;
  for (int i = 0; i <= segments; ++i) nodes.emplace_back(radius * i / segments, height);
  return polyline(std::move(nodes), false);
}

/// The meridian of a sphere of `radius` whose lowest point is at height `bottom` on the axis,
/// from the bottom pole to the polar angle theta_end (from the bottom), `segments` equal
/// chords with nodes on the circle, outward.
Polyline sphere_meridian(double radius, double bottom, double theta_end, int segments) {
  std::vector<Vec<2>> nodes;
  for (int i = 0; i <= segments; ++i) {
    const double theta = theta_end * i / segments;
    nodes.emplace_back(radius * std::sin(theta), bottom + radius * (1.0 - std::cos(theta)));
  }
  return polyline(std::move(nodes), false);
}

struct MeridionalScene {
  SystemState<2> state;
  std::vector<Mesh<2>::Face> cell_faces, substrate_faces;
};

MeridionalScene meridional_scene(const Polyline& cell, const Polyline& substrate) {
  MeridionalScene scene;
  Mesh<2> cell_mesh, substrate_mesh;
  cell_mesh.nodes = cell.nodes;
  substrate_mesh.nodes = substrate.nodes;
  scene.state.bodies.push_back(body_at_rest<2>("cell", cell_mesh, 1.0e-15));
  scene.state.bodies.push_back(body_at_rest<2>("substrate", substrate_mesh, 1.0e-15));
  scene.cell_faces = cell.faces;
  scene.substrate_faces = substrate.faces;
  return scene;
}

/// Moves every node by up to `amplitude` per component, the nodes on the axis along it only.
void jitter(MeridionalScene& scene, double amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> offset(-amplitude, amplitude);
  for (BodyState<2>& body : scene.state.bodies) {
    for (Vec<2>& x : body.x) {
      if (x[0] > 0.0) x[0] += offset(rng);
      x[1] += offset(rng);
    }
  }
}

AxisymmetricAdhesionTerm make_term(const MeridionalScene& scene, double cutoff, int order = 2, double skin = 0.2 * s0) {
  return AxisymmetricAdhesionTerm(0, 1, scene.cell_faces, scene.substrate_faces, test_law(), cutoff, skin, order);
}

/// A curved cell over a flat top, both jittered: an arc of a circle of radius 4 s0 from the
/// axis to 100 degrees, its pole 0.6 s0 above the top, so the gaps in range run from 0.6 to
/// rc; the first segments of both touch the axis.
MeridionalScene arc_over_top(unsigned seed) {
  MeridionalScene scene =
      meridional_scene(sphere_meridian(4.0 * s0, 0.6 * s0, 100.0 * pi / 180.0, 14), flat_top(8.0 * s0, 0.0, 20));
  jitter(scene, 0.05 * s0, seed);
  return scene;
}

/// Largest |F + dE/dx| over every node component, dE/dx by central differences at step h.
double worst_central_difference_error(const AxisymmetricAdhesionTerm& term, SystemState<2>& state,
                                      const BodyForces<2>& forces, double h) {
  double worst = 0.0;
  for (std::size_t b = 0; b < state.bodies.size(); ++b) {
    for (std::size_t i = 0; i < state.bodies[b].x.size(); ++i) {
      for (int d = 0; d < 2; ++d) {
        double& coordinate = state.bodies[b].x[i][d];
        const double saved = coordinate;
        coordinate = saved + h;
        const double plus = term.energy(state).stored;
        coordinate = saved - h;
        const double minus = term.energy(state).stored;
        coordinate = saved;
        worst = std::max(worst, std::fabs(forces[b][i][d] + (plus - minus) / (2.0 * h)));
      }
    }
  }
  return worst;
}

double largest_force(const BodyForces<2>& forces) {
  double largest = 0.0;
  for (const auto& body : forces) {
    for (const Vec<2>& f : body) largest = std::max(largest, f.norm());
  }
  return largest;
}

TEST(AxisymmetricAdhesion, ForcesAreMinusEnergyGradient) {
  // rc = 3 s0 and 5 s0: near the axis whole rings come into range (part 2 of the rule); the
  // orders 1-3 move the points along the segments. Central differences with h = 1e-5 s0:
  // truncation h^2 E''' / 6 ~ 1e-8 F at gaps of 0.5 s0 (E''' ~ F / (0.05 s0)^2), round-off
  // 1e-16 sum|E| / h ~ 1e-10 F: 1e-6 of the largest force holds with room.
  unsigned seed = 40;
  for (const double rc : {3.0 * s0, 5.0 * s0}) {
    for (const int order : {1, 2, 3}) {
      MeridionalScene scene = arc_over_top(++seed);
      AxisymmetricAdhesionTerm term = make_term(scene, rc, order);
      BodyForces<2> forces = zero_forces(scene.state);
      term.add_forces(scene.state, forces);
      ASSERT_GT(term.ring_pairs_in_range(), 0);
      const double largest = largest_force(forces);
      ASSERT_GT(largest, 0.0);
      const double worst = worst_central_difference_error(term, scene.state, forces, 1e-5 * s0);
      std::printf("  rc %.0f s0 order %d: %lld ring pairs, max |F - F_fd| / max |F| = %.2e\n", rc / s0, order,
                  term.ring_pairs_in_range(), worst / largest);
      EXPECT_LT(worst, 1e-6 * largest) << "rc " << rc / s0 << " order " << order;
    }
  }
}

TEST(AxisymmetricAdhesion, AxialShiftChangesNothingAndTheAxialForcesSumToZero) {
  // The energy depends on z only through z2 - z1: a rigid shift of both bodies along the axis
  // keeps it (to the round-off of the shifted coordinates), and the z forces cancel. A shift
  // in r is no symmetry (the rings' radii change): the r forces need not sum to zero.
  MeridionalScene scene = arc_over_top(7);
  AxisymmetricAdhesionTerm term = make_term(scene, 3.0 * s0);
  BodyForces<2> forces = zero_forces(scene.state);
  term.add_forces(scene.state, forces);
  const double energy = term.energy(scene.state).stored;
  double total_z = 0.0, magnitude_z = 0.0, total_r = 0.0, magnitude_r = 0.0;
  for (const auto& body : forces) {
    for (const Vec<2>& f : body) {
      total_r += f[0];
      magnitude_r += std::fabs(f[0]);
      total_z += f[1];
      magnitude_z += std::fabs(f[1]);
    }
  }
  std::printf("  |sum F_z| / sum |F_z| = %.2e, sum F_r / sum |F_r| = %.2e\n", std::fabs(total_z) / magnitude_z,
              total_r / magnitude_r);
  EXPECT_LT(std::fabs(total_z), 1e-12 * magnitude_z);
  EXPECT_GT(std::fabs(total_r), 1e-3 * magnitude_r) << "the axis breaks the translation in r";

  for (BodyState<2>& body : scene.state.bodies) {
    for (Vec<2>& x : body.x) x[1] += 3.7 * s0;
  }
  BodyForces<2> shifted = zero_forces(scene.state);
  term.add_forces(scene.state, shifted);
  EXPECT_NEAR(term.energy(scene.state).stored / energy, 1.0, 1e-12);
  double difference = 0.0;
  for (std::size_t b = 0; b < forces.size(); ++b) {
    for (std::size_t i = 0; i < forces[b].size(); ++i) difference = std::max(difference, (shifted[b][i] - forces[b][i]).norm());
  }
  EXPECT_LT(difference, 1e-9 * largest_force(forces));
}

TEST(AxisymmetricAdhesion, MirrorInTheMidplaneMirrorsTheForces) {
  // z -> -z for both bodies (each face's corners swapped, so the normals stay outward) is a
  // symmetry: the same energy, F_r kept, F_z reversed.
  MeridionalScene scene = arc_over_top(9);
  AxisymmetricAdhesionTerm term = make_term(scene, 3.0 * s0);
  BodyForces<2> forces = zero_forces(scene.state);
  term.add_forces(scene.state, forces);
  const double energy = term.energy(scene.state).stored;

  MeridionalScene mirrored = scene;
  for (BodyState<2>& body : mirrored.state.bodies) {
    for (Vec<2>& x : body.x) x[1] = -x[1];
  }
  for (auto* faces : {&mirrored.cell_faces, &mirrored.substrate_faces}) {
    for (Mesh<2>::Face& face : *faces) std::swap(face[0], face[1]);
  }
  AxisymmetricAdhesionTerm mirrored_term = make_term(mirrored, 3.0 * s0);
  BodyForces<2> mirrored_forces = zero_forces(mirrored.state);
  mirrored_term.add_forces(mirrored.state, mirrored_forces);
  EXPECT_NEAR(mirrored_term.energy(mirrored.state).stored / energy, 1.0, 1e-13);
  const double scale = largest_force(forces);
  for (std::size_t b = 0; b < forces.size(); ++b) {
    for (std::size_t i = 0; i < forces[b].size(); ++i) {
      EXPECT_NEAR(mirrored_forces[b][i][0], forces[b][i][0], 1e-12 * scale);
      EXPECT_NEAR(mirrored_forces[b][i][1], -forces[b][i][1], 1e-12 * scale);
    }
  }
}

TEST(AxisymmetricAdhesion, ResultDoesNotDependOnTheListsBuildsOrTheThreadCount) {
  // A term whose list was built elsewhere (and not rebuilt since: the nodes moved less than
  // skin/2) gives bitwise the forces of a fresh one; so does any team size (the ring pairs'
  // integrals are independent, their sums serial in a fixed order). rc = 5 s0 and order 3 give
  // enough ring pairs (about 1900) for the integrals to run on the team.
  MeridionalScene scene = arc_over_top(11);
  const double rc = 5.0 * s0, skin = 0.4 * s0;
  AxisymmetricAdhesionTerm travelled = make_term(scene, rc, 3, skin);
  BodyForces<2> first = zero_forces(scene.state);
  travelled.add_forces(scene.state, first);
  ASSERT_EQ(travelled.pair_search().build_count(), 1);
  jitter(scene, 0.05 * s0, 12);  // under skin/2 per node
  BodyForces<2> after_travel = zero_forces(scene.state);
  travelled.add_forces(scene.state, after_travel);
  ASSERT_EQ(travelled.pair_search().build_count(), 1);
  EXPECT_GT(travelled.ring_pairs_in_range(), 1500);

  for (const int threads : {1, 2}) {
    const BodyForces<2> fresh = with_threads(threads, [&] {
      AxisymmetricAdhesionTerm term = make_term(scene, rc, 3, skin);
      BodyForces<2> forces = zero_forces(scene.state);
      term.add_forces(scene.state, forces);
      EXPECT_EQ(term.energy(scene.state).stored, travelled.energy(scene.state).stored);
      return forces;
    });
    for (std::size_t b = 0; b < fresh.size(); ++b) {
      for (std::size_t i = 0; i < fresh[b].size(); ++i) {
        EXPECT_EQ(fresh[b][i][0], after_travel[b][i][0]);
        EXPECT_EQ(fresh[b][i][1], after_travel[b][i][1]);
      }
    }
  }
}

/// Flat discs: the cell's underside z = gap, r <= cell_radius, over a top z = 0 reaching rc
/// beyond it, so every cell ring sees the plane as if it were infinite.
MeridionalScene flat_discs(double gap, double cell_radius, int cell_segments, double substrate_radius,
                           int substrate_segments) {
  return meridional_scene(flat_bottom(cell_radius, gap, cell_segments),
                          flat_top(substrate_radius, 0.0, substrate_segments));
}

/// The attractive traction (Pa, positive pulling the cell down) on a node of the cell: its z
/// force over its tributary ring area sum_q N_node(q) |a_rev_q| (node 0: the axis node).
double centre_traction(const MeridionalScene& scene, AxisymmetricAdhesionTerm& term, int node = 0) {
  BodyForces<2> forces = zero_forces(scene.state);
  term.add_forces(scene.state, forces);
  const int order = term.quadrature_order();
  double area = 0.0;
  for (const Mesh<2>::Face& face : scene.cell_faces) {
    const FaceCorners<2> corners = face_corners<2>(scene.state.bodies[0].x, face);
    for (int q = 0; q < order; ++q) {
      const FacePoint<2> point = face_point<2>(corners, order, q, SurfaceGeometry::revolved);
      for (int a = 0; a < 2; ++a) {
        if (face[a] == node) area += point.shape[a] * point.area.norm();
      }
    }
  }
  return -forces[0][node][1] / area;
}

TEST(AxisymmetricAdhesion, FlatDiscsFollowTheCutoffFlatLaw) {
  // A cell disc of radius 2 rc over a top reaching rc beyond it: every cell ring sees the plane
  // as if infinite, so the energy is U_c(g) times the disc's area and every node's z force is
  // T_c(g) times its tributary ring area (the axis node's ring is the first segment's disc).
  // The top's meridional Gauss rule meets the edge of each ring's cutoff disc, where K_c
  // vanishes to second order: its error falls algebraically, measured at order 4 (relative,
  // gaps 0.7-1.5 s0): energy 6e-11 / 3e-12 / 6e-13 and centre traction 9e-8 / 3e-9 / 2e-9 at
  // s0/20, s0/40, s0/80 segments; s0/40 keeps both below 1e-8.
  const FlatGapLaw law = test_law();
  const double rc = 3.0 * s0, cell_radius = 2.0 * rc, top_radius = cell_radius + rc + 1.0 * s0;
  const int order = 4, cell_segments = 12, top_segments = static_cast<int>(std::lround(40.0 * top_radius / s0));
  MeridionalScene scene = flat_discs(1.0 * s0, cell_radius, cell_segments, top_radius, top_segments);
  AxisymmetricAdhesionTerm term = make_term(scene, rc, order);
  const auto place_cell = [&](double gap) {
    for (Vec<2>& x : scene.state.bodies[0].x) x[1] = gap;
  };
  for (const double gap : {0.7 * s0, 1.0 * s0, 1.5 * s0}) {
    place_cell(gap);
    const double traction = centre_traction(scene, term);
    const double traction_at_rc = centre_traction(scene, term, cell_segments / 2);  // the node at r = rc
    const double energy_per_area = term.energy(scene.state).stored / (pi * cell_radius * cell_radius);
    const double law_traction = flat_traction_with_cutoff(law, gap, rc, 3);
    const double law_energy = flat_energy_with_cutoff(law, gap, rc, 3);
    std::printf("  gap %.2f s0: energy / U_c - 1 = %.2e, centre traction / T_c - 1 = %.2e (at r = rc %.2e)\n",
                gap / s0, energy_per_area / law_energy - 1.0, traction / law_traction - 1.0,
                traction_at_rc / law_traction - 1.0);
    EXPECT_NEAR(energy_per_area / law_energy, 1.0, 1e-8) << gap / s0;
    EXPECT_NEAR(traction / law_traction, 1.0, 1e-8) << gap / s0;
    EXPECT_NEAR(traction_at_rc / law_traction, 1.0, 1e-8) << gap / s0;
  }
  // The discs' equilibrium gap: the zero of the centre traction, by the secant method.
  const double law_gap = flat_equilibrium_gap_with_cutoff(law, rc, 3);
  double g0 = 0.98 * law_gap, g1 = 1.02 * law_gap;
  place_cell(g0);
  double t0 = centre_traction(scene, term);
  for (int iteration = 0; iteration < 30 && std::fabs(g1 - g0) > 1e-14 * law_gap; ++iteration) {
    place_cell(g1);
    const double t1 = centre_traction(scene, term);
    const double next = g1 - t1 * (g1 - g0) / (t1 - t0);
    g0 = g1;
    t0 = t1;
    g1 = next;
  }
  std::printf("  equilibrium gap / the law's - 1 = %.2e\n", g1 / law_gap - 1.0);
  EXPECT_NEAR(g1 / law_gap, 1.0, 1e-8);
}

/// The exact surface-surface z force (N) on a sphere of radius R whose lowest point is at gap g
/// over an infinite flat (n2 = e_z): the plane's integral of K_c about a point at height h is
/// 2 pi Int_h^rc K_c s ds = -U_c(h) / (b1 b2), so Pi = -Int_sphere n_z U_c(h) da, and on the
/// sphere (u = 1 - cos theta from the bottom pole, h = g + R u, n_z = u - 1, da = 2 pi R^2 du)
///   Pi = 2 pi R^2 Int_0^u_max (1 - u) U_c(g + R u) du,  F_z = -dPi/dg = -2 pi R^2 Int (1 - u) T_c du,
/// u_max = (rc - g) / R. Negative: attraction pulls the sphere down.
double sphere_on_flat_force(const FlatGapLaw& law, double radius, double gap, double rc) {
  struct Sphere {
    const FlatGapLaw* law;
    double radius, gap, rc;
  } sphere{&law, radius, gap, rc};
  gsl_function integrand{[](double u, void* p) {
                           const Sphere& sp = *static_cast<Sphere*>(p);
                           return (1.0 - u) * flat_traction_with_cutoff(*sp.law, sp.gap + sp.radius * u, sp.rc, 3);
                         },
                         &sphere};
  gsl_integration_workspace* workspace = gsl_integration_workspace_alloc(1000);
  double integral = 0.0, error = 0.0;
  gsl_integration_qag(&integrand, 0.0, (rc - gap) / radius, 0.0, 1e-13, 1000, GSL_INTEG_GAUSS61, workspace, &integral,
                      &error);
  gsl_integration_workspace_free(workspace);
  return -2.0 * pi * radius * radius * integral;
}

double total_z_force(const BodyForces<2>& forces, int body) {
  double total = 0.0;
  for (const Vec<2>& f : forces[body]) total += f[1];
  return total;
}

/// A 3D twin of a meridional cell: the meridian (node 0 on the axis) revolved over `used` of
/// `sectors` equal sectors from azimuth 0, quads (i, k), (i, k+1), (i+1, k+1), (i+1, k) (outward
/// for a meridian running up from the bottom pole), over a flat square top z = 0 of half-width
/// `half_width` in cells x cells quads.
struct RevolvedScene {
  SystemState<3> state;
  std::vector<Mesh<3>::Face> cell_faces, substrate_faces;
};

RevolvedScene revolved_scene(const Polyline& meridian, int sectors, int used, double half_width, int cells) {
  RevolvedScene scene;
  Mesh<3> cell, top;
  cell.nodes.emplace_back(0.0, 0.0, meridian.nodes[0][1]);
  const int rings = static_cast<int>(meridian.nodes.size()) - 1;
  const auto node = [&](int i, int k) { return i == 0 ? 0 : 1 + (i - 1) * (used + 1) + k; };
  for (int i = 1; i <= rings; ++i) {
    for (int k = 0; k <= used; ++k) {
      const double phi = 2.0 * pi * k / sectors;
      cell.nodes.emplace_back(meridian.nodes[i][0] * std::cos(phi), meridian.nodes[i][0] * std::sin(phi),
                              meridian.nodes[i][1]);
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int k = 0; k < used; ++k) {
      scene.cell_faces.push_back({node(i, k), node(i, k + 1), node(i + 1, k + 1), node(i + 1, k)});
    }
  }
  for (int j = 0; j <= cells; ++j) {
    for (int i = 0; i <= cells; ++i) {
      top.nodes.emplace_back(-half_width + 2.0 * half_width * i / cells, -half_width + 2.0 * half_width * j / cells, 0.0);
    }
  }
  for (int j = 0; j < cells; ++j) {
    for (int i = 0; i < cells; ++i) {
      const int a = j * (cells + 1) + i;
      scene.substrate_faces.push_back({a, a + 1, a + cells + 2, a + cells + 1});
    }
  }
  scene.state.bodies.push_back(body_at_rest<3>("cell", cell, 1.0e-15));
  scene.state.bodies.push_back(body_at_rest<3>("substrate", top, 1.0e-15));
  return scene;
}

/// The axisymmetric term's total z force on the cell (N), and the time of the evaluation (s).
std::pair<double, double> axisymmetric_sphere_force(const Polyline& meridian, double top_radius, int top_segments,
                                                    double rc, long long* ring_pairs = nullptr) {
  MeridionalScene scene = meridional_scene(meridian, flat_top(top_radius, 0.0, top_segments));
  AxisymmetricAdhesionTerm term = make_term(scene, rc, 4);
  BodyForces<2> forces = zero_forces(scene.state);
  const auto start = std::chrono::steady_clock::now();
  term.add_forces(scene.state, forces);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (ring_pairs != nullptr) *ring_pairs = term.ring_pairs_in_range();
  return {total_z_force(forces, 0), seconds};
}

/// The 3D AdhesionTerm's z force on the revolved meridian (N): one 16th of the azimuth over
/// the square top, times 16 (the top reaches rc beyond every cell point, so each sector sees the
/// same plane), order 4.
double revolved_sphere_force(const FlatGapLaw& law, const Polyline& meridian, int sectors, double half_width,
                             int top_cells, double rc) {
  RevolvedScene scene = revolved_scene(meridian, sectors, sectors / 16, half_width, top_cells);
  AdhesionTerm<3> term(0, 1, scene.cell_faces, scene.substrate_faces, law, rc, 0.2 * s0, 4);
  BodyForces<3> forces = zero_forces(scene.state);
  term.add_forces(scene.state, forces);
  double total = 0.0;
  for (const Vec<3>& f : forces[0]) total += f[2];
  return 16.0 * total;
}

TEST(AxisymmetricAdhesion, SphereOverFlatMatchesTheSurfaceIntegralAndThe3DTerm) {
  // A sphere of radius 4 s0 whose pole is 0.8 s0 above a flat top, rc = 3 s0: its meridian up to
  // 75 degrees (beyond 63 degrees the sphere is farther than rc), chords with nodes on the
  // circle, the top's segments s0/20, order 4 (the flat discs' test: top quadrature 1e-10).
  const FlatGapLaw law = test_law();
  const double rc = 3.0 * s0, radius = 4.0 * s0, gap = 0.8 * s0, theta_end = 75.0 * pi / 180.0;
  const double top_radius = radius * std::sin(theta_end) + rc + 0.5 * s0;
  const int top_segments = static_cast<int>(std::lround(20.0 * top_radius / s0));
  const double exact = sphere_on_flat_force(law, radius, gap, rc);

  // (a) Against the surface integral of the sphere over an infinite flat: the chords' sag
  // (h^2 / 8R) is the only error left, second order (measured -9.9e-4, -2.5e-4, -6.2e-5 at 40,
  // 80, 160 chords); Richardson's extrapolation of 80 and 160 removes it.
  long long ring_pairs = 0;
  const auto [force_80, seconds_80] =
      axisymmetric_sphere_force(sphere_meridian(radius, gap, theta_end, 80), top_radius, top_segments, rc);
  const auto [force_160, seconds_160] =
      axisymmetric_sphere_force(sphere_meridian(radius, gap, theta_end, 160), top_radius, top_segments, rc, &ring_pairs);
  const double extrapolated = (4.0 * force_160 - force_80) / 3.0;
  std::printf("  sphere over flat: F / exact - 1 = %.2e (80 chords), %.2e (160), %.2e (extrapolated)\n",
              force_80 / exact - 1.0, force_160 / exact - 1.0, extrapolated / exact - 1.0);
  std::printf("  cost: %lld ring pairs in %.3f s (80 chords: %.3f s), %.2f us per ring pair\n", ring_pairs, seconds_160,
              seconds_80, 1e6 * seconds_160 / static_cast<double>(ring_pairs));
  EXPECT_LT(exact, 0.0);
  EXPECT_NEAR(force_160 / exact, 1.0, 1e-4);
  EXPECT_NEAR(extrapolated / exact, 1.0, 1e-6);

  // (b) Against the 3D term on the same surfaces: the meridian of 40 chords revolved. Its
  // bilinear quads cut each frustum's ring into flat facets, an error of second order in the
  // sectors (-1.6e-3 at 64, -4.0e-4 at 128), which Richardson's extrapolation removes; the 3D
  // top (cells of s0/2, order 4) against s0/4 changes the extrapolated force by 2e-7.
  const Polyline meridian = sphere_meridian(radius, gap, theta_end, 40);
  const double axisymmetric = axisymmetric_sphere_force(meridian, top_radius, top_segments, rc).first;
  const int top_cells = static_cast<int>(std::lround(2.0 * 2.0 * top_radius / s0));
  const double force_64 = revolved_sphere_force(law, meridian, 64, top_radius, top_cells, rc);
  const double force_128 = revolved_sphere_force(law, meridian, 128, top_radius, top_cells, rc);
  const double revolved = (4.0 * force_128 - force_64) / 3.0;
  std::printf("  3D term / axisymmetric - 1 = %.2e (64 sectors), %.2e (128), %.2e (extrapolated)\n",
              force_64 / axisymmetric - 1.0, force_128 / axisymmetric - 1.0, revolved / axisymmetric - 1.0);
  EXPECT_NEAR(revolved / axisymmetric, 1.0, 1e-4);
  EXPECT_NEAR(force_128 / axisymmetric, 1.0, 1e-3);
}

TEST(AxisymmetricAdhesion, OnePassEqualsForcesAndEnergyAndTheStepLimitIsRevolved) {
  MeridionalScene scene = arc_over_top(13);
  AxisymmetricAdhesionTerm term = make_term(scene, 3.0 * s0);
  BodyForces<2> forces = zero_forces(scene.state), one_pass = zero_forces(scene.state);
  term.add_forces(scene.state, forces);
  const double energy = term.energy(scene.state).stored;
  AxisymmetricAdhesionTerm fresh = make_term(scene, 3.0 * s0);
  const TermEvaluation evaluation = fresh.add_forces_and_evaluate(scene.state, one_pass);
  EXPECT_EQ(evaluation.energy.stored, energy);
  EXPECT_EQ(evaluation.energy.dissipation_rate, 0.0);
  EXPECT_FALSE(evaluation.inverted.has_value());
  for (std::size_t b = 0; b < forces.size(); ++b) {
    for (std::size_t i = 0; i < forces[b].size(); ++i) EXPECT_EQ(one_pass[b][i], forces[b][i]);
  }
  EXPECT_EQ(term.name(), "adhesion_axisymmetric");
  // The plane term's formula with ring masses over ring areas: four times the masses, twice
  // the step.
  const std::vector<StepLimit> limits = term.step_limits(scene.state);
  ASSERT_EQ(limits.size(), 1u);
  EXPECT_EQ(limits[0].mechanism, "adhesion");
  EXPECT_GT(limits[0].dt, 0.0);
  EXPECT_TRUE(std::isfinite(limits[0].dt));
  const StepLimit revolved_formula = adhesion_step_limit<2>(scene.state, test_law(), 0, scene.cell_faces, 1,
                                                            scene.substrate_faces, 2, SurfaceGeometry::revolved);
  EXPECT_EQ(limits[0].dt, revolved_formula.dt);
  for (BodyState<2>& body : scene.state.bodies) {
    for (double& m : body.mass) m *= 4.0;
  }
  EXPECT_NEAR(term.step_limits(scene.state)[0].dt / limits[0].dt, 2.0, 1e-12);
}

TEST(AxisymmetricAdhesion, RejectsBadInput) {
  const MeridionalScene scene = arc_over_top(1);
  const FlatGapLaw law = test_law();
  const auto make = [&](int cell, int substrate, const FlatGapLaw& l, double rc, double skin, int order) {
    return AxisymmetricAdhesionTerm(cell, substrate, scene.cell_faces, scene.substrate_faces, l, rc, skin, order);
  };
  EXPECT_THROW(make(0, 0, law, 3.0 * s0, 0.1 * s0, 2), std::invalid_argument);
  EXPECT_THROW(make(0, 1, law, 0.0, 0.1 * s0, 2), std::invalid_argument);
  EXPECT_THROW(make(0, 1, law, 3.0 * s0, -1.0, 2), std::invalid_argument);
  EXPECT_THROW(make(0, 1, law, 3.0 * s0, 0.1 * s0, kMaxFaceQuadratureOrder + 1), std::invalid_argument);
  FlatGapLaw no_density = law;
  no_density.beta_1 = 0.0;
  EXPECT_THROW(make(0, 1, no_density, 3.0 * s0, 0.1 * s0, 2), std::invalid_argument);
  EXPECT_THROW(RingPairQuadrature(law.lj, 3.0 * s0, 0, 12), std::invalid_argument);
}

}  // namespace
