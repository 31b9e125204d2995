#include "mesh/generators.hpp"
#include "mesh/quality.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <stdexcept>
#include <vector>

namespace cellspread {
namespace {

// The paper's bodies (Fan & Li, Sec. 4): a cell of radius 5 um on a 20 um x 4.75 um slab.
// The ball is placed off the origin so nothing can rely on a centre at 0.
constexpr double cell_radius = 5e-6;
const Vec<3> cell_center(1e-6, -2e-6, 7e-6);
const BallSpec paper_cell{cell_radius, 10, 5, 0.358, 1.0};
const SlabSpec paper_substrate{20e-6, 4.75e-6, 18, 9, 3, 0.428, 1.0};

/// The faces of element e (quads in 3D, segments in 2D) as sorted node lists, so that two
/// elements sharing a face produce the same key.
template <int dim>
std::vector<std::vector<int>> element_face_keys(const Mesh<dim>& mesh, int e) {
  std::vector<std::vector<int>> keys;
  for (int d = 0; d < dim; ++d) {
    for (int side = 0; side < 2; ++side) {
      std::vector<int> key;
      for (int c = 0; c < Mesh<dim>::nodes_per_element; ++c) {
        if (reference_corner<dim>(c)[d] == side) key.push_back(mesh.elements[e][c]);
      }
      std::sort(key.begin(), key.end());
      keys.push_back(key);
    }
  }
  return keys;
}

template <int dim>
std::vector<int> sorted(const typename Mesh<dim>::Face& face) {
  std::vector<int> key(face.begin(), face.end());
  std::sort(key.begin(), key.end());
  return key;
}

/// Faces that belong to exactly one element, i.e. the whole boundary of the mesh.
template <int dim>
std::set<std::vector<int>> boundary_face_keys(const Mesh<dim>& mesh) {
  std::map<std::vector<int>, int> owners;
  for (int e = 0; e < mesh.element_count(); ++e) {
    for (const auto& key : element_face_keys(mesh, e)) ++owners[key];
  }
  std::set<std::vector<int>> boundary;
  for (const auto& [key, count] : owners) {
    EXPECT_LE(count, 2) << "a face shared by more than two elements";
    if (count == 1) boundary.insert(key);
  }
  return boundary;
}

/// Every face of the listed sets is a boundary face owned by exactly one element, and together
/// they are the whole boundary, each boundary face listed once.
template <int dim>
void expect_sets_cover_boundary(const Mesh<dim>& mesh, const std::vector<std::string>& names) {
  std::map<std::vector<int>, int> owners;
  for (int e = 0; e < mesh.element_count(); ++e) {
    for (const auto& key : element_face_keys(mesh, e)) ++owners[key];
  }
  std::set<std::vector<int>> listed;
  for (const auto& name : names) {
    for (const auto& face : mesh.face_sets.at(name)) {
      const auto key = sorted<dim>(face);
      EXPECT_EQ(owners[key], 1) << name << ": face not owned by exactly one element";
      EXPECT_TRUE(listed.insert(key).second) << name << ": face listed twice";
    }
  }
  EXPECT_EQ(listed, boundary_face_keys(mesh));
}

/// Area vector of an outward face: (t_y, -t_x) in 2D; 1/2 d_1 x d_2 in 3D, which equals the
/// integral of the normal over the bilinear face exactly.
template <int dim>
Vec<dim> area_vector(const Mesh<dim>& mesh, const typename Mesh<dim>::Face& face) {
  if constexpr (dim == 2) {
    const Vec<2> t = mesh.nodes[face[1]] - mesh.nodes[face[0]];
    return Vec<2>(t.y(), -t.x());
  } else {
    const Vec<3> d1 = mesh.nodes[face[2]] - mesh.nodes[face[0]];
    const Vec<3> d2 = mesh.nodes[face[3]] - mesh.nodes[face[1]];
    return 0.5 * d1.cross(d2);
  }
}

template <int dim>
Vec<dim> face_centre(const Mesh<dim>& mesh, const typename Mesh<dim>::Face& face) {
  Vec<dim> sum = Vec<dim>::Zero();
  for (int node : face) sum += mesh.nodes[node];
  return sum / static_cast<double>(face.size());
}

/// V = (1/dim) sum_f x_f . S_f over the outward faces: the divergence theorem with div x = dim.
/// Exact for straight segments and for bilinear quads (x_f the mean of the corners).
template <int dim>
double volume_from_surface(const Mesh<dim>& mesh, const std::string& set_name) {
  double sum = 0.0;
  for (const auto& face : mesh.face_sets.at(set_name)) {
    sum += face_centre(mesh, face).dot(area_vector(mesh, face));
  }
  return sum / dim;
}

template <int dim>
void expect_every_node_used(const Mesh<dim>& mesh) {
  std::vector<bool> used(mesh.nodes.size(), false);
  for (const auto& element : mesh.elements) {
    for (int node : element) used.at(node) = true;
  }
  EXPECT_EQ(std::count(used.begin(), used.end(), false), 0);
}

template <int dim>
void expect_all_scaled_jacobians_positive(const Mesh<dim>& mesh) {
  for (int e = 0; e < mesh.element_count(); ++e) {
    ASSERT_GT(scaled_jacobian(mesh, e), 0.0) << "element " << e;
  }
}

Mesh<3> unit_cube() {
  Mesh<3> mesh;
  for (int c = 0; c < 8; ++c) {
    const auto offset = reference_corner<3>(c);
    mesh.nodes.push_back(Vec<3>(offset[0], offset[1], offset[2]));
  }
  mesh.elements.push_back({0, 1, 2, 3, 4, 5, 6, 7});
  return mesh;
}

TEST(MeshBall, PaperCountsHex8) {
  const Mesh<3> mesh = make_ball<3>(paper_cell, cell_center);
  EXPECT_EQ(mesh.element_count(), 4000);  // 10^3 + 6 * 10^2 * 5
  EXPECT_EQ(mesh.node_count(), 4341);     // 11^3 + 5 * (6 * 10^2 + 2)
  EXPECT_EQ(mesh.face_sets.at("outer").size(), 600u);
  EXPECT_EQ(mesh.node_sets.at("outer").size(), 602u);
}

TEST(MeshBall, CountsQuad4) {
  const int n = 6;
  const int layers = 3;
  const Mesh<2> mesh = make_ball<2>(BallSpec{1.0, n, layers, 0.5, 2.0}, Vec<2>(0.3, -0.2));
  EXPECT_EQ(mesh.element_count(), n * n + 4 * n * layers);
  EXPECT_EQ(mesh.node_count(), (n + 1) * (n + 1) + 4 * n * layers);
  EXPECT_EQ(mesh.face_sets.at("outer").size(), std::size_t(4 * n));
  EXPECT_EQ(mesh.node_sets.at("outer").size(), std::size_t(4 * n));
}

TEST(MeshBall, EveryScaledJacobianPositive) {
  expect_all_scaled_jacobians_positive(make_ball<3>(paper_cell, cell_center));
  for (double grading : {0.25, 4.0}) {
    expect_all_scaled_jacobians_positive(
        make_ball<3>(BallSpec{cell_radius, 7, 4, 0.55, grading}, cell_center));
    expect_all_scaled_jacobians_positive(
        make_ball<2>(BallSpec{cell_radius, 7, 4, 0.65, grading}, Vec<2>(1e-6, 2e-6)));
  }
}

TEST(MeshBall, OuterSetIsTheWholeBoundaryOwnedOnce) {
  const Mesh<3> ball3 = make_ball<3>(paper_cell, cell_center);
  expect_sets_cover_boundary(ball3, {"outer"});
  expect_every_node_used(ball3);
  const Mesh<2> ball2 = make_ball<2>(BallSpec{cell_radius, 6, 3, 0.5, 1.0}, Vec<2>::Zero());
  expect_sets_cover_boundary(ball2, {"outer"});
  expect_every_node_used(ball2);
}

TEST(MeshBall, OuterNodesLieOnTheSphere) {
  const Mesh<3> mesh = make_ball<3>(paper_cell, cell_center);
  for (int node : mesh.node_sets.at("outer")) {
    // r q/|q| is exact up to the rounding of one normalisation and one shift: a few ulps.
    EXPECT_NEAR((mesh.nodes[node] - cell_center).norm(), cell_radius, 1e-14 * cell_radius);
  }
}

// Element volumes and the divergence-theorem surface integral are both exact for the
// trilinear/bilinear geometry, so they may differ only by the rounding of ~10^4 summed terms
// of comparable size: 1e-12 relative is far above that and far below any orientation or
// missing-face error (one face of 600 is ~1e-3 of the total, a flipped one twice that).
TEST(MeshBall, VolumeFromElementsMatchesDivergenceTheorem) {
  const Mesh<3> ball3 = make_ball<3>(paper_cell, cell_center);
  const double volume3 = mesh_quality(ball3).total_volume;
  EXPECT_NEAR(volume_from_surface(ball3, "outer"), volume3, 1e-12 * volume3);
  const Mesh<2> ball2 = make_ball<2>(BallSpec{cell_radius, 8, 4, 0.4, 1.5}, Vec<2>(3e-6, 1e-6));
  const double volume2 = mesh_quality(ball2).total_volume;
  EXPECT_NEAR(volume_from_surface(ball2, "outer"), volume2, 1e-12 * volume2);
}

// Facets are chords of the sphere of angular width ~ (pi/2)/n, so the missing volume is a
// sagitta effect ~ 1/n^2: halving the cell size must cut the error by about 4 (accepted 3..5,
// since the facets are not all the same size at small n), and at n = 32 it is ~1e-3
// (measured 1.2e-3 in 3D, 4.5e-4 in 2D) against the 2e-3 / 1e-3 bounds checked.
TEST(MeshBall, VolumeConvergesToBallSecondOrder) {
  const double sphere = 4.0 / 3.0 * std::numbers::pi;
  const double disk = std::numbers::pi;
  std::vector<double> errors3;
  std::vector<double> errors2;
  for (int n : {8, 16, 32}) {
    const BallSpec spec{1.0, n, n / 2, 0.4, 1.0};
    errors3.push_back(1.0 - mesh_quality(make_ball<3>(spec, Vec<3>::Zero())).total_volume / sphere);
    errors2.push_back(1.0 - mesh_quality(make_ball<2>(spec, Vec<2>::Zero())).total_volume / disk);
  }
  for (const auto* errors : {&errors3, &errors2}) {
    for (double error : *errors) EXPECT_GT(error, 0.0) << "inscribed facets can only miss volume";
    for (std::size_t i = 0; i + 1 < errors->size(); ++i) {
      const double ratio = (*errors)[i] / (*errors)[i + 1];
      EXPECT_GT(ratio, 3.0);
      EXPECT_LT(ratio, 5.0);
    }
  }
  EXPECT_LT(errors3.back(), 2e-3);
  EXPECT_LT(errors2.back(), 1e-3);
}

TEST(MeshBall, ShellGradingIsOutermostOverInnermostLayer) {
  // Along the +x axis through the centre of a cube face the shell nodes are collinear, so
  // their spacing is exactly the layer thickness (n even puts a grid line on the axis).
  const double grading = 3.0;
  const Mesh<3> mesh = make_ball<3>(BallSpec{1.0, 4, 5, 0.4, grading}, Vec<3>::Zero());
  std::vector<double> axis;
  for (const Vec<3>& x : mesh.nodes) {
    if (std::abs(x.y()) < 1e-14 && std::abs(x.z()) < 1e-14 && x.x() > 0.4 - 1e-12) {
      axis.push_back(x.x());
    }
  }
  std::sort(axis.begin(), axis.end());
  ASSERT_EQ(axis.size(), 6u);  // the cube face and 5 shell layers
  EXPECT_NEAR(axis.front(), 0.4, 1e-15);
  EXPECT_NEAR(axis.back(), 1.0, 1e-15);
  // Rounding of a few subtractions of O(1) numbers: 1e-12 is generous and still strict.
  EXPECT_NEAR((axis[5] - axis[4]) / (axis[1] - axis[0]), grading, 1e-12);
}

TEST(MeshBall, RejectsInvalidSpecs) {
  const Vec<3> origin = Vec<3>::Zero();
  EXPECT_THROW(make_ball<3>(BallSpec{0.0, 10, 5, 0.4, 1.0}, origin), std::invalid_argument);
  EXPECT_THROW(make_ball<3>(BallSpec{1.0, 0, 5, 0.4, 1.0}, origin), std::invalid_argument);
  EXPECT_THROW(make_ball<3>(BallSpec{1.0, 10, 0, 0.4, 1.0}, origin), std::invalid_argument);
  EXPECT_THROW(make_ball<3>(BallSpec{1.0, 10, 5, 0.0, 1.0}, origin), std::invalid_argument);
  EXPECT_THROW(make_ball<3>(BallSpec{1.0, 10, 5, 0.4, 0.0}, origin), std::invalid_argument);
  // 0.6 puts the cube's corners outside the sphere (0.6 sqrt(3) > 1) but not the square's.
  EXPECT_THROW(make_ball<3>(BallSpec{1.0, 10, 5, 0.6, 1.0}, origin), std::invalid_argument);
  EXPECT_NO_THROW(make_ball<2>(BallSpec{1.0, 10, 5, 0.6, 1.0}, Vec<2>::Zero()));
  EXPECT_THROW(make_ball<2>(BallSpec{1.0, 10, 5, 0.71, 1.0}, Vec<2>::Zero()),
               std::invalid_argument);
}

TEST(MeshSubstrate, PaperCountsHex8) {
  const Mesh<3> mesh = make_substrate<3>(paper_substrate);
  EXPECT_EQ(mesh.element_count(), 2916);  // 3 * (18^2 + 4 * 18 * 9)
  EXPECT_EQ(mesh.node_count(), 4036);     // 4 * (19^2 + 4 * 18 * 9)
  EXPECT_EQ(mesh.face_sets.at("top").size(), 972u);
  EXPECT_EQ(mesh.face_sets.at("bottom").size(), 972u);
  EXPECT_EQ(mesh.face_sets.at("side").size(), 216u);  // 4 * 18 segments * 3 layers
  EXPECT_EQ(mesh.node_sets.at("top").size(), 1009u);
  EXPECT_EQ(mesh.node_sets.at("side").size(), 288u);
}

TEST(MeshSubstrate, CountsQuad4) {
  const Mesh<2> mesh = make_substrate<2>(paper_substrate);
  const int columns = 18 + 2 * 9;
  EXPECT_EQ(mesh.element_count(), columns * 3);
  EXPECT_EQ(mesh.node_count(), (columns + 1) * 4);
  EXPECT_EQ(mesh.face_sets.at("top").size(), std::size_t(columns));
  EXPECT_EQ(mesh.face_sets.at("bottom").size(), std::size_t(columns));
  EXPECT_EQ(mesh.face_sets.at("side").size(), 6u);
}

TEST(MeshSubstrate, EveryScaledJacobianPositive) {
  expect_all_scaled_jacobians_positive(make_substrate<3>(paper_substrate));
  expect_all_scaled_jacobians_positive(make_substrate<2>(paper_substrate));
  expect_all_scaled_jacobians_positive(
      make_substrate<3>(SlabSpec{20e-6, 4.75e-6, 6, 5, 2, 0.65, 0.3}));
}

TEST(MeshSubstrate, FaceSetsAreTheWholeBoundaryOwnedOnce) {
  const Mesh<3> slab3 = make_substrate<3>(paper_substrate);
  expect_sets_cover_boundary(slab3, {"top", "bottom", "side"});
  expect_every_node_used(slab3);
  const Mesh<2> slab2 = make_substrate<2>(paper_substrate);
  expect_sets_cover_boundary(slab2, {"top", "bottom", "side"});
  expect_every_node_used(slab2);
}

/// The slab's volume, after checking that its top, bottom and side faces enclose it: the
/// divergence theorem over them gives the mesh's volume to 1e-12 relative.
template <int dim>
double expect_slab_faces_enclose_volume(const Mesh<dim>& slab) {
  const double volume = mesh_quality(slab).total_volume;
  const double surface = volume_from_surface(slab, "top") +
                         volume_from_surface(slab, "bottom") +
                         volume_from_surface(slab, "side");
  EXPECT_NEAR(surface, volume, 1e-12 * volume);
  return volume;
}

// Same reasoning and tolerance as for the ball: both sides are exact for the Q1 geometry.
TEST(MeshSubstrate, FaceSetsPointOutward) {
  const Mesh<3> slab3 = make_substrate<3>(paper_substrate);
  expect_slab_faces_enclose_volume(slab3);
  for (const auto& face : slab3.face_sets.at("top")) EXPECT_GT(area_vector(slab3, face).z(), 0.0);
  for (const auto& face : slab3.face_sets.at("bottom")) {
    EXPECT_LT(area_vector(slab3, face).z(), 0.0);
  }
  const Mesh<2> slab2 = make_substrate<2>(paper_substrate);
  const double volume2 = expect_slab_faces_enclose_volume(slab2);
  // The rectangle is meshed exactly.
  EXPECT_NEAR(volume2, 2 * paper_substrate.radius * paper_substrate.thickness, 1e-12 * volume2);
}

TEST(MeshSubstrate, TopAndBottomNodeSetsSitOnTheirPlanes) {
  const double thickness = paper_substrate.thickness;
  // z = H * (l / T) with l / T exactly 1 on the top: exact, not merely close.
  const Mesh<3> slab3 = make_substrate<3>(paper_substrate);
  for (int node : slab3.node_sets.at("top")) EXPECT_EQ(slab3.nodes[node].z(), thickness);
  for (int node : slab3.node_sets.at("bottom")) EXPECT_EQ(slab3.nodes[node].z(), 0.0);
  for (int node : slab3.node_sets.at("side")) {
    // One normalisation and one scaling: a few ulps of R.
    EXPECT_NEAR(slab3.nodes[node].head<2>().norm(), paper_substrate.radius,
                1e-14 * paper_substrate.radius);
  }
  const Mesh<2> slab2 = make_substrate<2>(paper_substrate);
  for (int node : slab2.node_sets.at("top")) EXPECT_EQ(slab2.nodes[node].y(), thickness);
  for (int node : slab2.node_sets.at("bottom")) EXPECT_EQ(slab2.nodes[node].y(), 0.0);
  for (int node : slab2.node_sets.at("side")) {
    EXPECT_EQ(std::abs(slab2.nodes[node].x()), paper_substrate.radius);
  }
}

TEST(MeshSubstrate, RejectsInvalidSpecs) {
  EXPECT_THROW(make_substrate<3>(SlabSpec{20e-6, 0.0, 18, 9, 3, 0.4, 1.0}), std::invalid_argument);
  EXPECT_THROW(make_substrate<3>(SlabSpec{-1.0, 4e-6, 18, 9, 3, 0.4, 1.0}), std::invalid_argument);
  EXPECT_THROW(make_substrate<3>(SlabSpec{20e-6, 4e-6, 18, 9, 0, 0.4, 1.0}), std::invalid_argument);
  EXPECT_THROW(make_substrate<3>(SlabSpec{20e-6, 4e-6, 18, 0, 3, 0.4, 1.0}), std::invalid_argument);
  EXPECT_THROW(make_substrate<2>(SlabSpec{20e-6, 4e-6, 18, 9, 3, 0.8, 1.0}), std::invalid_argument);
  EXPECT_THROW(make_substrate<3>(SlabSpec{20e-6, 4e-6, 18, 9, 3, 0.4, -2.0}),
               std::invalid_argument);
}

TEST(MeshQuality, UnitCubeIsExact) {
  const Mesh<3> cube = unit_cube();
  // Every quantity is built from 0/1 coordinates with exact arithmetic: equality, not nearness.
  EXPECT_EQ(element_volume(cube, 0), 1.0);
  EXPECT_EQ(characteristic_length(cube, 0), 1.0);
  EXPECT_EQ(scaled_jacobian(cube, 0), 1.0);
  const MeshQuality quality = mesh_quality(cube);
  EXPECT_EQ(quality.min_edge_length, 1.0);
  EXPECT_EQ(quality.max_edge_length, 1.0);
  EXPECT_EQ(quality.smallest_element, 0);
}

TEST(MeshQuality, BoxAndSquareLengths) {
  // A 2 x 3 x 5 box: V / largest face = 30 / 15 = 2, its shortest side.
  Mesh<3> box = unit_cube();
  for (Vec<3>& x : box.nodes) x = x.cwiseProduct(Vec<3>(2.0, 3.0, 5.0)) + Vec<3>(7.0, -1.0, 4.0);
  EXPECT_DOUBLE_EQ(element_volume(box, 0), 30.0);
  EXPECT_DOUBLE_EQ(characteristic_length(box, 0), 2.0);
  EXPECT_DOUBLE_EQ(scaled_jacobian(box, 0), 1.0);

  Mesh<2> square;
  square.nodes = {Vec<2>(0, 0), Vec<2>(1, 0), Vec<2>(1, 1), Vec<2>(0, 1)};
  square.elements.push_back({0, 1, 2, 3});
  EXPECT_EQ(element_volume(square, 0), 1.0);
  EXPECT_EQ(characteristic_length(square, 0), 1.0);
  EXPECT_EQ(scaled_jacobian(square, 0), 1.0);
}

TEST(MeshQuality, InvertedAndShearedElements) {
  Mesh<3> inverted = unit_cube();
  inverted.elements[0] = {4, 5, 6, 7, 0, 1, 2, 3};  // top and bottom swapped
  EXPECT_EQ(scaled_jacobian(inverted, 0), -1.0);
  EXPECT_EQ(element_volume(inverted, 0), -1.0);

  // Shearing the top face by s along x tilts four edges to (s, 0, 1)/sqrt(1 + s^2).
  Mesh<3> sheared = unit_cube();
  const double shear = 0.75;
  for (int c = 4; c < 8; ++c) sheared.nodes[c].x() += shear;
  EXPECT_NEAR(scaled_jacobian(sheared, 0), 1.0 / std::sqrt(1.0 + shear * shear), 1e-15);
  EXPECT_NEAR(element_volume(sheared, 0), 1.0, 1e-15);  // shear preserves volume
}

// The optimum core fractions recorded in generators.hpp must keep their advantage over 0.5.
// Measured: 0.276 um at 0.358 against 0.123 um at 0.5 for the cell; 0.691 um at 0.428
// against 0.518 um at 0.5 for the substrate.
TEST(MeshQuality, DefaultCoreFractionsEnlargeTheSmallestElement) {
  BallSpec cell_at_half = paper_cell;
  cell_at_half.core_fraction = 0.5;
  const double cell_best = mesh_quality(make_ball<3>(paper_cell, cell_center)).min_characteristic_length;
  const double cell_half =
      mesh_quality(make_ball<3>(cell_at_half, cell_center)).min_characteristic_length;
  EXPECT_GT(cell_best, 2.0 * cell_half);
  EXPECT_GT(cell_best, 0.27e-6);

  SlabSpec substrate_at_half = paper_substrate;
  substrate_at_half.core_fraction = 0.5;
  const double substrate_best =
      mesh_quality(make_substrate<3>(paper_substrate)).min_characteristic_length;
  const double substrate_half =
      mesh_quality(make_substrate<3>(substrate_at_half)).min_characteristic_length;
  EXPECT_GT(substrate_best, 1.3 * substrate_half);
  EXPECT_GT(substrate_best, 0.69e-6);
}

}  // namespace
}  // namespace cellspread
