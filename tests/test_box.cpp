// make_box: counts, sides, outward faces (divergence theorem), positive elements.

#include "mesh/box.hpp"
#include "mesh/quality.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace {

using cellspread::Mesh;
using cellspread::Vec;

template <int dim>
double volume_from_faces(const Mesh<dim>& mesh) {
  // V = (1/dim) sum over boundary faces of x_c . n A (exact for planar faces).
  double volume = 0.0;
  for (const auto& [name, faces] : mesh.face_sets) {
    for (const auto& face : faces) {
      if constexpr (dim == 2) {
        const Vec<2> a = mesh.nodes[face[0]], b = mesh.nodes[face[1]];
        const Vec<2> t = b - a;
        volume += 0.5 * (0.5 * (a + b)).dot(Vec<2>(t[1], -t[0]));
      } else {
        const Vec<3> x0 = mesh.nodes[face[0]], x1 = mesh.nodes[face[1]], x2 = mesh.nodes[face[2]],
                     x3 = mesh.nodes[face[3]];
        const Vec<3> area = 0.5 * (x2 - x0).cross(x3 - x1);
        volume += (0.25 * (x0 + x1 + x2 + x3)).dot(area) / 3.0;
      }
    }
  }
  return volume;
}

TEST(MeshBox, CountsAndOrientation2D) {
  const auto mesh = cellspread::make_box<2>(Vec<2>(0, 0), Vec<2>(3, 1), {6, 2});
  EXPECT_EQ(mesh.element_count(), 12);
  EXPECT_EQ(mesh.node_count(), 21);
  EXPECT_EQ(mesh.face_sets.at("x+").size(), 2u);
  EXPECT_EQ(mesh.face_sets.at("y-").size(), 6u);
  // Exact arithmetic on a rectangle: only round-off separates the two volumes.
  EXPECT_NEAR(volume_from_faces(mesh), 3.0, 1e-12);
  EXPECT_NEAR(cellspread::mesh_quality(mesh).total_volume, 3.0, 1e-12);
  EXPECT_NEAR(cellspread::mesh_quality(mesh).min_scaled_jacobian, 1.0, 1e-12);
}

TEST(MeshBox, CountsAndOrientation3D) {
  const auto mesh = cellspread::make_box<3>(Vec<3>(0, 0, 0), Vec<3>(2, 1, 0.5), {4, 2, 1});
  EXPECT_EQ(mesh.element_count(), 8);
  EXPECT_EQ(mesh.node_count(), 5 * 3 * 2);
  EXPECT_EQ(mesh.node_sets.at("z+").size(), 15u);
  EXPECT_NEAR(volume_from_faces(mesh), 1.0, 1e-12);
  EXPECT_NEAR(cellspread::mesh_quality(mesh).min_scaled_jacobian, 1.0, 1e-12);
}

}  // namespace
