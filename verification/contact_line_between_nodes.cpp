// Verification: the contact line located between the nodes (observe/contact_line.hpp). The
// paper's cell mesh (cube-sphere, n = 10, L = 5, radius R) over a flat substrate: every surface
// node's gap is its height above the plane, and the contact region is where the gap, linear
// along the faces, is below g_half. On the sphere that region is the cap of height d below the
// plane z = z_plane + g_half, whose projected area is pi (2 R d - d^2).
//   1. Accuracy and order: at d = 0.3 R the measured area against the cap's on n = 10 and
//      n = 20 (surface edges h ~ 0.16 R and 0.08 R): both errors come from the faceted surface
//      (each chord's sagitta h^2 / (8 R) lowers the surface; the crossings are joined by straight
//      segments), second order in h, so the observed order between the two meshes is 2.
//   2. Continuity: the mesh moved rigidly down through the plane in steps delta: the measured
//      area follows the cap without steps of an element. Halving delta halves the largest
//      change between consecutive positions (a jump of one element ring would not halve); the
//      node-ring measure of the paper (faces with gap below g_half at their centre as contact,
//      the MCL the nodes between contact and free faces) jumps by rings, its largest change
//      staying when delta halves.
//   3. Both again in (r, z): the meridian of the 2D disk revolved about the axis
//      (SurfaceGeometry::revolved), the area pi r^2 of the disc the crossing encloses.

#include "check.hpp"
#include "mesh/generators.hpp"
#include "observe/contact_line.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace {

using namespace cellspread;

constexpr double kRadius = 5e-6;      // m, the paper's cell
constexpr double kHalfGap = 0.4e-6;   // m, g_half (the paper's band: g_c + T / 2)

struct Measured {
  double interpolated;  // m^2
  double node_ring;     // m^2
};

/// The ball (or, revolved, the meridian of one) with its lowest point at height `bottom` above
/// the plane z = 0.
template <int dim>
Measured measure(const Mesh<dim>& ball, double bottom, SurfaceGeometry geometry = SurfaceGeometry::planar) {
  constexpr int up = dim - 1;
  const auto& faces = ball.face_sets.at("outer");
  std::vector<Vec<dim>> x = ball.nodes;
  for (Vec<dim>& p : x) p[up] += kRadius + bottom;
  std::vector<double> gap(x.size());
  for (std::size_t n = 0; n < x.size(); ++n) gap[n] = x[n][up];
  std::vector<double> weight(faces.size(), 0.0);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    double centre = 0.0;
    for (const int node : faces[f]) centre += x[node][up] / Mesh<dim>::nodes_per_face;
    weight[f] = centre <= kHalfGap ? 1.0 : 0.0;
  }
  const ContactLineMeasures<dim> m = measure_contact_line<dim>(x, faces, weight, 0.0, gap, kHalfGap, geometry);
  return {m.spreading_area_interpolated_m2, m.spreading_area_m2};
}

double cap_area(double depth) { return std::numbers::pi * (2.0 * kRadius * depth - depth * depth); }

/// The largest change of the measures between consecutive positions, bottom moving from
/// g_half - 0.1 R down to g_half - 0.5 R in steps of `delta`.
template <int dim>
std::pair<double, double> largest_steps(const Mesh<dim>& ball, double delta,
                                        SurfaceGeometry geometry = SurfaceGeometry::planar) {
  double interpolated = 0.0, node_ring = 0.0;
  Measured previous = measure<dim>(ball, kHalfGap - 0.1 * kRadius, geometry);
  for (double depth = 0.1 * kRadius + delta; depth <= 0.5 * kRadius + 1e-18; depth += delta) {
    const Measured now = measure<dim>(ball, kHalfGap - depth, geometry);
    interpolated = std::max(interpolated, std::fabs(now.interpolated - previous.interpolated));
    node_ring = std::max(node_ring, std::fabs(now.node_ring - previous.node_ring));
    previous = now;
  }
  return {interpolated, node_ring};
}

}  // namespace

