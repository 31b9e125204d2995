// Unit tests of the adhesion term (exact surface form of Eq. 7, adhesion/adhesion_term.hpp),
// its kernel (adhesion/surface_energy_kernel.hpp) and the face pair search
// (adhesion/pair_search.hpp).

#include "adhesion/adhesion_term.hpp"
#include "adhesion/local_gap_adhesion.hpp"
#include "adhesion/pair_search.hpp"
#include "adhesion/surface_energy_kernel.hpp"
#include "helpers/adhesion_law.hpp"
#include "helpers/bodies.hpp"
#include "helpers/threads.hpp"
#include "mesh/box.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <set>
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

/// Every boundary face of a make_box mesh: the "outer" set of a box-shaped cell.
template <int dim>
std::vector<typename Mesh<dim>::Face> outer_faces(const Mesh<dim>& mesh) {
  std::vector<typename Mesh<dim>::Face> faces;
  for (const auto& [name, set] : mesh.face_sets) faces.insert(faces.end(), set.begin(), set.end());
  return faces;
}

/// A cell-like block (cells_cell elements, width w_cell, height 2 s0) at gap `gap` above a
/// substrate-like block wider by `margin` on each side; the vertical axis is the last.
template <int dim>
struct Scene {
  SystemState<dim> state;
  std::vector<typename Mesh<dim>::Face> cell_faces, substrate_faces;
};

template <int dim>
Scene<dim> make_scene(int cells_across, double width, double margin, double gap) {
  constexpr int up = dim - 1;
  Vec<dim> lower = Vec<dim>::Zero(), upper = Vec<dim>::Constant(width);
  lower[up] = gap;
  upper[up] = gap + 2.0 * s0;
  std::array<int, dim> cells;
  cells.fill(cells_across);
  cells[up] = 2;
  const Mesh<dim> cell = make_box<dim>(lower, upper, cells);
  Vec<dim> sub_lower = Vec<dim>::Constant(-margin), sub_upper = Vec<dim>::Constant(width + margin);
  sub_lower[up] = -2.0 * s0;
  sub_upper[up] = 0.0;
  std::array<int, dim> sub_cells;
  sub_cells.fill(static_cast<int>(std::lround(cells_across * (width + 2.0 * margin) / width)));
  sub_cells[up] = 1;
  const Mesh<dim> substrate = make_box<dim>(sub_lower, sub_upper, sub_cells);

  Scene<dim> scene;
  scene.cell_faces = outer_faces<dim>(cell);
  scene.substrate_faces = substrate.face_sets.at(dim == 2 ? "y+" : "z+");
  scene.state.bodies.push_back(body_at_rest<dim>("cell", cell, 1.0e-15));
  scene.state.bodies.push_back(body_at_rest<dim>("substrate", substrate, 1.0e-15));
  return scene;
}

/// Rotates the cell by `angle` about its centre (about the axis (1, 2, 3) in 3D) and moves
/// every node of both bodies by up to `amplitude` in each component: faces no longer parallel.
template <int dim>
void perturb(Scene<dim>& scene, double angle, double amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-amplitude, amplitude);
  std::vector<Vec<dim>>& xc = scene.state.bodies[0].x;
  Vec<dim> centre = Vec<dim>::Zero();
  for (const auto& x : xc) centre += x / static_cast<double>(xc.size());
  Eigen::Matrix<double, dim, dim> rotation;
  if constexpr (dim == 2) {
    rotation = Eigen::Rotation2Dd(angle).toRotationMatrix();
  } else {
    rotation = Eigen::AngleAxisd(angle, Vec<3>(1, 2, 3).normalized()).toRotationMatrix();
  }
  for (auto& x : xc) x = centre + rotation * (x - centre);
  for (auto& body : scene.state.bodies) {
    for (auto& x : body.x) {
      for (int d = 0; d < dim; ++d) x[d] += jitter(rng);
    }
  }
}

template <int dim>
AdhesionTerm<dim> make_term(const Scene<dim>& scene, double cutoff, double skin, int order, double far_field = 0.0,
                            std::vector<double> substrate_strength = {}) {
  return AdhesionTerm<dim>(0, 1, scene.cell_faces, scene.substrate_faces, test_law(), cutoff, skin, order, far_field,
                           std::move(substrate_strength));
}

/// Simpson's rule on [a, b] with n (even) intervals.
template <class F>
double simpson(F&& f, double a, double b, int n) {
  const double h = (b - a) / n;
  double sum = f(a) + f(b);
  for (int i = 1; i < n; ++i) sum += (i % 2 ? 4.0 : 2.0) * f(a + i * h);
  return sum * h / 3.0;
}

// ---------------------------------------------------------------------------------------------
// Kernel

TEST(AdhesionTermKernel, DerivativesMatchPsiAndFiniteDifferences) {
  const LennardJones lj = test_law().lj;
  for (const double r : {0.5, 0.64, 1.0, 1.7, 3.0}) {
    const double s = r * s0;
    // K'(s) = s psi(s) (Eq. 11): the same polynomial rearranged, so 1e-13.
    EXPECT_NEAR(surface_kernel_derivative(lj, s, 3), s * psi(lj, s), 1e-13 * std::fabs(s * lj.epsilon)) << r;
    for (const int dim : {2, 3}) {
      // Central differences with h = 1e-5 s: truncation (h / (s/10))^2 ~ 1e-8 of the steepest
      // term, round-off 1e-16 / 1e-5; 1e-7 of the size of the two terms.
      const double h = 1e-5 * s;
      const double fd = (surface_kernel(lj, s + h, dim) - surface_kernel(lj, s - h, dim)) / (2.0 * h);
      const double scale = lj.epsilon * std::pow(s0, dim - 2) * (std::pow(s0 / s, 11) + std::pow(s0 / s, 5));
      EXPECT_NEAR(surface_kernel_derivative(lj, s, dim), fd, 1e-7 * scale) << dim << " " << r;
    }
  }
}

