#pragma once
// Surfaces of revolution in the meridional plane (r, z): a boundary segment from a to b revolved
// about r = 0 is a frustum, and what the tensions of an axisymmetric scene need of it (Eq. 24,
// 32-42: energies gamma A and their forces -gamma dA/dx) is its area and that area's gradient.
// Exact for the straight segment (the Q1 boundary is straight between its nodes):
//   A = pi (r_a + r_b) l,   l = |b - a|,
//   dA/da = pi (l e_r - (r_a + r_b) t),   dA/db = pi (l e_r + (r_a + r_b) t),   t = (b - a) / l.
// A segment on the axis (r_a = r_b = 0) has no area. The volume a closed meridional polygon
// sweeps when revolved (Pappus, exact for straight edges) is
//   V = 2 pi sum_edges (r_a + r_b) (r_a z_b - r_b z_a) / 6,
// positive for a counter-clockwise polygon in (r, z).

#include "mesh/mesh.hpp"

#include <cmath>
#include <numbers>

namespace cellspread {

/// The area (m^2) of the frustum swept by the segment a -> b (points (r, z), r >= 0).
inline double revolved_segment_area(const Vec<2>& a, const Vec<2>& b) {
  return std::numbers::pi * (a[0] + b[0]) * (b - a).norm();
}

/// The gradients of revolved_segment_area with respect to a and b (m).
struct RevolvedSegmentGradient {
  Vec<2> at_a;
  Vec<2> at_b;
};

inline RevolvedSegmentGradient revolved_segment_area_gradient(const Vec<2>& a, const Vec<2>& b) {
  const Vec<2> chord = b - a;
  const double length = chord.norm();
  const Vec<2> radial(1.0, 0.0);
  if (!(length > 0.0)) return {std::numbers::pi * length * radial, std::numbers::pi * length * radial};
  const Vec<2> tangent = chord / length;
  const double radii = a[0] + b[0];
  return {std::numbers::pi * (length * radial - radii * tangent), std::numbers::pi * (length * radial + radii * tangent)};
}

/// The signed contribution of edge a -> b to the volume its closed meridional polygon sweeps
/// about the axis (m^3): 2 pi times the edge's share of the area moment int r dA (Pappus),
/// (a_r + b_r) (a_r b_z - b_r a_z) / 6. Summed over a counter-clockwise polygon: its volume.
inline double revolved_edge_volume(const Vec<2>& a, const Vec<2>& b) {
  return 2.0 * std::numbers::pi * (a[0] + b[0]) * (a[0] * b[1] - b[0] * a[1]) / 6.0;
}

}  // namespace cellspread
