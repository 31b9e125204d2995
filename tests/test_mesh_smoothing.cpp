// ALE rezone of the cell mesh (solver/mesh_smoothing.hpp): interior smoothing raises the
// worst scaled Jacobian, keeps the surface, keeps every element's J_bar and nearly the mass.

#include "solver/mesh_smoothing.hpp"

#include "fem/bulk_kernels.hpp"
#include "mesh/generators.hpp"
#include "mesh/quality.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

namespace cellspread {
namespace {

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
  for (int pass = 0; pass < 10; ++pass) smoother.rezone(body, kernel, paper_density);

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
    for (int pass = 0; pass < 3; ++pass) smoother.rezone(body, kernel, paper_density);
    omp_set_num_threads(previous);
    return std::make_pair(body.x, body.mass);
  };
  const auto one = run(1);
  const auto two = run(2);
  ASSERT_EQ(one.first.size(), two.first.size());
  EXPECT_EQ(std::memcmp(one.first.data(), two.first.data(), one.first.size() * sizeof(Vec<dim>)), 0);
  EXPECT_EQ(std::memcmp(one.second.data(), two.second.data(), one.second.size() * sizeof(double)), 0);
}

}  // namespace
}  // namespace cellspread