TEST(AdhesionTermKernel, PairLoopKernelMatchesPureFunctions) {
  const LennardJones lj = test_law().lj;
  const double rc = 3.0 * s0;
  const CutoffSurfaceKernel<2> k2(lj, rc);
  const CutoffSurfaceKernel<3> k3(lj, rc);
  for (const double r : {0.5, 0.64, 1.0, 2.0, 2.999}) {
    const double s = r * s0;
    const KernelValue v2 = k2(s * s), v3 = k3(s * s);
    // The same formulas in another arrangement: a few ulps of the larger of K(s) and K(rc).
    const double tol3 = 1e-13 * (std::fabs(surface_kernel(lj, s, 3)) + std::fabs(surface_kernel(lj, rc, 3)) +
                                 rc * std::fabs(surface_kernel_derivative(lj, rc, 3)));
    const double tol2 = 1e-13 * (std::fabs(surface_kernel(lj, s, 2)) + std::fabs(surface_kernel(lj, rc, 2)) +
                                 rc * std::fabs(surface_kernel_derivative(lj, rc, 2)));
    EXPECT_NEAR(v3.k, cutoff_surface_kernel(lj, s, rc, 3), tol3);
    EXPECT_NEAR(v2.k, cutoff_surface_kernel(lj, s, rc, 2), tol2);
    const double dtol3 = 1e-13 * (std::fabs(surface_kernel_derivative(lj, s, 3)) + std::fabs(surface_kernel_derivative(lj, rc, 3)));
    const double dtol2 = 1e-13 * (std::fabs(surface_kernel_derivative(lj, s, 2)) + std::fabs(surface_kernel_derivative(lj, rc, 2)));
    EXPECT_NEAR(v3.dk_over_s * s, cutoff_surface_kernel_derivative(lj, s, rc, 3), dtol3);
    EXPECT_NEAR(v2.dk_over_s * s, cutoff_surface_kernel_derivative(lj, s, rc, 2), dtol2);
  }
  // Continuity at rc: value and slope vanish there (shifted force).
  EXPECT_NEAR(cutoff_surface_kernel(lj, rc * (1 - 1e-12), rc, 3), 0.0, 1e-9 * std::fabs(surface_kernel(lj, rc, 3)));
  EXPECT_NEAR(cutoff_surface_kernel_derivative(lj, rc * (1 - 1e-12), rc, 2), 0.0,
              1e-9 * std::fabs(surface_kernel_derivative(lj, rc, 2)));
}

TEST(AdhesionTermKernel, PlaneStrainKernelReproducesFlatEnergyPerLength) {
  const FlatGapLaw law = test_law();
  for (const double r : {0.55, 0.637, 0.8, 1.2, 2.5}) {
    const double g = r * s0;
    // Flat facing lines (n1 . n2 = -1): U(g) = -b1 b2 Int K2(sqrt(x^2 + g^2)) dx over the line,
    // with x = g tan(t): a smooth integrand on (-pi/2, pi/2) vanishing at both ends.
    const auto integrand = [&](double t) {
      const double c = std::cos(t);
      if (c <= 0.0) return 0.0;
      return surface_kernel(law.lj, g / c, 2) * g / (c * c);
    };
    const double energy_2d = -law.beta_1 * law.beta_2 * simpson(integrand, -pi / 2, pi / 2, 4000);
    // And the 3D kernel over a plane: U(g) = -b1 b2 2 pi Int_g^inf K(s) s ds, s = g / cos(t).
    const auto radial = [&](double t) {
      const double c = std::cos(t);
      if (c <= 0.0) return 0.0;
      const double s = g / c;
      return surface_kernel(law.lj, s, 3) * s * g * std::sin(t) / (c * c);
    };
    const double energy_3d = -law.beta_1 * law.beta_2 * 2.0 * pi * simpson(radial, 0.0, pi / 2, 4000);
    // Simpson with 4000 intervals on integrands smooth to all orders: ~1e-12 relative.
    const double scale = std::fabs(flat_energy(law, g)) + flat_adhesion_work(law) * 1e-3;
    EXPECT_NEAR(energy_2d, flat_energy(law, g), 1e-9 * scale) << r;
    EXPECT_NEAR(energy_3d, flat_energy(law, g), 1e-9 * scale) << r;
  }
}

