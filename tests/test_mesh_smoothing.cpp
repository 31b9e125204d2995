// ALE rezone of the cell mesh (cell/rezone.hpp): interior smoothing raises the
// worst scaled Jacobian, keeps the surface, keeps every element's J_bar and nearly the mass.

#include "cell/rezone.hpp"

#include "cell/fluid_kernel.hpp"
#include "mesh/generators.hpp"
#include "mesh/quality.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <span>
#include <numeric>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

namespace cellspread {
namespace {

/// A bare kernel as the rezone sees a fluid term (cell/rezonable_fluid.hpp).
template <int dim>
class KernelFluid final : public cellspread::RezonableFluid<dim> {
 public:
  KernelFluid(cellspread::CellFluidKernel<dim>& kernel, double density) : kernel_(kernel), density_(density) {}
  int body() const override { return 0; }
  void rezone(std::span<const cellspread::Vec<dim>> x_old, std::span<const cellspread::Vec<dim>> x_new) override {
    kernel_.rezone(x_old, x_new);
  }
  void lumped_masses_into(std::span<double> masses) const override { kernel_.lumped_masses_into(density_, masses); }

 private:
  cellspread::CellFluidKernel<dim>& kernel_;
  double density_;
};

template <int dim>
std::unique_ptr<KernelFluid<dim>> rezonable(cellspread::CellFluidKernel<dim>& kernel, double density) {
  return std::make_unique<KernelFluid<dim>>(kernel, density);
}


using Dimensions = ::testing::Types<std::integral_constant<int, 2>, std::integral_constant<int, 3>>;

struct BallName {
  template <typename T>
  static std::string GetName(int) {
    return T::value == 2 ? "disk" : "ball";
  }
};

constexpr CellFluid paper_cell_fluid{2.2e8, 1.0e-2};
constexpr double paper_density = 1.0e3;
constexpr double radius = 5.0e-6;  // m

std::string scientific(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3e", value);
  return text;
}

template <int dim>
Mesh<dim> ball(int core_cells, int shell_layers) {
  return make_ball<dim>(BallSpec{radius, core_cells, shell_layers, 0.358, 1.0}, Vec<dim>::Zero());
}

/// Every node moved at random by up to `fraction` of the core element size per axis (surface
/// nodes too: the surface need not be a circle for the rezone).
template <int dim>
std::vector<Vec<dim>> distorted(const Mesh<dim>& mesh, int core_cells, double fraction, unsigned seed) {
  const double h = 2.0 * 0.358 * radius / core_cells;
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(-fraction * h, fraction * h);
  std::vector<Vec<dim>> x = mesh.nodes;
  for (Vec<dim>& node : x) {
    for (int d = 0; d < dim; ++d) node[d] += uniform(random);
  }
  return x;
}

template <int dim>
double min_scaled_jacobian(Mesh<dim> mesh, const std::vector<Vec<dim>>& x) {
  mesh.nodes = x;
  double worst = 1.0;
  for (int e = 0; e < mesh.element_count(); ++e) worst = std::min(worst, scaled_jacobian(mesh, e));
  return worst;
}

template <int dim>
std::vector<double> mean_jacobians(Mesh<dim> mesh, const std::vector<Vec<dim>>& x, const CellFluidKernel<dim>& kernel) {
  mesh.nodes = x;
  std::vector<double> j(mesh.element_count());
  for (int e = 0; e < mesh.element_count(); ++e) j[e] = element_volume(mesh, e) / kernel.reference_volume(e);
  return j;
}

template <typename T>
class MeshSmoothing : public ::testing::Test {};
TYPED_TEST_SUITE(MeshSmoothing, Dimensions, BallName);

// A distorted ball whose material sits at J_bar = 1 +- 1e-4 (the nearly incompressible
// fluid's range), rezoned 10 times with w = 0.5.
TYPED_TEST(MeshSmoothing, RaisesQualityKeepsSurfaceJbarAndMass) {
  constexpr int dim = TypeParam::value;
  const int n = dim == 2 ? 8 : 4;
  const Mesh<dim> mesh = ball<dim>(n, dim == 2 ? 4 : 2);
  Mesh<dim> material = mesh;
  material.nodes = distorted<dim>(mesh, n, dim == 2 ? 0.3 : 0.2, 7);  // the distorted reference configuration
  CellFluidKernel<dim> kernel(material, paper_cell_fluid);
  BodyState<dim> body;
  body.x = material.nodes;
  // A small compression pattern: J_bar varies by ~1e-4 between elements.
  std::mt19937 random(11);
  std::uniform_real_distribution<double> wiggle(-2e-5, 2e-5);
  const double h = 2.0 * 0.358 * radius / n;
  for (Vec<dim>& node : body.x) {
    for (int d = 0; d < dim; ++d) node[d] += wiggle(random) * h;
  }
  body.v.assign(body.x.size(), Vec<dim>::Zero());
  body.fixed.assign(body.x.size(), 0);
  body.mass = kernel.lumped_masses(paper_density);
  const std::vector<Vec<dim>> x_before = body.x;
  const std::vector<double> j_before = mean_jacobians(mesh, body.x, kernel);
  const double mass_before = std::accumulate(body.mass.begin(), body.mass.end(), 0.0);
  const double quality_before = min_scaled_jacobian(mesh, body.x);
  ASSERT_GT(quality_before, 0.0);
  const auto [j_min, j_max] = std::minmax_element(j_before.begin(), j_before.end());
  ASSERT_GT(*j_max - *j_min, 1e-5);  // the remap has J_bar variations to carry

  CellMeshSmoother<dim> smoother(mesh, body.fixed, 0.5);
  EXPECT_EQ(smoother.interior_node_count(), mesh.node_count() - static_cast<int>(mesh.node_sets.at("outer").size()));
  for (int pass = 0; pass < 10; ++pass) smoother.rezone(body, *rezonable(kernel, paper_density));

  const double quality_after = min_scaled_jacobian(mesh, body.x);
  ::testing::Test::RecordProperty("min_scaled_jacobian_before", std::to_string(quality_before));
  ::testing::Test::RecordProperty("min_scaled_jacobian_after", std::to_string(quality_after));
  EXPECT_GT(quality_after, quality_before + 0.1) << quality_before << " -> " << quality_after;

  for (const int node : mesh.node_sets.at("outer")) {
    EXPECT_EQ(std::memcmp(body.x[node].data(), x_before[node].data(), sizeof(double) * dim), 0) << "node " << node;
  }
  double interior_moved = 0.0;
  for (std::size_t i = 0; i < body.x.size(); ++i) interior_moved = std::max(interior_moved, (body.x[i] - x_before[i]).norm());
  EXPECT_GT(interior_moved, 0.05 * h);

  const std::vector<double> j_after = mean_jacobians(mesh, body.x, kernel);
  double worst_change = 0.0;
  for (std::size_t e = 0; e < j_after.size(); ++e) worst_change = std::max(worst_change, std::fabs(j_after[e] - j_before[e]));
  EXPECT_LT(worst_change, 1e-13);

  // The kernel's own check agrees: every corner ratio equals J_bar right after a rezone.
  const JacobianCheck check = kernel.min_jacobian(body.x);
  EXPECT_NEAR(check.min_mean_jacobian, *j_min, 1e-13);
  EXPECT_NEAR(check.min_corner_jacobian, check.min_mean_jacobian, 1e-12);

  const double mass_after = std::accumulate(body.mass.begin(), body.mass.end(), 0.0);
  const double relative_mass_change = std::fabs(mass_after - mass_before) / mass_before;
  ::testing::Test::RecordProperty("relative_mass_change", scientific(relative_mass_change));
  EXPECT_LT(relative_mass_change, 1e-3);
  EXPECT_GT(relative_mass_change, 0.0);
  // The masses are rho int N_a dV0 of the new V0: their sum is rho sum V0.
  double reference_volume = 0.0;
  for (int e = 0; e < kernel.element_count(); ++e) reference_volume += kernel.reference_volume(e);
  EXPECT_NEAR(mass_after, paper_density * reference_volume, 1e-12 * mass_after);
}

// Fixed nodes stay, a zero weight moves nothing, and a rezone of an unmoved mesh changes no V0.
TYPED_TEST(MeshSmoothing, FixedNodesAndZeroWeightStay) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> mesh = ball<dim>(4, 2);
  std::vector<Vec<dim>> x = distorted<dim>(mesh, 4, 0.2, 3);
  std::vector<std::uint8_t> fixed(mesh.node_count(), 0);
  fixed[0] = kAllComponents;
  CellMeshSmoother<dim> moving(mesh, fixed, 0.7);
  const std::vector<Vec<dim>> before = x;
  EXPECT_GT(moving.smooth(x), 0);
  EXPECT_EQ(x[0], before[0]);

