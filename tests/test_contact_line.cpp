// Contact-line measures on shapes whose answer is known: a circle or sphere cut by a plane.

#include "mesh/generators.hpp"
#include "observe/contact_line.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace {

using namespace cellspread;

template <int dim>
void check_cut_ball(double cut_height) {
  const BallSpec spec{1.0, 8, 4, 0.358, 1.0};
  const Mesh<dim> ball = make_ball<dim>(spec, Vec<dim>::Zero());
  const auto& faces = ball.face_sets.at("outer");
  std::vector<double> weight(faces.size(), 0.0);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    bool below = true;
    for (const int node : faces[f]) below = below && ball.nodes[node][dim - 1] < cut_height;
    weight[f] = below ? 1.0 : 0.0;
  }
  const auto m = measure_contact_line<dim>(ball.nodes, faces, weight, 0.0);
  ASSERT_FALSE(m.mcl_nodes.empty());
  double radius = 0.0;
  for (const int n : m.mcl_nodes) {
    Vec<dim> horizontal = ball.nodes[n];
    horizontal[dim - 1] = 0.0;
    radius += horizontal.norm();
  }
  radius /= m.mcl_nodes.size();
  // The contact plane: the contact line's foot, the nodes off the MCL of the contact faces
  // that touch the MCL (with weights 0 or 1 the transition band is the MCL itself).
  std::vector<char> on_free(ball.nodes.size(), 0), at_foot(ball.nodes.size(), 0);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    if (weight[f] < 0.5) {
      for (const int node : faces[f]) on_free[node] = 1;
    }
  }
  for (std::size_t f = 0; f < faces.size(); ++f) {
    if (weight[f] < 0.5) continue;
    bool touches_line = false;
    for (const int node : faces[f]) touches_line = touches_line || on_free[node];
    if (!touches_line) continue;
    for (const int node : faces[f]) {
      if (!on_free[node]) at_foot[node] = 1;
    }
  }
  double height = 0.0;
  int count = 0;
  for (std::size_t n = 0; n < ball.nodes.size(); ++n) {
    if (at_foot[n]) {
      height += ball.nodes[n][dim - 1];
      ++count;
    }
  }
  height /= count;
  // Outer nodes lie on the unit sphere to round-off, so the fit recovers it: the angle follows
  // from cos theta = (z_plane - z_c) / R with z_c = 0, R = 1.
  const double expected = std::acos(height) * 180.0 / std::numbers::pi;
  EXPECT_NEAR(m.contact_angle_deg, expected, 1e-6);
  // The local angle: the sphere's own at the MCL's height (its nodes on the unit sphere), from a
  // quadratic through the line and two node rings above it, 11.25 deg of arc apart on this mesh
  // (32 nodes round the circle): the slope of a quadratic at the end of its three points is off
  // by third order in their spacing, 0.7-1.2 deg here; 1.5 deg.
  double line = 0.0;
  for (const int n : m.mcl_nodes) line += ball.nodes[n][dim - 1];
  line /= static_cast<double>(m.mcl_nodes.size());
  EXPECT_NEAR(m.contact_angle_local_deg, std::acos(line) * 180.0 / std::numbers::pi, 1.5) << "cut at " << cut_height;
  EXPECT_NEAR(m.contact_radius_m, radius, 1e-12);
  EXPECT_NEAR(m.extent_m[0], 2.0, 1e-12);
  if constexpr (dim == 3) {
    EXPECT_NEAR(m.spreading_area_m2, std::numbers::pi * radius * radius, 1e-12);
  }
}

TEST(ObserveContactLine, CutCircleGivesItsAngle) {
  check_cut_ball<2>(-0.5);  // about 120 deg
  check_cut_ball<2>(0.3);   // about 73 deg
}

TEST(ObserveContactLine, CutSphereGivesItsAngle) {
  check_cut_ball<3>(-0.5);
  check_cut_ball<3>(0.2);
}

TEST(ObserveContactLine, FitSphereRecoversCentreAndRadius) {
  std::vector<Vec<3>> points;
  for (int i = 0; i < 50; ++i) {
    const double t = 0.3 * i, p = 0.17 * i;
    points.push_back(Vec<3>(1, 2, 3) + 2.5 * Vec<3>(std::cos(t) * std::sin(p), std::sin(t) * std::sin(p), std::cos(p)));
  }
  Vec<3> center;
  double radius = 0;
  ASSERT_TRUE(fit_sphere<3>(points, center, radius));
  EXPECT_NEAR(radius, 2.5, 1e-12);  // exact points: round-off only
  EXPECT_NEAR((center - Vec<3>(1, 2, 3)).norm(), 0.0, 1e-12);
}