TEST(AdhesionTermKernel, CutoffFlatLawMatchesQuadratureAndDerivative) {
  const FlatGapLaw law = test_law();
  const double w = flat_adhesion_work(law);
  for (const int dim : {2, 3}) {
    for (const double rc_over_s0 : {2.0, 3.0, 5.0}) {
      const double rc = rc_over_s0 * s0;
      for (const double r : {0.55, 0.637, 1.0, 1.9}) {
        const double g = r * s0;
        double quadrature;
        if (dim == 2) {
          const double L = std::sqrt(rc * rc - g * g);
          quadrature = -law.beta_1 * law.beta_2 *
                       simpson([&](double x) { return cutoff_surface_kernel(law.lj, std::hypot(x, g), rc, 2); }, -L, L, 20000);
        } else {
          quadrature = -law.beta_1 * law.beta_2 * 2.0 * pi *
                       simpson([&](double s) { return cutoff_surface_kernel(law.lj, s, rc, 3) * s; }, g, rc, 20000);
        }
        // Simpson, 20000 intervals over at most 10 s0 of an integrand varying on 0.05 s0: 1e-9 w.
        EXPECT_NEAR(flat_energy_with_cutoff(law, g, rc, dim), quadrature, 1e-9 * w) << dim << " " << rc_over_s0 << " " << r;
        // T_c = dU_c/dg: central difference h = 1e-6 g, truncation ~1e-10, round-off ~1e-10.
        const double h = 1e-6 * g;
        const double fd = (flat_energy_with_cutoff(law, g + h, rc, dim) - flat_energy_with_cutoff(law, g - h, rc, dim)) / (2 * h);
        EXPECT_NEAR(flat_traction_with_cutoff(law, g, rc, dim), fd, 1e-7 * flat_peak_traction(law) * (s0 / g) * (s0 / g));
      }
    }
    // A cutoff far beyond the range recovers the uncut law.
    EXPECT_NEAR(flat_energy_with_cutoff(law, 0.7 * s0, 1e4 * s0, dim), flat_energy(law, 0.7 * s0), 1e-7 * w);
    const double g_c = flat_equilibrium_gap_with_cutoff(law, 5.0 * s0, dim);
    EXPECT_NEAR(flat_traction_with_cutoff(law, g_c, 5.0 * s0, dim), 0.0, 1e-10 * flat_peak_traction(law));
    EXPECT_NEAR(flat_equilibrium_gap_with_cutoff(law, 1e4 * s0, dim), flat_equilibrium_gap(law), 1e-9 * s0);
  }
}

// ---------------------------------------------------------------------------------------------
// Pair search

template <int dim>
void expect_search_matches_brute_force(int cells, double cutoff, double skin, unsigned seed) {
  Scene<dim> scene = make_scene<dim>(cells, 3.0 * s0, 2.0 * s0, 0.64 * s0);
  perturb(scene, 0.3, 0.2 * s0, seed);
  PairSearch<dim> search(scene.cell_faces, scene.substrate_faces, cutoff, skin);
  search.update(scene.state.bodies[0].x, scene.state.bodies[1].x);
  const auto expected = brute_force_face_pairs<dim>(scene.cell_faces, scene.state.bodies[0].x, scene.substrate_faces,
                                                    scene.state.bodies[1].x, cutoff + skin);
  ASSERT_FALSE(expected.empty());
  EXPECT_EQ(search.pairs(), expected);  // the same pairs in the same order
  // The transposed lists name every pair once, in increasing cell face order.
  std::vector<int> seen(search.pair_count(), 0);
  for (int b = 0; b < static_cast<int>(scene.substrate_faces.size()); ++b) {
    int last_a = -1;
    for (int k = search.b_begin(b); k < search.b_begin(b + 1); ++k) {
      const int p = search.b_pair(k);
      ++seen[p];
      EXPECT_EQ(search.partner(p), b);
      const int a = expected[p].first;
      EXPECT_GT(a, last_a);
      last_a = a;
    }
  }
  EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int n) { return n == 1; }));
}

TEST(PairSearch, FindsExactlyTheBruteForcePairs2D) {
  for (const unsigned seed : {1u, 2u, 3u}) {
    expect_search_matches_brute_force<2>(6, 1.0 * s0, 0.2 * s0, seed);    // several bins
    expect_search_matches_brute_force<2>(24, 0.3 * s0, 0.05 * s0, seed);  // many bins
    expect_search_matches_brute_force<2>(4, 20.0 * s0, 0.0, seed);        // one bin
  }
}

TEST(PairSearch, FindsExactlyTheBruteForcePairs3D) {
  for (const unsigned seed : {4u, 5u}) {
    expect_search_matches_brute_force<3>(6, 1.0 * s0, 0.2 * s0, seed);
    expect_search_matches_brute_force<3>(12, 0.3 * s0, 0.05 * s0, seed);
    expect_search_matches_brute_force<3>(3, 20.0 * s0, 0.0, seed);
  }
}

template <int dim>
long long random_walk_builds(double skin, double step, int steps) {
  Scene<dim> scene = make_scene<dim>(6, 3.0 * s0, 2.0 * s0, 0.64 * s0);
  const double cutoff = 1.0 * s0;
  PairSearch<dim> search(scene.cell_faces, scene.substrate_faces, cutoff, skin);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> jitter(-step, step);
  for (int n = 0; n < steps; ++n) {
    for (auto& body : scene.state.bodies) {
      for (auto& x : body.x) {
        for (int d = 0; d < dim; ++d) x[d] += jitter(rng);
      }
    }
    const std::vector<Vec<dim>>& xa = scene.state.bodies[0].x;
    const std::vector<Vec<dim>>& xb = scene.state.bodies[1].x;
    const double moved = search.max_displacement(xa, xb);
    const bool rebuilt = search.update(xa, xb);
    if (n > 0) {
      EXPECT_EQ(rebuilt, moved > 0.5 * skin) << n;
    }
    // The list stays valid: every pair within the cutoff proper is listed.
    const auto in_range = brute_force_face_pairs<dim>(scene.cell_faces, xa, scene.substrate_faces, xb, cutoff);
    const auto listed = search.pairs();
    const std::set<std::pair<int, int>> listed_set(listed.begin(), listed.end());
    for (const auto& pair : in_range) EXPECT_TRUE(listed_set.count(pair)) << n;
  }
  return search.build_count();
}