  std::vector<Vec<dim>> y = before;
  CellMeshSmoother<dim> still(mesh, fixed, 0.0);
  still.smooth(y);
  EXPECT_EQ(y, before);
  EXPECT_THROW(CellMeshSmoother<dim>(mesh, fixed, 1.5), std::invalid_argument);
}

// The quality guard (cell/rezone.hpp): on heavily distorted balls (many elements
// below kFloor), one pass leaves every element at or above min(kFloor, the worst element
// sharing a node with it before the pass), so the mesh's worst Jacobian never falls, and the
// worst element itself is repaired: the guard lets a better neighbour lose a little for it.
// (These random meshes have one bad spot each, which the former guard repaired as well; the
// trap it fell into is the next test.)
TYPED_TEST(MeshSmoothing, GuardLetsTheWorstElementBeRepaired) {
  constexpr int dim = TypeParam::value;
  const int core = 4;
  const Mesh<dim> mesh = ball<dim>(core, 2);
  const std::vector<std::uint8_t> fixed(mesh.node_count(), 0);
  std::vector<std::vector<int>> elements_of(mesh.node_count());
  for (int e = 0; e < mesh.element_count(); ++e) {
    for (const int node : mesh.elements[e]) elements_of[node].push_back(e);
  }
  int repaired = 0;
  int considered = 0;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    // The mildest distortion (steps of 0.05 of the core element) with a worst element below kFloor.
    Mesh<dim> work = mesh;
    std::vector<double> before(mesh.element_count());
    auto worst = before.begin();
    for (double fraction = 0.2; fraction < 0.61; fraction += 0.05) {
      work.nodes = distorted<dim>(mesh, core, fraction, seed);
      for (int e = 0; e < mesh.element_count(); ++e) before[e] = scaled_jacobian(work, e);
      worst = std::min_element(before.begin(), before.end());
      if (*worst < CellMeshSmoother<dim>::kFloor) break;
    }
    if (!(*worst > 0.0) || !(*worst < CellMeshSmoother<dim>::kFloor)) continue;
    const int worst_element = static_cast<int>(worst - before.begin());
    ++considered;
    CellMeshSmoother<dim> smoother(mesh, fixed, 0.5);
    smoother.smooth(work.nodes);
    double worst_after = 1.0;
    for (int e = 0; e < mesh.element_count(); ++e) {
      double floor = CellMeshSmoother<dim>::kFloor;
      for (const int node : mesh.elements[e]) {
        for (const int other : elements_of[node]) floor = std::min(floor, before[other]);
      }
      const double after = scaled_jacobian(work, e);
      EXPECT_GE(after, floor) << "seed " << seed << ", element " << e;
      worst_after = std::min(worst_after, after);
    }
    EXPECT_GE(worst_after, *worst) << "seed " << seed;
    const double repaired_quality = scaled_jacobian(work, worst_element);
    if (repaired_quality > *worst + 0.01) ++repaired;
  }
  ::testing::Test::RecordProperty("worst_elements_repaired", std::to_string(repaired));
  EXPECT_GE(considered, 3);
  EXPECT_EQ(repaired, considered);
}

