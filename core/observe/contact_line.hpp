#pragma once
// Measures of a spreading cell at one instant (Sec. 3.1, Fig. 8-9): the moving contact line,
// the contact radius and spreading area from it (as the paper does) and from the contact
// faces, the contact angle from a circle (2D) or sphere (3D) fitted to the free surface, and
// the cell's extent. The vertical axis is the last coordinate. The contact plane is the mean
// height of the contact faces' nodes off the MCL (the cell's flattened bottom).
//
// Faces of the cell's outer surface are "in contact" when their contact weight (the mean of
// the tension term's smooth gap weight w over the face, 1 in contact, 0 free) is at least 1/2.
// The MCL is the set of points (2D) or edges (3D) shared by a contact face and a free face.

#include "mesh/mesh.hpp"

#include <vector>

namespace cellspread {

template <int dim>
struct ContactLineMeasures {
  int contact_faces = 0;
  std::vector<int> mcl_nodes;          ///< nodes on the moving contact line, sorted
  double contact_radius_m = 0.0;       ///< mean horizontal distance of the MCL nodes from their centroid
  double spreading_area_m2 = 0.0;      ///< pi r^2 (3D); 2 r, the contact width per metre of depth (2D)
  double contact_face_area_m2 = 0.0;   ///< projected area of the contact faces (m in 2D)
  double contact_angle_deg = 0.0;      ///< fitted free surface against the contact plane; NaN if no contact or fit
  Vec<dim> extent_m = Vec<dim>::Zero();  ///< bounding-box size of the cell per axis
};

/// `faces` are the cell's outer faces (outward), `contact_weight` one value per face.
/// `fit_exclusion_m` is the band above the contact plane left out of the angle's fit: there the
/// adhesion's range bends the free surface away from the circle of Young-Laplace (the run loop
/// passes 2 sigma0; at most half the cap's height is ever left out).
template <int dim>
ContactLineMeasures<dim> measure_contact_line(const std::vector<Vec<dim>>& x,
                                              const std::vector<typename Mesh<dim>::Face>& faces,
                                              const std::vector<double>& contact_weight,
                                              double fit_exclusion_m);

/// Least-squares circle (2D) or sphere (3D) through points (algebraic fit: linear in the
/// centre c and in r^2 - |c|^2). Returns false when fewer than dim + 1 points or degenerate.
template <int dim>
bool fit_sphere(const std::vector<Vec<dim>>& points, Vec<dim>& center, double& radius);

}  // namespace cellspread