TEST(PairSearch, RebuildsOnlyWhenANodeMovedBeyondHalfTheSkin) {
  // Random walk of 1e-3 s0 per component per step: after 100 steps a node has moved about
  // 1e-3 sqrt(100 dim / 3) s0 ~ 0.01 s0, under half a skin of 0.1 s0.
  EXPECT_EQ(random_walk_builds<2>(0.1 * s0, 1e-3 * s0, 100), 1);
  EXPECT_EQ(random_walk_builds<3>(0.1 * s0, 1e-3 * s0, 100), 1);
  // No skin: every step rebuilds.
  EXPECT_EQ(random_walk_builds<2>(0.0, 1e-3 * s0, 100), 100);
  // Larger motion, skin 0.02 s0: some rebuilds, far fewer than steps.
  const long long builds = random_walk_builds<3>(0.02 * s0, 1e-3 * s0, 100);
  EXPECT_GT(builds, 1);
  EXPECT_LT(builds, 50);
}

TEST(PairSearch, RejectsBadInput) {
  const Scene<2> scene = make_scene<2>(2, 3.0 * s0, 1.0 * s0, 0.64 * s0);
  EXPECT_THROW(PairSearch<2>(scene.cell_faces, scene.substrate_faces, 0.0, 0.1), std::invalid_argument);
  EXPECT_THROW(PairSearch<2>(scene.cell_faces, scene.substrate_faces, 1.0, -0.1), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Adhesion term

/// Largest |F - F_fd| over every node component, F_fd = -(E(x + h) - E(x - h)) / (2 h) by
/// central differences of the term's stored energy.
template <class Term, int dim>
double worst_central_difference_error(const Term& term, SystemState<dim>& state, const BodyForces<dim>& forces,
                                      double h) {
  double worst = 0.0;
  for (std::size_t b = 0; b < state.bodies.size(); ++b) {
    for (std::size_t i = 0; i < state.bodies[b].x.size(); ++i) {
      for (int d = 0; d < dim; ++d) {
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

/// graded: each substrate face's well depth scaled by its own factor in 0.5 ... 2 (the adhesion
/// tied to a modulus profile), so that a force from the wrong face's strength shows.
template <int dim>
void expect_forces_are_minus_energy_gradient(int order, unsigned seed, double far_field = 0.0, bool graded = false) {
  Scene<dim> scene = make_scene<dim>(3, 3.0 * s0, 1.5 * s0, 0.64 * s0);
  // 0.25 rad and +-0.1 s0 per node: no two faces parallel, every gap stays above 0.3 s0. The
  // cutoff 3 s0 reaches the cell's top faces too (faces looking away from the substrate).
  perturb(scene, 0.25, 0.1 * s0, seed);
  std::vector<double> strength;
  if (graded) {
    for (std::size_t g = 0; g < scene.substrate_faces.size(); ++g) strength.push_back(0.5 + 1.5 * std::fabs(std::sin(1.3 * g + 0.4)));
  }
  AdhesionTerm<dim> term = make_term(scene, 3.0 * s0, 0.2 * s0, order, far_field, strength);
  BodyForces<dim> forces = zero_forces(scene.state);
  term.add_forces(scene.state, forces);
  ASSERT_GT(term.point_pairs_in_range(), 0);
  double largest = 0.0;
  for (const auto& body : forces) {
    for (const auto& f : body) largest = std::max(largest, f.norm());
  }
  ASSERT_GT(largest, 0.0);
  // Central differences with h = 1e-5 s0. Truncation: h^2 E''' / 6 with E''' ~ F / (0.05 s0)^2
  // (the x^10 core at gaps of 0.3-0.6 s0), ~1e-8 F; round-off: 1e-16 sum|terms| / h, below
  // 1e-9 F even if the terms cancel a thousandfold. 1e-6 of the largest force holds with room.
  const double worst = worst_central_difference_error(term, scene.state, forces, 1e-5 * s0);
  std::printf("  dim %d order %d far field %.2g s0: %lld kernel evaluations, max |F - F_fd| / max |F| = %.2e\n", dim,
              order, far_field / s0, term.point_pairs_in_range(), worst / largest);
  EXPECT_LT(worst, 1e-6 * largest) << "dim " << dim << " order " << order << " largest force " << largest;
  // Back at the original positions the cached energy is the add_forces one.
  EXPECT_EQ(term.energy(scene.state).dissipation_rate, 0.0);
}

TEST(AdhesionTerm, ForcesAreMinusEnergyGradient2D) {
  for (const int order : {1, 2, 3, 5, kMaxFaceQuadratureOrder}) expect_forces_are_minus_energy_gradient<2>(order, 20u + order);
}

TEST(AdhesionTerm, ForcesAreMinusEnergyGradient3D) {
  for (const int order : {1, 2, 5}) expect_forces_are_minus_energy_gradient<3>(order, 30u + order);
}

// Far field at d = 1.2 s0 (faces of 1 s0, centre distances 0.5-4 s0): face pairs at full
// quadrature, in the blend band [1.2, 1.5] s0 (where w'(D) adds its force) and centre-only
// ones all occur, so each branch's force is checked against the energy it adds.
TEST(AdhesionTerm, FarFieldForcesAreMinusEnergyGradient2D) {
  for (const int order : {2, 3}) expect_forces_are_minus_energy_gradient<2>(order, 60u + order, 1.2 * s0);
}

TEST(AdhesionTerm, FarFieldForcesAreMinusEnergyGradient3D) {
  expect_forces_are_minus_energy_gradient<3>(2, 70u, 1.2 * s0);
}

// Per-face well depths (adhesion.epsilon_follows_modulus): the scaled area vectors and the
// scaled area-change force, at full quadrature (orders 1-3), in the four-lane pairs (order 2 in
// 3D) and in the far field.
TEST(AdhesionTerm, GradedStrengthForcesAreMinusEnergyGradient) {
  for (const int order : {1, 2, 3}) expect_forces_are_minus_energy_gradient<2>(order, 80u + order, 0.0, true);
  expect_forces_are_minus_energy_gradient<2>(2, 84u, 1.2 * s0, true);
  for (const int order : {1, 2}) expect_forces_are_minus_energy_gradient<3>(order, 90u + order, 0.0, true);
  expect_forces_are_minus_energy_gradient<3>(2, 94u, 1.2 * s0, true);
}

// A uniform strength s is the term of the well depth s epsilon: the same energy and forces to
// round-off (s a_q against s in epsilon), and its step limit is that of s epsilon.
TEST(AdhesionTerm, AUniformStrengthIsTheDeeperWell) {
  Scene<3> scene = make_scene<3>(3, 3.0 * s0, 1.5 * s0, 0.64 * s0);
  perturb(scene, 0.25, 0.1 * s0, 5u);
  AdhesionTerm<3> graded = make_term(scene, 3.0 * s0, 0.2 * s0, 2, 0.0,
                                     std::vector<double>(scene.substrate_faces.size(), 2.5));
  FlatGapLaw deeper = test_law();
  deeper.lj.epsilon *= 2.5;
  AdhesionTerm<3> plain(0, 1, scene.cell_faces, scene.substrate_faces, deeper, 3.0 * s0, 0.2 * s0, 2);
  BodyForces<3> f_graded = zero_forces(scene.state), f_plain = zero_forces(scene.state);
  graded.add_forces(scene.state, f_graded);
  plain.add_forces(scene.state, f_plain);
  const double energy = plain.energy(scene.state).stored;
  EXPECT_NEAR(graded.energy(scene.state).stored, energy, 1e-13 * std::fabs(energy));
  double largest = 0.0;
  for (const auto& body : f_plain) {
    for (const auto& f : body) largest = std::max(largest, f.norm());
  }
  for (std::size_t b = 0; b < 2; ++b) {
    for (std::size_t i = 0; i < f_plain[b].size(); ++i) EXPECT_NEAR((f_graded[b][i] - f_plain[b][i]).norm(), 0.0, 1e-13 * largest);
  }
  EXPECT_DOUBLE_EQ(graded.step_limits(scene.state)[0].dt, plain.step_limits(scene.state)[0].dt);
}

// On flat facing plates every pair adds energy of one sign (facing area vectors, K_c > 0 beyond
// 0.72 s0), so the far field's relative change of Pi_ac is at most its largest relative change
// of one pair's energy. That is the midpoint rule's error on both faces against the order-2
// Gauss rule: sum over the two faces and their in-plane directions u of (h^2/24) d^2K/du^2, and
// |d^2 r^-n / du^2| <= n (n + 1) r^-(n+2) with n = 4 (K ~ r^-4 in 3D): at most
// 4 x 20 / 24 (h/D)^2 = 3.3 (h/D)^2 <= 3.3 (h/d)^2 for the pairs it applies to (D >= d).
TEST(AdhesionTerm, FarFieldChangesTheFlatEnergyByAtMostTheMidpointError) {
  Scene<3> scene = make_scene<3>(12, 6.0 * s0, 2.0 * s0, 1.0 * s0);  // faces h = 0.5 s0
  const double exact = make_term(scene, 5.0 * s0, 0.2 * s0, 2).energy(scene.state).stored;
  ASSERT_LT(exact, 0.0);
  double previous = std::numeric_limits<double>::infinity();
  for (const double d : {1.5 * s0, 2.0 * s0, 3.0 * s0}) {
    AdhesionTerm<3> term = make_term(scene, 5.0 * s0, 0.2 * s0, 2, d);
    const double change = std::fabs(term.energy(scene.state).stored / exact - 1.0);
    const double bound = 3.3 * (0.5 * s0 / d) * (0.5 * s0 / d);
    std::printf("  far field %.1f s0: relative change of Pi_ac %.2e (bound %.2e)\n", d / s0, change, bound);
    EXPECT_LT(change, bound) << d / s0;
    EXPECT_LT(change, previous) << "a farther switch leaves more pairs at full quadrature";
    previous = change;
  }
}

template <int dim>
void expect_no_net_force_or_torque(unsigned seed, double far_field = 0.0) {
  Scene<dim> scene = make_scene<dim>(4, 3.0 * s0, 1.5 * s0, 0.64 * s0);
  perturb(scene, 0.4, 0.15 * s0, seed);
  AdhesionTerm<dim> term = make_term(scene, 3.0 * s0, 0.2 * s0, 2, far_field);
  BodyForces<dim> forces = zero_forces(scene.state);
  term.add_forces(scene.state, forces);
  Vec<dim> centre = Vec<dim>::Zero();
  for (const auto& x : scene.state.bodies[0].x) centre += x / static_cast<double>(scene.state.bodies[0].x.size());
  Vec<dim> total = Vec<dim>::Zero();
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();
  double force_scale = 0.0, torque_scale = 0.0;
  for (std::size_t b = 0; b < forces.size(); ++b) {
    for (std::size_t i = 0; i < forces[b].size(); ++i) {
      const Vec<dim>& f = forces[b][i];
      const Vec<dim> r = scene.state.bodies[b].x[i] - centre;
      Eigen::Vector3d f3 = Eigen::Vector3d::Zero(), r3 = Eigen::Vector3d::Zero();
      f3.head<dim>() = f;
      r3.head<dim>() = r;
      total += f;
      torque += r3.cross(f3);
      force_scale += f.norm();
      torque_scale += r.norm() * f.norm();
    }
  }
  // Translation and rotation invariance of the discrete energy: zero in exact arithmetic; the
  // sums of a few thousand terms leave ~1e-15 of the sum of their magnitudes.
  std::printf("  dim %d: |sum F| / sum |F| = %.2e, |sum r x F| / sum |r||F| = %.2e\n", dim, total.norm() / force_scale,
              torque.norm() / torque_scale);
  EXPECT_LT(total.norm(), 1e-12 * force_scale) << dim;
  EXPECT_LT(torque.norm(), 1e-12 * torque_scale) << dim;
  EXPECT_GT(force_scale, 0.0);
}

TEST(AdhesionTerm, TotalForceAndTorqueVanish) {
  for (const unsigned seed : {41u, 42u}) {
    expect_no_net_force_or_torque<2>(seed);
    expect_no_net_force_or_torque<3>(seed);
    // The far field's energy, too, depends only on distances and area-vector dot products.
    expect_no_net_force_or_torque<2>(seed, 1.0 * s0);
    expect_no_net_force_or_torque<3>(seed, 1.0 * s0);
  }
}

template <int dim>
void expect_bitwise_independent_of_threads_and_rebuilds(int cells, double far_field = 0.0) {
  Scene<dim> scene = make_scene<dim>(cells, 6.0 * s0, 2.0 * s0, 0.64 * s0);
  perturb(scene, 0.05, 0.05 * s0, 51u);
  const auto run = [&](int threads, double skin) {
    return with_threads(threads, [&] {
      AdhesionTerm<dim> term = make_term(scene, 3.0 * s0, skin, dim == 2 ? 4 : 2, far_field);
      BodyForces<dim> forces = zero_forces(scene.state);
      term.add_forces(scene.state, forces);
      EXPECT_GT(term.point_pairs_in_range(), 8192) << "large enough for the parallel loop";
      return std::pair{forces, term.energy(scene.state).stored};
    });
  };
  const auto one = run(1, 0.2 * s0);
  const auto two = run(2, 0.2 * s0);
  const auto other_list = run(2, 1.0 * s0);  // a longer list: extra pairs add exact zeros
  EXPECT_EQ(one.second, two.second);
  EXPECT_EQ(one.second, other_list.second);
  for (std::size_t b = 0; b < one.first.size(); ++b) {
    for (std::size_t i = 0; i < one.first[b].size(); ++i) {
      ASSERT_EQ(one.first[b][i], two.first[b][i]) << b << " " << i;
      ASSERT_EQ(one.first[b][i], other_list.first[b][i]) << b << " " << i;
    }
  }
}

TEST(AdhesionTerm, BitwiseEqualForOneAndTwoThreads) {
  expect_bitwise_independent_of_threads_and_rebuilds<2>(24);
  expect_bitwise_independent_of_threads_and_rebuilds<3>(6);
  // The far field evaluates fewer kernels: finer meshes keep the loop above its threshold.
  expect_bitwise_independent_of_threads_and_rebuilds<2>(64, 1.0 * s0);
  expect_bitwise_independent_of_threads_and_rebuilds<3>(10, 1.0 * s0);
}

TEST(AdhesionTerm, StepLimitIsTheTwoMassOscillator) {
  Scene<3> scene = make_scene<3>(2, 2.0 * s0, 1.0 * s0, 0.64 * s0);
  // Cell nodes 1e-15 kg, substrate nodes 4e-15 kg; substrate fully fixed except node 0.
  for (auto& m : scene.state.bodies[1].mass) m = 4.0e-15;
  for (auto& f : scene.state.bodies[1].fixed) f = kAllComponents;
  AdhesionTerm<3> term = make_term(scene, 3.0 * s0, 0.2 * s0, 2);
  const double k = flat_stiffness_at_equilibrium(test_law());
  // Cell: 2 x 2 x 2 elements of 1 x 1 x 1 s0; edge and face-centre nodes touch four outer
  // faces, tributary area s0^2, the smallest areal mass (corners: three faces). Substrate: no
  // free node, 1/m_s = 0.
  const double m_cell = 1.0e-15 / (s0 * s0);
  auto limits = term.step_limits(scene.state);
  ASSERT_EQ(limits.size(), 1u);
  EXPECT_EQ(limits[0].mechanism, "adhesion");
  EXPECT_NEAR(limits[0].dt, 2.0 / std::sqrt(k / m_cell), 1e-12 * limits[0].dt);
  // Free substrate nodes: an interior node of the 4 x 4 top has area s0^2, the smallest m_s.
  scene.state.bodies[1].fixed.assign(scene.state.bodies[1].fixed.size(), 0);
  const double m_substrate = 4.0e-15 / (s0 * s0);
  limits = term.step_limits(scene.state);
  EXPECT_NEAR(limits[0].dt, 2.0 / std::sqrt(k * (1.0 / m_cell + 1.0 / m_substrate)), 1e-12 * limits[0].dt);
  EXPECT_EQ(limits[0].body, 0);
}

TEST(AdhesionTerm, RejectsBadInput) {
  const Scene<2> scene = make_scene<2>(2, 3.0 * s0, 1.0 * s0, 0.64 * s0);
  const FlatGapLaw law = test_law();
  EXPECT_THROW(AdhesionTerm<2>(0, 0, scene.cell_faces, scene.substrate_faces, law, s0, 0.1 * s0), std::invalid_argument);
  EXPECT_THROW(AdhesionTerm<2>(0, 1, scene.cell_faces, scene.substrate_faces, law, s0, 0.1 * s0,
                               kMaxFaceQuadratureOrder + 1),
               std::invalid_argument);
  EXPECT_THROW(AdhesionTerm<2>(0, 1, scene.cell_faces, scene.substrate_faces, law, -s0, 0.1 * s0), std::invalid_argument);
  EXPECT_THROW(AdhesionTerm<2>(0, 1, scene.cell_faces, scene.substrate_faces, law, s0, 0.1 * s0, 2, -s0),
               std::invalid_argument);
  FlatGapLaw bad = law;
  bad.beta_1 = 0.0;
  EXPECT_THROW(AdhesionTerm<2>(0, 1, scene.cell_faces, scene.substrate_faces, bad, s0, 0.1 * s0), std::invalid_argument);
}

// Local-gap adhesion (core/adhesion/local_gap_adhesion.hpp)

template <int dim>
void expect_local_gap_forces_are_minus_energy_gradient(int order, unsigned seed,
                                                       SurfaceGeometry geometry = SurfaceGeometry::planar) {
  Scene<dim> scene = make_scene<dim>(3, 3.0 * s0, 1.5 * s0, 0.64 * s0);
  // Smaller tilt than the pair term's check (0.1 rad): every cell point keeps a substrate face
  // below it and its gap above the 0.3 s0 floor, where U is the flat law itself.
  perturb(scene, 0.1, 0.05 * s0, seed);
  const bool revolved = geometry == SurfaceGeometry::revolved;
  if (revolved) {
    // Off the axis (r = 0.5 ... 4.5 s0): an annular cell over an annular substrate, where every
    // ring has a radius and the hoop parts of the area vectors' gradients are all exercised.
    for (auto& body : scene.state.bodies) {
      for (auto& x : body.x) x[0] += 2.0 * s0;
    }
  }
  LocalGapAdhesionTerm<dim> term(0, 1, scene.cell_faces, scene.substrate_faces, test_law(), 3.0 * s0, order, geometry);
  BodyForces<dim> forces = zero_forces(scene.state);
  term.add_forces(scene.state, forces);
  double largest = 0.0;
  Vec<dim> total = Vec<dim>::Zero();
  double magnitude = 0.0;
  for (const auto& body : forces) {
    for (const auto& f : body) {
      largest = std::max(largest, f.norm());
      total += f;
      magnitude += f.norm();
    }
  }
  ASSERT_GT(largest, 0.0);
  // Newton's third law holds point by point (the reaction is -N_b times the gap force and the
  // area gradients sum to zero): round-off of the sum, ~1e-15 of the magnitudes. Revolved, the
  // axial forces alone: the radial ones of a ring pair are its hoop stress, not a reaction.
  EXPECT_LT(revolved ? std::fabs(total[dim - 1]) : total.norm(), 1e-12 * magnitude) << dim;
  // Central differences with h = 1e-5 s0, as for the pair term above: truncation ~1e-8 and
  // round-off ~1e-9 of the largest force. A point whose foot crosses a substrate face edge
  // within h would see the kink of grad h; with the seeds here none does.
  const double worst = worst_central_difference_error(term, scene.state, forces, 1e-5 * s0);
  std::printf("  local gap, dim %d order %d%s: max |F - F_fd| / max |F| = %.2e\n", dim, order,
              revolved ? " revolved" : "", worst / largest);
  EXPECT_LT(worst, 1e-6 * largest) << "dim " << dim << " order " << order;
}

TEST(LocalGapAdhesion, ForcesAreMinusEnergyGradient2D) {
  for (const int order : {1, 2, 3}) expect_local_gap_forces_are_minus_energy_gradient<2>(order, 50u + order);
}

TEST(LocalGapAdhesion, ForcesAreMinusEnergyGradient3D) {
  for (const int order : {1, 2}) expect_local_gap_forces_are_minus_energy_gradient<3>(order, 60u + order);
}

TEST(LocalGapAdhesion, ForcesAreMinusEnergyGradientRevolved) {
  for (const int order : {1, 2, 3}) {
    expect_local_gap_forces_are_minus_energy_gradient<2>(order, 70u + order, SurfaceGeometry::revolved);
  }
}

TEST(LocalGapAdhesion, FlatPairHoldsTheFlatLawsEnergy) {
  // Parallel flat faces at gap g: Pi = U_c(g) x the cell's bottom area, exactly (the top faces
  // lie 2 s0 higher, the sides add nothing: their a . e_up is zero).
  for (const double gap : {0.5 * s0, 0.64 * s0, 1.2 * s0}) {
    Scene<3> scene = make_scene<3>(3, 3.0 * s0, 1.5 * s0, gap);
    LocalGapAdhesionTerm<3> term(0, 1, scene.cell_faces, scene.substrate_faces, test_law(), 5.0 * s0, 2);
    const double expected = (flat_energy_with_cutoff(test_law(), gap, 5.0 * s0, 3) +
                             flat_energy_with_cutoff(test_law(), gap + 2.0 * s0, 5.0 * s0, 3) * -1.0) *
                            9.0 * s0 * s0;
    // The top faces at gap + 2 s0 carry -U_c(g + 2 s0) (they look up): the signed projected area.
    EXPECT_NEAR(term.energy(scene.state).stored, expected, 1e-12 * std::fabs(expected)) << gap;
  }
}

}  // namespace

namespace cellspread {
namespace {

// Sliding invariance, and how far the quadrature falls short of it: a flat block over a flat slab
// that reaches beyond the cutoff on every side feels, in the continuum, no tangential force at any
// offset (the double integral is invariant under the block's translation). The quadrature's points
// on the two surfaces line up differently at each offset, so the discrete force has a tangential
// part periodic in the slab's element; it is what pins a weakly driven crawling cell
// (studies/crawl2d.toml). Measured over one slab element (h = s0) of sliding, the largest |F_x|
// over the well's force scale |E| / s0: at the equilibrium gap 0.64 s0 it is 0.69 / 0.22 / 0.079 /
// 0.016 / 2.6e-3 / 4.2e-4 / 4.7e-5 / 1.2e-5 for orders 1-8; at 0.9 s0, 0.12 / 6.9e-3 / 3.6e-4 /
// 9.0e-5 and then 4e-5 to 7e-5. The pair integrand varies on the scale of the gap, so an element
// wider than the gap resolves it poorly: the corrugation shrinks with the order, and faster where
// the gap is wider, until it meets the cut: the shifted-force kernel's K_c'' jumps at rc, where
// the quadrature's error falls only algebraically (the floor is 1e-5 at rc = 4 s0).
TEST(AdhesionTerm, SlidingForceOfAFlatBlockIsTheQuadraturesCorrugation) {
  for (const double gap : {0.64 * s0, 0.9 * s0}) {  // about the equilibrium gap g* = 0.637 s0, and beyond it
    std::printf("  gap %.2f s0:", gap / s0);
    double previous = std::numeric_limits<double>::infinity();
    for (int order = 1; order <= kMaxFaceQuadratureOrder; ++order) {
      Scene<2> scene = make_scene<2>(3, 3.0 * s0, 4.0 * s0, gap);
      const std::vector<Vec<2>> resting = scene.state.bodies[0].x;
      AdhesionTerm<2> term = make_term(scene, 3.0 * s0, 0.2 * s0, order);
      const double element = s0;  // the slab's top element: 11 cells over 11 s0
      double worst = 0.0, energy = 0.0;
      for (int k = 0; k <= 20; ++k) {
        for (std::size_t i = 0; i < resting.size(); ++i) scene.state.bodies[0].x[i] = resting[i] + Vec<2>(k * element / 20.0, 0.0);
        BodyForces<2> forces = zero_forces(scene.state);
        term.add_forces(scene.state, forces);
        Vec<2> net = Vec<2>::Zero();
        for (const Vec<2>& f : forces[0]) net += f;
        worst = std::max(worst, std::fabs(net[0]));
        energy = std::max(energy, std::fabs(term.energy(scene.state).stored));
      }
      // The force scale of the well: |E| / s0 (the block's whole adhesion energy over the range).
      const double corrugation = worst / (energy / s0);
      std::printf("  order %d: %.2e", order, corrugation);
      // Gauss-Legendre of order n is exact to degree 2n - 1: every order added lowers the error
      // on the smooth integrand, at the equilibrium gap through order 8, at 0.9 s0 until the
      // cut's floor (below 1e-4, from order 5).
      if (gap < 0.8 * s0 || order <= 5) {
        EXPECT_LT(corrugation, previous) << "gap " << gap / s0 << " s0, order " << order;
      }
      previous = corrugation;
      // Where the gap (0.9 s0) is near the element, order 4 resolves the integrand: the continuum's
      // zero to 1e-3 of the force scale, as does order 8 at the equilibrium gap.
      if ((gap > 0.8 * s0 && order >= 4) || order == 8) {
        EXPECT_LT(corrugation, 1e-3) << "gap " << gap / s0 << " s0, order " << order;
      }
    }
    std::printf("  (largest |F_x| over one slab element of sliding, over |E| / s0)\n");
  }
}

}  // namespace
}  // namespace cellspread