// The case that the former guard (an element below kFloor might lose nothing) got wrong: the
// quick stiffness study's case III (studies/fig10_12_stiffness_quick.toml, 4^3 core + 2 shell
// layers) one step before interior element 222 inverted at 0.453 t0 (tests/data, positions
// written by that run). The neighbour mean lifts 222 from 3.5e-6 to 0.131 but lowers surface
// element 223 below it (its surface nodes stay) by a little; the former guard then held 223's
// nodes, 46 of the 223 interior nodes in the cascade and all but one of 222's, and 222 stayed
// at 3.5e-6. Now 222 is repaired and the worst element of the mesh rises to 0.0727.
TEST(MeshSmoothingGuard, RepairsTheCollapsedElementOfStiffnessCaseIII) {
  const Mesh<3> mesh = ball<3>(4, 2);
  std::vector<Vec<3>> x;
  {
    std::FILE* file = std::fopen(CELLSPREAD_SOURCE_DIR "/tests/data/stiffness_quick_III_cell_step41835.txt", "r");
    ASSERT_NE(file, nullptr);
    char line[256];
    while (std::fgets(line, sizeof line, file) != nullptr) {
      if (line[0] == '#') continue;
      Vec<3> p;
      ASSERT_EQ(std::sscanf(line, "%lf %lf %lf", &p[0], &p[1], &p[2]), 3);
      x.push_back(p);
    }
    std::fclose(file);
  }
  ASSERT_EQ(static_cast<int>(x.size()), mesh.node_count());
  Mesh<3> work = mesh;
  work.nodes = x;
  const double before = scaled_jacobian(work, 222);
  ASSERT_GT(before, 0.0);
  ASSERT_LT(before, 1e-4);
  EXPECT_EQ(mesh_quality(work).min_scaled_jacobian, before);  // 222 is the worst
  CellMeshSmoother<3> smoother(mesh, std::vector<std::uint8_t>(mesh.node_count(), 0), 0.5);
  EXPECT_EQ(smoother.smooth(work.nodes), smoother.interior_node_count());  // nothing held back
  EXPECT_GT(scaled_jacobian(work, 222), 0.13);
  EXPECT_GT(mesh_quality(work).min_scaled_jacobian, 0.07);
}

