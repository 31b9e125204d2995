#pragma once
// Measures of a spreading cell at one instant (Sec. 3.1, Fig. 8-9): the moving contact line,
// the contact radius and spreading area from it (as the paper does) and from the contact
// faces, the contact angle from a circle (2D) or sphere (3D) fitted to the free surface, and
// the cell's extent. The vertical axis is the last coordinate. The contact plane is the mean
// height of the contact faces' nodes off the MCL (the cell's flattened bottom).
//
// Faces of the cell's outer surface are "in contact" when their contact weight (the mean of
// the tension term's smooth gap weight w over the face, 1 in contact, 0 free) is at least 1/2.
// The MCL is the set of points (2D) or edges (3D) shared by a contact face and a free face:
// the paper's definition, on the node rings, so the radius moves in jumps of an element.
//
// Between the nodes: given each surface node's gap g to the substrate, the contact line is the
// curve where g crosses the gap g_half at which the contact weight is 1/2, found by linear
// interpolation of g along the faces: on each segment (2D) or on each of a quad's two triangles
// (0,1,2) and (0,2,3) (3D), the part with g <= g_half is cut off exactly for a linear g, and its
// projected (horizontal) size summed, signed by the outward normal: + facing down, - facing up.
// That is the area (3D) or width (2D) enclosed by the crossings, each point below counted once,
// continuous as the cell moves; the radius is sqrt(A / pi) (3D) or the half width. The sign
// matters where the surface folds back below g_half: the model's contact band bends the free
// surface through vertical at a gap of about sigma0 and back inward before the line (the exact
// sessile profile of the paper's calibrated parameters reaches r = 7.903 um at g = 0.99 sigma0
// and crosses g_half = 1.55 sigma0 at 7.624 um), and unsigned sizes counted that fold twice
// (A/A0 2.67 instead of 2.33 on the twin there).
//
// Axisymmetric (SurfaceGeometry::revolved, the meridional half (r, z) of a body of revolution):
// the MCL is one node ring, its radius the node's r, the spreading area pi r^2; the projected
// sizes are the areas of the annuli the segments sweep, pi |r_b^2 - r_a^2|, so the area between
// the nodes is that of the disc the crossing encloses and its radius sqrt(A / pi) as in 3D.

#include "fem/face.hpp"
#include "mesh/mesh.hpp"

#include <vector>

namespace cellspread {

template <int dim>
struct ContactLineMeasures {
  int contact_faces = 0;
  std::vector<int> mcl_nodes;          ///< nodes on the moving contact line, sorted
  double contact_radius_m = 0.0;       ///< mean horizontal distance of the MCL nodes from their centroid
  double spreading_area_m2 = 0.0;      ///< pi r^2 (3D); 2 r, the contact width per metre of depth (2D)
  double contact_face_area_m2 = 0.0;   ///< projected area of the contact faces, signed as below (m in 2D)
  double contact_angle_deg = 0.0;      ///< fitted free surface against the contact plane; NaN if no contact or fit
  /// The angle where the free surface meets the contact line, deg (NaN: no contact): the MCL
  /// nodes and the two rings of free-surface nodes above them (by faces), as (rho, z) with rho
  /// the horizontal distance from the MCL's centroid, fitted by a quadratic in the coordinate
  /// that varies more, its slope at the MCL's height (or radius) the surface's direction there.
  double contact_angle_local_deg = 0.0;
  /// Between the nodes (above): sqrt(A / pi) (3D) or half the width (2D); NaN without node gaps.
  double contact_radius_interpolated_m = 0.0;
  /// The projected area (3D) or width (2D) where the interpolated gap is below g_half; NaN without node gaps.
  double spreading_area_interpolated_m2 = 0.0;
  Vec<dim> extent_m = Vec<dim>::Zero();  ///< bounding-box size of the cell per axis
};

/// `faces` are the cell's outer faces (outward), `contact_weight` one value per face.
/// `fit_exclusion_m` is the band above the contact plane left out of the angle's fit: there the
/// adhesion's range bends the free surface away from the circle of Young-Laplace (the run loop
/// passes 2 sigma0; at most half the cap's height is ever left out). `node_gap` (m, one per node
/// of x, +inf where no substrate lies below; empty: no interpolated measures) and `half_weight_gap`
/// (g_half, m) give the contact line between the nodes.
template <int dim>
ContactLineMeasures<dim> measure_contact_line(const std::vector<Vec<dim>>& x,
                                              const std::vector<typename Mesh<dim>::Face>& faces,
                                              const std::vector<double>& contact_weight,
                                              double fit_exclusion_m,
                                              const std::vector<double>& node_gap = {},
                                              double half_weight_gap = 0.0,
                                              SurfaceGeometry geometry = SurfaceGeometry::planar);

/// The projected (horizontal) size of the part of `faces` where the gap, linear along each
/// segment (2D) or on each of a quad's triangles (0,1,2), (0,2,3) (3D), is at most `threshold`:
/// an area in 3D (m^2), a width in 2D (m), the area of the swept annuli when revolved (m^2);
/// signed by the faces' outward normals (+ facing down), so folds below the threshold count once.
/// Gaps are per node of x; an infinite gap is free.
template <int dim>
double projected_size_below_gap(const std::vector<Vec<dim>>& x, const std::vector<typename Mesh<dim>::Face>& faces,
                                const std::vector<double>& node_gap, double threshold,
                                SurfaceGeometry geometry = SurfaceGeometry::planar);

/// Least-squares circle (2D) or sphere (3D) through points (algebraic fit: linear in the
/// centre c and in r^2 - |c|^2). Returns false when fewer than dim + 1 points or degenerate.
template <int dim>
bool fit_sphere(const std::vector<Vec<dim>>& points, Vec<dim>& center, double& radius);

/// The same for a meridian in (r, z): the circle of a sphere centred on the axis, (0, center_z)
/// (the contact angle's fit in an axisymmetric scene). False with fewer than 2 points or degenerate.
bool fit_axis_circle(const std::vector<Vec<2>>& points, double& center_z, double& radius);

}  // namespace cellspread