TEST(ObserveContactLine, NoContactGivesNoLine) {
  const Mesh<2> ball = make_ball<2>(BallSpec{1.0, 4, 2, 0.358, 1.0}, Vec<2>::Zero());
  const auto& faces = ball.face_sets.at("outer");
  const auto m = measure_contact_line<2>(ball.nodes, faces, std::vector<double>(faces.size(), 0.0), 0.0);
  EXPECT_TRUE(m.mcl_nodes.empty());
  EXPECT_TRUE(std::isnan(m.contact_angle_deg));
  EXPECT_EQ(m.spreading_area_m2, 0.0);
}

}  // namespace

namespace {

using namespace cellspread;

/// A meridian (or a plane-strain bottom) running outward along the substrate at gap 0 to x = 2,
/// out to (2.5, 0.5), back in to (2.3, 1.0) and on to (2.0, 2.0): the contact band's fold, where
/// the surface turns through vertical below the threshold gap 1.2 and comes back inward. The
/// crossing at g = 1.2 is 1/5 of the way along the last segment, at x = 2.24.
std::vector<Vec<2>> folded_bottom() {
  return {Vec<2>(0.0, 0.0), Vec<2>(1.0, 0.0), Vec<2>(2.0, 0.0), Vec<2>(2.5, 0.5), Vec<2>(2.3, 1.0), Vec<2>(2.0, 2.0)};
}

}  // namespace

TEST(ObserveContactLine, FoldBelowTheThresholdCountsOnce) {
  // Segments run with the outward normal (t_y, -t_x): down along the bottom, up on the fold's
  // return; the projected sizes are signed by it, so the fold's way out and back cancel and the
  // size is the one the crossing encloses (unsigned: 2.76 and pi 7.40).
  const std::vector<Vec<2>> x = folded_bottom();
  std::vector<Mesh<2>::Face> faces;
  for (int i = 0; i + 1 < static_cast<int>(x.size()); ++i) faces.push_back({i, i + 1});
  std::vector<double> gap;
  for (const Vec<2>& p : x) gap.push_back(p[1]);
  // Exact for linear gaps along straight segments: round-off.
  EXPECT_NEAR(projected_size_below_gap<2>(x, faces, gap, 1.2), 2.24, 1e-14);
  EXPECT_NEAR(projected_size_below_gap<2>(x, faces, gap, 1.2, SurfaceGeometry::revolved),
              std::numbers::pi * 2.24 * 2.24, 1e-13);
  // Below the fold's outermost point (g = 0.4 on the way out, at x = 2.4) nothing folds back.
  EXPECT_NEAR(projected_size_below_gap<2>(x, faces, gap, 0.4), 2.4, 1e-14);
  // 3D: a downward unit square at gap 0 and the fold's upward-facing top, a quarter of it over
  // the square, both below the threshold: the area below is 1 - 0.25 + 0.25 of the fold's
  // underside (facing down, beside it) = 1.
  const std::vector<Vec<3>> y = {Vec<3>(0, 0, 0), Vec<3>(0, 1, 0), Vec<3>(1, 1, 0), Vec<3>(1, 0, 0),     // down
                                 Vec<3>(0.5, 0.5, 0.2), Vec<3>(1, 0.5, 0.2), Vec<3>(1, 1, 0.2), Vec<3>(0.5, 1, 0.2),  // up
                                 Vec<3>(0.5, 0.5, 0.1), Vec<3>(0.5, 1, 0.1), Vec<3>(1, 1, 0.1), Vec<3>(1, 0.5, 0.1)};  // down
  const std::vector<Mesh<3>::Face> quads = {{0, 1, 2, 3}, {4, 5, 6, 7}, {8, 9, 10, 11}};
  const std::vector<double> heights = {0, 0, 0, 0, 0.2, 0.2, 0.2, 0.2, 0.1, 0.1, 0.1, 0.1};
  EXPECT_NEAR(projected_size_below_gap<3>(y, quads, heights, 0.5), 1.0, 1e-15);
  // The upward quad alone is a negative area.
  EXPECT_NEAR(projected_size_below_gap<3>(y, {quads[1]}, heights, 0.5), -0.25, 1e-15);
}