// Bit for bit the same on 1 and 2 threads, on a mesh above the parallel thresholds.
TYPED_TEST(MeshSmoothing, ThreadCountInvariant) {
  constexpr int dim = TypeParam::value;
  const int n = dim == 2 ? 40 : 10;
  const Mesh<dim> mesh = ball<dim>(n, dim == 2 ? 20 : 5);
  ASSERT_GT(mesh.element_count(), 2048);
  const auto run = [&](int threads) {
    const int previous = omp_get_max_threads();
    omp_set_num_threads(threads);
    Mesh<dim> material = mesh;
    material.nodes = distorted<dim>(mesh, n, 0.25, 5);
    CellFluidKernel<dim> kernel(material, paper_cell_fluid);
    BodyState<dim> body;
    body.x = material.nodes;
    for (Vec<dim>& node : body.x) node *= 1.0 - 1e-5;
    body.fixed.assign(body.x.size(), 0);
    body.mass = kernel.lumped_masses(paper_density);
    CellMeshSmoother<dim> smoother(mesh, body.fixed, 0.5);
    for (int pass = 0; pass < 3; ++pass) smoother.rezone(body, *rezonable(kernel, paper_density));
    omp_set_num_threads(previous);
    return std::make_pair(body.x, body.mass);
  };
  const auto one = run(1);
  const auto two = run(2);
  ASSERT_EQ(one.first.size(), two.first.size());
  EXPECT_EQ(std::memcmp(one.first.data(), two.first.data(), one.first.size() * sizeof(Vec<dim>)), 0);
  EXPECT_EQ(std::memcmp(one.second.data(), two.second.data(), one.second.size() * sizeof(double)), 0);
}

// --- mesh.cell_smoothing_target = "reference_shape" on the graded paper-like ball ---------

/// The paper's cell mesh in 3D (n = 10, L = 5, core fraction 0.358: 4000 hex8), its 2D analogue
/// (n = 20, L = 10) in 2D.
template <int dim>
Mesh<dim> paper_ball() {
  return dim == 2 ? ball<dim>(20, 10) : ball<dim>(10, 5);
}

