#include "observe/contact_line.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <tuple>

namespace cellspread {

template <int dim>
bool fit_sphere(const std::vector<Vec<dim>>& points, Vec<dim>& center, double& radius) {
  if (static_cast<int>(points.size()) < dim + 1) return false;
  // |x|^2 = 2 c . x + (r^2 - |c|^2): linear least squares in (c, k), centred for conditioning.
  Vec<dim> mean = Vec<dim>::Zero();
  for (const Vec<dim>& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::MatrixXd a(points.size(), dim + 1);
  Eigen::VectorXd b(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Vec<dim> p = points[i] - mean;
    for (int d = 0; d < dim; ++d) a(i, d) = 2.0 * p[d];
    a(i, dim) = 1.0;
    b[i] = p.squaredNorm();
  }
  const Eigen::VectorXd solution = a.colPivHouseholderQr().solve(b);
  if (!solution.allFinite()) return false;
  Vec<dim> c;
  for (int d = 0; d < dim; ++d) c[d] = solution[d];
  const double r2 = solution[dim] + c.squaredNorm();
  if (!(r2 > 0.0)) return false;
  center = c + mean;
  radius = std::sqrt(r2);
  return true;
}

bool fit_axis_circle(const std::vector<Vec<2>>& points, double& center_z, double& radius) {
  if (points.size() < 2) return false;
  // r^2 + z^2 = 2 z c_z + (R^2 - c_z^2): linear least squares in (c_z, k), z centred.
  double mean_z = 0.0;
  for (const Vec<2>& p : points) mean_z += p[1];
  mean_z /= static_cast<double>(points.size());
  Eigen::MatrixXd a(points.size(), 2);
  Eigen::VectorXd b(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double z = points[i][1] - mean_z;
    a(i, 0) = 2.0 * z;
    a(i, 1) = 1.0;
    b[i] = points[i][0] * points[i][0] + z * z;
  }
  const Eigen::VectorXd solution = a.colPivHouseholderQr().solve(b);
  if (!solution.allFinite()) return false;
  const double r2 = solution[1] + solution[0] * solution[0];
  if (!(r2 > 0.0)) return false;
  center_z = solution[0] + mean_z;
  radius = std::sqrt(r2);
  return true;
}

namespace {

/// The horizontal area of triangle (a, b, c), signed: minus the z component of (b - a) x (c - a)
/// over 2, positive where the triangle, oriented outward, faces down (the cell's bottom) and
/// negative where it faces up (the top of a fold or of the band's overhang), so that a surface
/// patch's sum is the area its boundary encloses, each point below counted once.
double projected_triangle_area(const Vec<3>& a, const Vec<3>& b, const Vec<3>& c) {
  return -0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

/// The horizontal area of the part of triangle (p0, p1, p2) where the gap, linear on it with
/// values g0, g1, g2 at its corners, is at most `threshold`: the triangle clipped by the
/// iso-line (a polygon of at most four corners, the triangle's orientation kept), its signed
/// area (projected_triangle_area) by a fan from its first corner.
double projected_area_below(const std::array<Vec<3>, 3>& p, const std::array<double, 3>& g, double threshold) {
  std::array<Vec<3>, 4> kept;
  int count = 0;
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    const bool inside_i = g[i] <= threshold, inside_j = g[j] <= threshold;
    if (inside_i) kept[count++] = p[i];
    if (inside_i != inside_j && std::isfinite(g[i]) && std::isfinite(g[j])) {
      const double t = (threshold - g[i]) / (g[j] - g[i]);
      kept[count++] = p[i] + t * (p[j] - p[i]);
    } else if (inside_i != inside_j) {
      // One end free at infinity (no substrate below it): the crossing sits at the finite end.
      kept[count++] = inside_i ? p[i] : p[j];
    }
  }
  double area = 0.0;
  for (int k = 1; k + 1 < count; ++k) area += projected_triangle_area(kept[0], kept[k], kept[k + 1]);
  return area;
}

/// The local contact angle (ContactLineMeasures::contact_angle_local_deg), deg; NaN when fewer
/// than four points or a degenerate fit.
template <int dim>
double local_contact_angle(const std::vector<Vec<dim>>& x, const std::vector<typename Mesh<dim>::Face>& faces,
                           const std::vector<double>& contact_weight, const std::vector<int>& mcl_nodes,
                           const Vec<dim>& centroid, double line_height, double line_radius, int rings) {
  constexpr int up = dim - 1;
  // Rings of free-surface nodes: the free faces' nodes that share a free face with the ring below.
  std::vector<char> chosen(x.size(), 0);
  for (const int n : mcl_nodes) chosen[n] = 1;
  for (int ring = 0; ring < rings; ++ring) {
    std::vector<char> next = chosen;
    for (std::size_t f = 0; f < faces.size(); ++f) {
      if (contact_weight[f] >= 0.5) continue;
      bool touches = false;
      for (const int node : faces[f]) touches = touches || chosen[node];
      if (!touches) continue;
      for (const int node : faces[f]) next[node] = 1;
    }
    chosen.swap(next);
  }
  std::vector<double> rho, z;
  for (std::size_t n = 0; n < x.size(); ++n) {
    if (!chosen[n]) continue;
    Vec<dim> horizontal = x[n] - centroid;
    horizontal[up] = 0.0;
    rho.push_back(horizontal.norm() - line_radius);
    z.push_back(x[n][up] - line_height);
  }
  if (rho.size() < 4) return std::numeric_limits<double>::quiet_NaN();
  double spread_rho = 0.0, spread_z = 0.0, side = 0.0;
  for (std::size_t i = 0; i < rho.size(); ++i) {
    spread_rho = std::max(spread_rho, std::fabs(rho[i]));
    spread_z = std::max(spread_z, std::fabs(z[i]));
    side += rho[i];
  }
  // u = c0 + c1 v + c2 v^2 by least squares, v the coordinate that varies more; its slope at the line.
  const bool rho_of_z = spread_z >= spread_rho;
  const std::vector<double>& v = rho_of_z ? z : rho;
  const std::vector<double>& u = rho_of_z ? rho : z;
  Eigen::MatrixXd a(v.size(), 3);
  Eigen::VectorXd b(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    a(i, 0) = 1.0;
    a(i, 1) = v[i];
    a(i, 2) = v[i] * v[i];
    b[i] = u[i];
  }
  const Eigen::VectorXd c = a.colPivHouseholderQr().solve(b);
  if (!c.allFinite()) return std::numeric_limits<double>::quiet_NaN();
  // The direction (d rho, d z) in which the free surface leaves the line, upward or away from
  // the contact region; the angle is measured from the substrate plane on the contact side.
  double d_rho = 0.0, d_z = 0.0;
  if (rho_of_z) {
    d_rho = c[1];
    d_z = 1.0;
  } else {
    d_rho = side >= 0.0 ? 1.0 : -1.0;
    d_z = c[1] * d_rho;
  }
  return std::atan2(d_z, -d_rho) * 180.0 / std::numbers::pi;
}

}  // namespace

template <int dim>
double projected_size_below_gap(const std::vector<Vec<dim>>& x, const std::vector<typename Mesh<dim>::Face>& faces,
                                const std::vector<double>& node_gap, double threshold, SurfaceGeometry geometry) {
  double size = 0.0;
  for (const auto& face : faces) {
    if constexpr (dim == 2) {
      const double ga = node_gap[face[0]], gb = node_gap[face[1]];
      // Signed by the outward normal (t_y, -t_x): + where the segment faces down, - where it
      // faces up (an overhang's upper side), so the sum is the width the crossings enclose.
      const double run = x[face[1]][0] - x[face[0]][0];
      const bool a_in = ga <= threshold, b_in = gb <= threshold;
      double inside = 0.0;  // the fraction of the segment, from its end in contact
      if (a_in && b_in) {
        inside = 1.0;
      } else if (a_in != b_in && std::isfinite(ga) && std::isfinite(gb)) {
        inside = (threshold - (a_in ? ga : gb)) / std::fabs(gb - ga);
      }
      if (inside == 0.0) continue;
      if (geometry == SurfaceGeometry::planar) {
        size += run * inside;
      } else {
        // The annulus from the end in contact to the crossing, signed as the segment runs:
        // pi (r_cross^2 - r_a^2) from a, pi (r_b^2 - r_cross^2) to b.
        const double r_a = x[face[0]][0], r_b = x[face[1]][0];
        const double r_cross = a_in ? r_a + inside * (r_b - r_a) : r_b + inside * (r_a - r_b);
        size += std::numbers::pi * (a_in ? r_cross * r_cross - r_a * r_a : r_b * r_b - r_cross * r_cross);
      }
    } else {
      for (const auto& [i, j, k] : {std::array<int, 3>{0, 1, 2}, std::array<int, 3>{0, 2, 3}}) {
        size += projected_area_below({x[face[i]], x[face[j]], x[face[k]]},
                                     {node_gap[face[i]], node_gap[face[j]], node_gap[face[k]]}, threshold);
      }
    }
  }
  return size;
}

template <int dim>
ContactLineMeasures<dim> measure_contact_line(const std::vector<Vec<dim>>& x,
                                              const std::vector<typename Mesh<dim>::Face>& faces,
                                              const std::vector<double>& contact_weight,
                                              double fit_exclusion_m,
                                              const std::vector<double>& node_gap,
                                              double half_weight_gap, SurfaceGeometry geometry) {
  constexpr int up = dim - 1;
  check_surface_geometry<dim>(geometry);
  const bool revolved = geometry == SurfaceGeometry::revolved;
  const bool area_is_disc = dim == 3 || revolved;  // an area, not a plane-strain width
  ContactLineMeasures<dim> m;
  m.contact_angle_deg = std::numeric_limits<double>::quiet_NaN();
  m.contact_angle_local_deg = std::numeric_limits<double>::quiet_NaN();
  if (node_gap.size() == x.size()) {
    m.spreading_area_interpolated_m2 = projected_size_below_gap<dim>(x, faces, node_gap, half_weight_gap, geometry);
    m.contact_radius_interpolated_m = area_is_disc ? std::sqrt(m.spreading_area_interpolated_m2 / std::numbers::pi)
                                                   : 0.5 * m.spreading_area_interpolated_m2;
  } else {
    m.spreading_area_interpolated_m2 = std::numeric_limits<double>::quiet_NaN();
    m.contact_radius_interpolated_m = std::numeric_limits<double>::quiet_NaN();
  }

  Vec<dim> lower = x.front(), upper = x.front();
  for (const Vec<dim>& p : x) {
    lower = lower.cwiseMin(p);
    upper = upper.cwiseMax(p);
  }
  m.extent_m = upper - lower;

  // Edges (3D) or nodes (2D) with the number of contact and free faces that share them.
  std::map<std::pair<int, int>, std::pair<int, int>> edge_sides;
  std::vector<char> node_in_contact(x.size(), 0), node_on_free(x.size(), 0);
  std::vector<char> node_off_full_contact(x.size(), 0);  // on a face with weight below 1
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const bool contact = contact_weight[f] >= 0.5;
    const auto& face = faces[f];
    if (contact_weight[f] < 1.0) {
      for (const int node : face) node_off_full_contact[node] = 1;
    }
    if (contact) {
      ++m.contact_faces;
      // Projected (horizontal) area of the face: the flux of the vertical through it.
      if constexpr (dim == 2) {
        const double ra = x[face[0]][0], rb = x[face[1]][0];
        // Signed as the projected sizes above: a contact face that faces up subtracts.
        m.contact_face_area_m2 += revolved ? std::numbers::pi * (rb * rb - ra * ra) : rb - ra;
      } else {
        const Vec<3> area = 0.5 * (x[face[2]] - x[face[0]]).cross(x[face[3]] - x[face[1]]);
        m.contact_face_area_m2 -= area[2];
      }
    }
    for (const int node : face) (contact ? node_in_contact : node_on_free)[node] = 1;
    if constexpr (dim == 3) {
      for (int k = 0; k < 4; ++k) {
        const int a = face[k], b = face[(k + 1) % 4];
        auto& sides = edge_sides[{std::min(a, b), std::max(a, b)}];
        (contact ? sides.first : sides.second) += 1;
      }
    }
  }
  if constexpr (dim == 2) {
    for (std::size_t n = 0; n < x.size(); ++n) {
      if (node_in_contact[n] && node_on_free[n]) m.mcl_nodes.push_back(static_cast<int>(n));
    }
  } else {
    for (const auto& [edge, sides] : edge_sides) {
      if (sides.first > 0 && sides.second > 0) {
        m.mcl_nodes.push_back(edge.first);
        m.mcl_nodes.push_back(edge.second);
      }
    }
    std::sort(m.mcl_nodes.begin(), m.mcl_nodes.end());
    m.mcl_nodes.erase(std::unique(m.mcl_nodes.begin(), m.mcl_nodes.end()), m.mcl_nodes.end());
  }
  if (m.mcl_nodes.empty()) return m;

  // Contact radius: mean horizontal distance of the MCL nodes from their centroid.
  Vec<dim> centroid = Vec<dim>::Zero();
  double contact_height = 0.0;
  for (const int n : m.mcl_nodes) {
    centroid += x[n];
    contact_height += x[n][up];
  }
  centroid /= static_cast<double>(m.mcl_nodes.size());
  contact_height /= static_cast<double>(m.mcl_nodes.size());
  if (revolved) centroid[0] = 0.0;  // the ring's centre is on the axis: the radius is the node's r
  for (const int n : m.mcl_nodes) {
    Vec<dim> horizontal = x[n] - centroid;
    horizontal[up] = 0.0;
    m.contact_radius_m += horizontal.norm();
  }
  m.contact_radius_m /= static_cast<double>(m.mcl_nodes.size());
  // Two rings above the line; three in a meridional half, whose single line node would leave
  // the quadratic three points (a plane-strain section has a line node on either side).
  m.contact_angle_local_deg = local_contact_angle<dim>(x, faces, contact_weight, m.mcl_nodes, centroid, contact_height,
                                                       m.contact_radius_m, revolved ? 3 : 2);
  m.spreading_area_m2 = area_is_disc ? std::numbers::pi * m.contact_radius_m * m.contact_radius_m
                                     : 2.0 * m.contact_radius_m;

  // Contact angle: fit the free surface above the adhesion's band (fit_exclusion_m above the
  // contact plane, at most half the cap's height), then the angle between the fitted sphere and
  // the contact plane: cos theta = (z_plane - z_c) / R. On the 2D droplet of 120 deg (sigma0 =
  // 1 um, stiff substrate) the free surface is a circle to 1.4e-9 m above 1.5 sigma0 but bent by
  // 1e-7 m within 0.5 sigma0; leaving out the lowest tenth of the height instead (0.84 um there)
  // read 117.8 deg where 2 sigma0 reads 120.15 deg. The plane is the height of the contact
  // line's foot (below): the fully-in-contact nodes (weight 1, gap below contact_gap) next to
  // the transition band; without them, every fully-in-contact node; else the contact faces'
  // nodes off the MCL. On the paper's soft substrate the 75 deg droplet read 77.1 deg against
  // the mean of the whole bottom, 76.3 deg against the foot. Not the MCL itself: the MCL sits
  // where the contact weight crosses 1/2, inside the transition band about a sigma0 higher,
  // where the cap's slope is already flatter (on the 2D droplet of 60 deg: 60.8 deg at the
  // bottom plane, 54.5 deg at the MCL's height), and the contact faces reach into that band too
  // (their nodes' mean sat 0.2 um above the bottom on the 120 deg droplet: 2.4 deg too low).
  const auto mean_height = [&](auto&& selected) {
    double sum = 0.0;
    int count = 0;
    for (std::size_t n = 0; n < x.size(); ++n) {
      if (selected(n)) {
        sum += x[n][up];
        ++count;
      }
    }
    return std::pair{sum, count};
  };
  // The foot of the contact line: the fully-in-contact nodes of the full-contact faces next to
  // the transition band. On a rigid wall they lie on the flat bottom; on a soft substrate the
  // bottom bends (the Laplace pressure presses a dimple, the contact line pulls a ridge) and the
  // foot is the height the free surface leaves from.
  std::vector<char> node_at_foot(x.size(), 0);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    if (contact_weight[f] < 1.0) continue;
    bool next_to_band = false;
    for (const int node : faces[f]) next_to_band = next_to_band || node_off_full_contact[node];
    if (!next_to_band) continue;
    for (const int node : faces[f]) {
      if (!node_off_full_contact[node]) node_at_foot[node] = 1;
    }
  }
  auto [plane_sum, plane_nodes] = mean_height([&](std::size_t n) { return node_at_foot[n] != 0; });
  if (plane_nodes == 0) {
    std::tie(plane_sum, plane_nodes) = mean_height([&](std::size_t n) { return node_in_contact[n] && !node_off_full_contact[n]; });
  }
  if (plane_nodes == 0) {
    std::tie(plane_sum, plane_nodes) = mean_height([&](std::size_t n) { return node_in_contact[n] && !node_on_free[n]; });
  }
  const double plane_height = plane_nodes > 0 ? plane_sum / plane_nodes : contact_height;
  const double cut = plane_height + std::min(std::max(fit_exclusion_m, 0.0), 0.5 * (upper[up] - plane_height));
  std::vector<Vec<dim>> free_points;
  for (std::size_t n = 0; n < x.size(); ++n) {
    // In (r, z) the pole on the axis is left out: its discrete curvature differs from the
    // surface's (it stands out by O(h^2)), and the circle's centre is held on the axis.
    if (revolved && x[n][0] == 0.0) continue;
    if (node_on_free[n] && !node_in_contact[n] && x[n][up] > cut) free_points.push_back(x[n]);
  }
  Vec<dim> center = Vec<dim>::Zero();
  double radius = 0.0;
  bool fitted = false;
  if constexpr (dim == 2) {
    if (revolved) fitted = fit_axis_circle(free_points, center[1], radius);
  }
  if (!revolved) fitted = fit_sphere<dim>(free_points, center, radius);
  if (fitted) {
    const double cosine = std::clamp((plane_height - center[up]) / radius, -1.0, 1.0);
    m.contact_angle_deg = std::acos(cosine) * 180.0 / std::numbers::pi;
  }
  return m;
}

template bool fit_sphere<2>(const std::vector<Vec<2>>&, Vec<2>&, double&);
template bool fit_sphere<3>(const std::vector<Vec<3>>&, Vec<3>&, double&);
template ContactLineMeasures<2> measure_contact_line<2>(const std::vector<Vec<2>>&, const std::vector<Mesh<2>::Face>&,
                                                        const std::vector<double>&, double, const std::vector<double>&,
                                                        double, SurfaceGeometry);
template ContactLineMeasures<3> measure_contact_line<3>(const std::vector<Vec<3>>&, const std::vector<Mesh<3>::Face>&,
                                                        const std::vector<double>&, double, const std::vector<double>&,
                                                        double, SurfaceGeometry);
template double projected_size_below_gap<2>(const std::vector<Vec<2>>&, const std::vector<Mesh<2>::Face>&,
                                            const std::vector<double>&, double, SurfaceGeometry);
template double projected_size_below_gap<3>(const std::vector<Vec<3>>&, const std::vector<Mesh<3>::Face>&,
                                            const std::vector<double>&, double, SurfaceGeometry);

}  // namespace cellspread