int main() {
  verification::Checks checks("contact_line_between_nodes (cube-sphere over a plane, cap of depth d)");
  const Mesh<3> coarse = make_ball<3>(BallSpec{kRadius, 10, 5, 0.358, 1.0}, Vec<3>::Zero());
  const Mesh<3> fine = make_ball<3>(BallSpec{kRadius, 20, 10, 0.358, 1.0}, Vec<3>::Zero());

  const double depth = 0.3 * kRadius;
  const double exact = cap_area(depth);
  const double coarse_area = measure(coarse, kHalfGap - depth).interpolated;
  const double fine_area = measure(fine, kHalfGap - depth).interpolated;
  checks.relative("area at d = 0.3 R, n = 10 (m^2)", coarse_area, exact, 3e-2,
                  "second order in the surface edge h ~ 0.16 R: sagitta h^2/(8R) and inscribed segments, ~1 % each");
  checks.relative("area at d = 0.3 R, n = 20 (m^2)", fine_area, exact, 1e-2,
                  "the same errors at h ~ 0.08 R, a quarter of n = 10's");
  const double order = std::log2(std::fabs(coarse_area - exact) / std::fabs(fine_area - exact));
  checks.absolute("observed order in h between n = 10 and 20", order, 2.0, 0.35,
                  "one pair of meshes: an order read from two is good to a few tenths");

  const double delta = 0.01 * kRadius;
  const auto [interpolated, node_ring] = largest_steps(coarse, delta);
  const auto [interpolated_half, node_ring_half] = largest_steps(coarse, 0.5 * delta);
  // The cap's own largest change per step, pi (2 R - 2 d) delta at d = 0.1 R: the scale of both.
  const double cap_step = std::numbers::pi * (2.0 * kRadius - 0.2 * kRadius) * delta;
  checks.relative("interpolated: largest step at delta over the cap's", interpolated / cap_step, 1.0, 0.25,
                  "follows the cap's slope, within the faceting's few-percent error of dA/dd (x 1.25 margin)");
  checks.relative("interpolated: largest step at delta/2 over at delta", interpolated_half / interpolated, 0.5, 0.05,
                  "continuous in the motion: the steps halve with delta (a jump would not)");
  checks.at_least("node ring: largest step at delta/2 over at delta", node_ring_half / node_ring, 0.75,
                  "the paper's node-ring measure jumps by element rings: its largest step stays");

  // 3. The same in (r, z): the meridian of the 2D disk mesh (core n, shell n / 2) revolved, the
  //    area that of the disc the crossing encloses (the annuli the segments sweep). One crossing
  //    (not a ring of them, as on the cube-sphere) sits wherever the depth puts it inside its
  //    segment, and its error varies with that place: the error is taken over the depths
  //    0.2 R ... 0.4 R in steps of 0.001 R, its worst and its mean (measured worst 9.4e-3, 2.8e-3,
  //    6.5e-4, 1.7e-4 on n = 10, 20, 40, 80; the mean's order 1.85, 2.03, 2.00).
  const auto meridian = [](int n) { return meridional_half(make_ball<2>(BallSpec{kRadius, n, n / 2, 0.358, 1.0}, Vec<2>::Zero())); };
  const Mesh<2> coarse_meridian = meridian(10), fine_meridian = meridian(20);
  constexpr SurfaceGeometry revolved = SurfaceGeometry::revolved;
  const auto disc_errors = [&](const Mesh<2>& mesh) {
    double worst = 0.0, sum = 0.0;
    int count = 0;
    for (int step = 0; step <= 200; ++step) {
      const double d = (0.2 + 0.001 * step) * kRadius;
      const double error = std::fabs(measure<2>(mesh, kHalfGap - d, revolved).interpolated / cap_area(d) - 1.0);
      worst = std::max(worst, error);
      sum += error;
      ++count;
    }
    return std::pair{worst, sum / count};
  };
  const auto [coarse_worst, coarse_mean] = disc_errors(coarse_meridian);
  const auto [fine_worst, fine_mean] = disc_errors(fine_meridian);
  checks.absolute("revolved: worst relative area error over d = 0.2-0.4 R, n = 10", coarse_worst, 0.0, 3e-2,
                  "the meridian's chords (40 on the circle at n = 10) as the cube-sphere's: second order, ~1 %");
  checks.absolute("revolved: worst relative area error over d = 0.2-0.4 R, n = 20", fine_worst, 0.0, 1e-2,
                  "a quarter of n = 10's");
  const double revolved_order = std::log2(coarse_mean / fine_mean);
  checks.absolute("revolved: observed order of the mean error, n = 10 and 20", revolved_order, 2.0, 0.35,
                  "one pair of meshes: an order read from two is good to a few tenths");
  const auto [revolved_step, revolved_ring] = largest_steps<2>(coarse_meridian, delta, revolved);
  const auto [revolved_step_half, revolved_ring_half] = largest_steps<2>(coarse_meridian, 0.5 * delta, revolved);
  checks.relative("revolved: largest step at delta over the cap's", revolved_step / cap_step, 1.0, 0.25,
                  "follows the cap's slope within the chords' few-percent error of dA/dd (x 1.25 margin)");
  checks.relative("revolved: largest step at delta/2 over at delta", revolved_step_half / revolved_step, 0.5, 0.05,
                  "continuous in the motion: the steps halve with delta");
  checks.at_least("revolved: node ring: largest step at delta/2 over at delta", revolved_ring_half / revolved_ring,
                  0.75, "the node-ring measure jumps by rings in (r, z) too");
  return checks.exit_code();
}