/// A rotation times a stretch (det > 0): x = A X + b.
template <int dim>
Eigen::Matrix<double, dim, dim> affine_matrix() {
  Eigen::Matrix<double, dim, dim> stretch = Eigen::Matrix<double, dim, dim>::Identity();
  stretch(0, 0) = 1.3;
  stretch(1, 1) = 0.8;
  stretch(0, 1) = 0.15;  // a shear as well
  Eigen::Matrix<double, dim, dim> rotation;
  if constexpr (dim == 2) {
    rotation = Eigen::Rotation2Dd(0.7).toRotationMatrix();
  } else {
    stretch(2, 2) = 1.1;
    rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
  }
  return rotation * stretch;
}

template <int dim>
std::vector<Vec<dim>> affine_state(const Mesh<dim>& mesh) {
  const Eigen::Matrix<double, dim, dim> a = affine_matrix<dim>();
  Vec<dim> b;
  for (int d = 0; d < dim; ++d) b[d] = (1.0 + d) * 1.0e-6;
  std::vector<Vec<dim>> x(mesh.node_count());
  for (int n = 0; n < mesh.node_count(); ++n) x[n] = a * mesh.nodes[n] + b;
  return x;
}

template <int dim>
MeshQuality quality_of(Mesh<dim> mesh, const std::vector<Vec<dim>>& x) {
  mesh.nodes = x;
  return mesh_quality(mesh);
}

template <int dim>
double largest_move(const std::vector<Vec<dim>>& a, const std::vector<Vec<dim>>& b) {
  double move = 0.0;
  for (std::size_t n = 0; n < a.size(); ++n) move = std::max(move, (a[n] - b[n]).norm());
  return move;
}

template <int dim>
double rms_distance(const std::vector<Vec<dim>>& a, const std::vector<Vec<dim>>& b) {
  double sum = 0.0;
  for (std::size_t n = 0; n < a.size(); ++n) sum += (a[n] - b[n]).squaredNorm();
  return std::sqrt(sum / static_cast<double>(a.size()));
}

TEST(MeshSmoothingTarget, NamesAreParsed) {
  EXPECT_EQ(smoothing_target_from_name("neighbour_mean"), SmoothingTarget::NeighbourMean);
  EXPECT_EQ(smoothing_target_from_name("reference_shape"), SmoothingTarget::ReferenceShape);
  EXPECT_EQ(smoothing_target_from_name("reference_shape_repair"), SmoothingTarget::ReferenceShapeRepair);
  EXPECT_THROW(smoothing_target_from_name("laplacian"), std::invalid_argument);
}

// Property 1: the graded reference mesh does not move, where the plain Laplacian moves it.
TYPED_TEST(MeshSmoothing, ReferenceShapeKeepsTheGradedReference) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> mesh = paper_ball<dim>();
  const std::vector<std::uint8_t> fixed(mesh.node_count(), 0);
  const double h_min = mesh_quality(mesh).min_characteristic_length;

  std::vector<Vec<dim>> x = mesh.nodes;
  CellMeshSmoother<dim> keeping(mesh, fixed, 1.0, SmoothingTarget::ReferenceShape);
  EXPECT_EQ(keeping.target(), SmoothingTarget::ReferenceShape);
  keeping.smooth(x);
  const double move = largest_move(x, mesh.nodes) / h_min;

  std::vector<Vec<dim>> y = mesh.nodes;
  CellMeshSmoother<dim> laplacian(mesh, fixed, 1.0);
  laplacian.smooth(y);
  const double laplacian_move = largest_move(y, mesh.nodes) / h_min;
  ::testing::Test::RecordProperty("reference_shape_move_over_h_min", scientific(move));
  ::testing::Test::RecordProperty("neighbour_mean_move_over_h_min", scientific(laplacian_move));
  std::printf("[ reference ] %dD: largest move / h_min: reference_shape %s, neighbour_mean %s\n", dim,
              scientific(move).c_str(), scientific(laplacian_move).c_str());
  // Round-off: c_ij ~ 1 times coordinates ~ r = 18 h_min, eps = 2.2e-16, a few neighbours.
  EXPECT_LT(move, 1e-12);
  // The grading is real: the plain target moves the reference by a good part of an element.
  EXPECT_GT(laplacian_move, 0.05);
}

// Property 2: any affine map of the reference (rotation, stretch and shear, det > 0) is a
// fixed point to round-off, also after repeated rezones.
TYPED_TEST(MeshSmoothing, ReferenceShapeKeepsAffineMaps) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> mesh = paper_ball<dim>();
  ASSERT_GT(affine_matrix<dim>().determinant(), 0.0);
  const std::vector<std::uint8_t> fixed(mesh.node_count(), 0);
  const std::vector<Vec<dim>> affine = affine_state(mesh);
  const double h_min = quality_of(mesh, affine).min_characteristic_length;
  CellMeshSmoother<dim> smoother(mesh, fixed, 1.0, SmoothingTarget::ReferenceShape);
  std::vector<Vec<dim>> x = affine;
  EXPECT_EQ(smoother.smooth(x), smoother.interior_node_count());  // the guard held nothing back
  const double once = largest_move(x, affine) / h_min;
  for (int pass = 0; pass < 9; ++pass) smoother.smooth(x);
  const double ten = largest_move(x, affine) / h_min;
  ::testing::Test::RecordProperty("affine_move_over_h_min_1", scientific(once));
  ::testing::Test::RecordProperty("affine_move_over_h_min_10", scientific(ten));
  std::printf("[ affine    ] %dD: largest move / h_min after 1 and 10 passes: %s %s\n", dim,
              scientific(once).c_str(), scientific(ten).c_str());
  // Round-off as for the reference (the offset b = 1-3 um doubles the coordinates at most).
  EXPECT_LT(once, 1e-12);
  EXPECT_LT(ten, 1e-11);  // ten passes, each adding at most the one-pass round-off
}

// Property 3: a random interior perturbation of the affine state is smoothed away, and the
// mesh keeps the affine state's smallest element and worst scaled Jacobian, while the plain
// neighbour mean, started from the affine state itself, shrinks the smallest element.
TYPED_TEST(MeshSmoothing, ReferenceShapeRemovesNonAffinePerturbations) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> mesh = paper_ball<dim>();
  const std::vector<std::uint8_t> fixed(mesh.node_count(), 0);
  const std::vector<Vec<dim>> affine = affine_state(mesh);
  const MeshQuality affine_quality = quality_of(mesh, affine);
  const double h_min = affine_quality.min_characteristic_length;

  std::vector<char> outer(mesh.node_count(), 0);
  for (const int node : mesh.node_sets.at("outer")) outer[node] = 1;
  std::vector<Vec<dim>> x = affine;
  std::mt19937 random(17);
  std::uniform_real_distribution<double> uniform(-0.15 * h_min, 0.15 * h_min);
  for (int n = 0; n < mesh.node_count(); ++n) {
    if (outer[n]) continue;
    for (int d = 0; d < dim; ++d) x[n][d] += uniform(random);
  }
  const double distance_before = rms_distance(x, affine);
  const MeshQuality perturbed_quality = quality_of(mesh, x);

  constexpr int passes = 40;
  CellMeshSmoother<dim> smoother(mesh, fixed, 0.5, SmoothingTarget::ReferenceShape);
  for (int pass = 0; pass < passes; ++pass) smoother.smooth(x);
  const double distance_after = rms_distance(x, affine);
  const MeshQuality smoothed_quality = quality_of(mesh, x);

  std::vector<Vec<dim>> y = affine;
  CellMeshSmoother<dim> laplacian(mesh, fixed, 0.5);
  for (int pass = 0; pass < passes; ++pass) laplacian.smooth(y);
  const MeshQuality laplacian_quality = quality_of(mesh, y);

  std::printf("[ perturbed ] %dD: largest move from affine / h_min %.4f; rms distance to affine / h_min %.4f -> %.4f; h_min / affine's: perturbed %.4f, "
              "reference_shape %.4f, neighbour_mean %.4f; worst Jacobian affine %.4f perturbed %.4f "
              "reference_shape %.4f neighbour_mean %.4f\n",
              dim, largest_move(x, affine) / h_min, distance_before / h_min, distance_after / h_min,
              perturbed_quality.min_characteristic_length / h_min, smoothed_quality.min_characteristic_length / h_min,
              laplacian_quality.min_characteristic_length / h_min, affine_quality.min_scaled_jacobian,
              perturbed_quality.min_scaled_jacobian, smoothed_quality.min_scaled_jacobian,
              laplacian_quality.min_scaled_jacobian);
  ::testing::Test::RecordProperty("distance_before_over_h_min", scientific(distance_before / h_min));
  ::testing::Test::RecordProperty("distance_after_over_h_min", scientific(distance_after / h_min));
  ::testing::Test::RecordProperty("reference_shape_h_min_ratio",
                                  scientific(smoothed_quality.min_characteristic_length / h_min));
  ::testing::Test::RecordProperty("neighbour_mean_h_min_ratio",
                                  scientific(laplacian_quality.min_characteristic_length / h_min));
  // Measured (40 passes, w = 0.5, perturbation up to 0.15 h_min per axis):
  //   rms distance to the affine state / h_min: 2D 0.119 -> 0.0091, 3D 0.140 -> 0.0040;
  //   smallest element / the affine state's: perturbed 0.856 (2D) 0.842 (3D), after
  //   reference_shape 1.0002 (2D) 0.9994 (3D), after neighbour_mean from the affine state
  //   itself 0.650 (2D) 0.596 (3D); worst scaled Jacobian affine 0.483 (2D) 0.402 (3D),
  //   perturbed 0.406 / 0.229, after reference_shape 0.483 / 0.402. (neighbour_mean raises the
  //   worst Jacobian, to 0.549 / 0.507, by evening out the grading: it is the smallest element
  //   that sets the explicit step.)
  // The slowest (longest-wavelength) modes decay by ~0.94 a pass in 2D: a factor 10 in 40.
  EXPECT_LT(distance_after, 0.1 * distance_before);
  // The smoothed mesh approaches the affine state (from the perturbed side): what is left of
  // the perturbation, at most 0.024 h_min (2D) and 0.009 h_min (3D) at a node, can change an
  // element's length and corner angles by about that much, so 1 % of h_min and 0.005 of the
  // Jacobian; the perturbed state was 14-16 % and 0.08-0.17 below.
  EXPECT_GE(smoothed_quality.min_characteristic_length, 0.99 * h_min);
  EXPECT_GE(smoothed_quality.min_scaled_jacobian, affine_quality.min_scaled_jacobian - 0.005);
  EXPECT_GT(smoothed_quality.min_characteristic_length, perturbed_quality.min_characteristic_length);
  // The plain Laplacian undoes the grading: 35-40 % off the smallest element (0.8: well clear).
  EXPECT_LT(laplacian_quality.min_characteristic_length, 0.8 * h_min);
}

// reference_shape_repair is reference_shape wherever every element of a node is at least
// kRepairBelow (0.35) in scaled Jacobian: bit for bit the same on a mildly perturbed graded
// ball (worst Jacobian 0.4-0.58).
TYPED_TEST(MeshSmoothing, RepairTargetIsReferenceShapeWhereTheMeshIsSound) {
  constexpr int dim = TypeParam::value;
  const int core = dim == 2 ? 8 : 4;
  const Mesh<dim> mesh = ball<dim>(core, 2);
  const std::vector<std::uint8_t> fixed(mesh.node_count(), 0);
  std::vector<Vec<dim>> sound = distorted<dim>(mesh, core, 0.02, 11u);
  Mesh<dim> check = mesh;
  check.nodes = sound;
  ASSERT_GE(mesh_quality(check).min_scaled_jacobian, CellMeshSmoother<dim>::kRepairBelow);
  std::vector<Vec<dim>> repaired = sound;
  CellMeshSmoother<dim> shape(mesh, fixed, 0.5, SmoothingTarget::ReferenceShape);
  CellMeshSmoother<dim> repair(mesh, fixed, 0.5, SmoothingTarget::ReferenceShapeRepair);
  shape.smooth(sound);
  repair.smooth(repaired);
  for (int n = 0; n < mesh.node_count(); ++n) EXPECT_EQ(sound[n], repaired[n]) << "node " << n;
}

// Sliding contact patch: the ball's bottom cap is pressed flat onto z = z0 and its nodes are
// jittered within that plane. With the faces there reported fully in contact, smoothing moves
// the patch nodes within the plane only (z kept to round-off of the projection, 1e-12 of the
// radius), evens them out (rms distance to their surface neighbours' mean falls), leaves every
// node with a free face where it was (bit for bit), and without contact weights moves no
// surface node at all.
TYPED_TEST(MeshSmoothing, ContactPatchSlidesInItsPlaneOnly) {
  constexpr int dim = TypeParam::value;
  const int core = dim == 2 ? 8 : 4;
  const Mesh<dim> mesh = ball<dim>(core, 2);
  const std::vector<std::uint8_t> fixed(mesh.node_count(), 0);
  const auto& faces = mesh.face_sets.at("outer");
  const double z0 = -0.8 * radius;
  std::vector<Vec<dim>> x = mesh.nodes;
  std::mt19937 random(5u);
  std::uniform_real_distribution<double> jitter(-0.05 * radius, 0.05 * radius);
  std::vector<char> on_patch(mesh.node_count(), 0);
  for (const int node : mesh.node_sets.at("outer")) {
    if (x[node][dim - 1] > z0) continue;
    x[node][dim - 1] = z0;
    for (int d = 0; d + 1 < dim; ++d) x[node][d] += jitter(random);
    on_patch[node] = 1;
  }
  for (int n = 0; n < mesh.node_count(); ++n) {
    if (x[n][dim - 1] < z0) x[n][dim - 1] = z0 + 0.01 * radius;  // interior nodes above the plane
  }
  std::vector<double> weights(faces.size(), 0.0);
  std::vector<char> has_free_face(mesh.node_count(), 0);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    bool flat = true;
    for (const int node : faces[f]) flat = flat && on_patch[node];
    weights[f] = flat ? 1.0 : 0.0;
    if (!flat) {
      for (const int node : faces[f]) has_free_face[node] = 1;
    }
  }
  int sliding = 0;
  for (const int node : mesh.node_sets.at("outer")) sliding += on_patch[node] && !has_free_face[node] ? 1 : 0;
  ASSERT_GT(sliding, 0);
  // rms over the sliding nodes of (mean of surface edge neighbours - node), within the plane.
  const auto irregularity = [&](const std::vector<Vec<dim>>& at) {
    std::vector<Vec<dim>> sum(mesh.node_count(), Vec<dim>::Zero());
    std::vector<int> count(mesh.node_count(), 0);
    for (const auto& face : faces) {
      for (std::size_t a = 0; a < face.size(); ++a) {
        for (const std::size_t b : {(a + 1) % face.size(), (a + face.size() - 1) % face.size()}) {
          if (dim == 2 && b != 1 - a) continue;
          sum[face[a]] += at[face[b]];
          ++count[face[a]];
        }
      }
    }
    double total = 0.0;
    for (int n = 0; n < mesh.node_count(); ++n) {
      if (on_patch[n] && !has_free_face[n]) total += (sum[n] / count[n] - at[n]).squaredNorm();
    }
    return std::sqrt(total / sliding);
  };
  CellMeshSmoother<dim> still(mesh, fixed, 0.5);
  still.slide_contact_patch(faces);
  std::vector<Vec<dim>> unchanged = x;
  still.smooth(unchanged);  // no weights: no surface node moves
  for (const int node : mesh.node_sets.at("outer")) EXPECT_EQ(unchanged[node], x[node]) << "node " << node;
  CellMeshSmoother<dim> smoother(mesh, fixed, 0.5);
  smoother.slide_contact_patch(faces);
  std::vector<Vec<dim>> smoothed = x;
  const double before = irregularity(smoothed);
  for (int pass = 0; pass < 10; ++pass) smoother.smooth(smoothed, weights);
  EXPECT_GT(smoother.slid_node_count(), 0);
  const double after = irregularity(smoothed);
  EXPECT_LT(after, 0.5 * before) << "before " << before << " after " << after;
  for (const int node : mesh.node_sets.at("outer")) {
    if (has_free_face[node]) {
      EXPECT_EQ(smoothed[node], x[node]) << "node " << node;
    } else {
      EXPECT_NEAR(smoothed[node][dim - 1], z0, 1e-12 * radius) << "node " << node;
    }
  }
}

}  // namespace
}  // namespace cellspread
