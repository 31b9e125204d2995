#include "mesh/quality.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cellspread {
namespace {

template <int dim>
Vec<dim> corner_position(const Mesh<dim>& mesh, int e, int corner) {
  return mesh.nodes[mesh.elements[e][corner]];
}

/// The four corners of hex face (axis d fixed at side `on_max_side`), ordered so that
/// (x1 - x0) x (x3 - x0) points out of the element: e_u x e_v = +-e_d as in the generators.
std::array<int, 4> hex_face_corners(int d, bool on_max_side) {
  int u = (d + 1) % 3;
  int v = (d + 2) % 3;
  if (!on_max_side) std::swap(u, v);
  std::array<int, 4> corners{};
  for (int c = 0; c < 4; ++c) {
    const auto in_face = reference_corner<2>(c);
    std::array<int, 3> offset{};
    offset[d] = on_max_side ? 1 : 0;
    offset[u] = in_face[0];
    offset[v] = in_face[1];
    corners[c] = vtk_corner<3>(offset);
  }
  return corners;
}

/// Lengths of the element's 4 (quad4) or 12 (hex8) edges, m.
template <int dim>
std::array<double, dim * (1 << (dim - 1))> edge_lengths(const Mesh<dim>& mesh, int e) {
  std::array<double, dim * (1 << (dim - 1))> lengths{};
  std::size_t count = 0;
  for (int c = 0; c < Mesh<dim>::nodes_per_element; ++c) {
    const auto offset = reference_corner<dim>(c);
    for (int d = 0; d < dim; ++d) {
      if (offset[d] != 0) continue;  // each edge once, from its lower end
      auto other = offset;
      other[d] = 1;
      lengths[count++] =
          (corner_position(mesh, e, vtk_corner<dim>(other)) - corner_position(mesh, e, c)).norm();
    }
  }
  return lengths;
}

}  // namespace

template <int dim>
double element_volume(const Mesh<dim>& mesh, int e) {
  // Measured relative to corner 0 so far-from-origin elements lose no digits.
  const Vec<dim> origin = corner_position(mesh, e, 0);
  if constexpr (dim == 2) {
    double twice_area = 0.0;
    for (int c = 0; c < 4; ++c) {
      const Vec<2> p = corner_position(mesh, e, c) - origin;
      const Vec<2> q = corner_position(mesh, e, (c + 1) % 4) - origin;
      twice_area += p.x() * q.y() - q.x() * p.y();
    }
    return 0.5 * twice_area;
  } else {
    double thrice_volume = 0.0;
    for (int d = 0; d < 3; ++d) {
      for (bool on_max_side : {false, true}) {
        const auto corners = hex_face_corners(d, on_max_side);
        std::array<Vec<3>, 4> p;
        for (int c = 0; c < 4; ++c) p[c] = corner_position(mesh, e, corners[c]) - origin;
        const Vec<3> centre = 0.25 * (p[0] + p[1] + p[2] + p[3]);
        const Vec<3> area_vector = 0.5 * (p[2] - p[0]).cross(p[3] - p[1]);
        thrice_volume += centre.dot(area_vector);
      }
    }
    return thrice_volume / 3.0;
  }
}

template <int dim>
double characteristic_length(const Mesh<dim>& mesh, int e) {
  const double volume = element_volume(mesh, e);
  if constexpr (dim == 2) {
    const auto lengths = edge_lengths(mesh, e);
    return volume / *std::max_element(lengths.begin(), lengths.end());
  } else {
    double largest_face = 0.0;
    for (int d = 0; d < 3; ++d) {
      for (bool on_max_side : {false, true}) {
        const auto corners = hex_face_corners(d, on_max_side);
        std::array<Vec<3>, 4> p;
        for (int c = 0; c < 4; ++c) p[c] = corner_position(mesh, e, corners[c]);
        largest_face = std::max(largest_face, bilinear_face_area(p));
      }
    }
    return volume / largest_face;
  }
}

template <int dim>
double scaled_jacobian(const Mesh<dim>& mesh, int e) {
  double worst = std::numeric_limits<double>::infinity();
  for (int c = 0; c < Mesh<dim>::nodes_per_element; ++c) {
    const auto offset = reference_corner<dim>(c);
    const Vec<dim> here = corner_position(mesh, e, c);
    Eigen::Matrix<double, dim, dim> edges;
    for (int d = 0; d < dim; ++d) {
      auto other = offset;
      other[d] = 1 - offset[d];
      // An edge leaving the corner towards -xi_d is flipped so the triple is right-handed.
      const double direction = offset[d] == 0 ? 1.0 : -1.0;
      edges.col(d) = direction * (corner_position(mesh, e, vtk_corner<dim>(other)) - here);
    }
    const double length_product = edges.colwise().norm().prod();
    // A collapsed edge has no direction; the corner is degenerate and scores 0.
    const double corner_score = length_product == 0.0 ? 0.0 : edges.determinant() / length_product;
    worst = std::min(worst, corner_score);
  }
  return worst;
}

template <int dim>
MeshQuality mesh_quality(const Mesh<dim>& mesh) {
  if (mesh.elements.empty()) throw std::invalid_argument("mesh_quality: the mesh has no elements");
  constexpr double infinity = std::numeric_limits<double>::infinity();
  MeshQuality quality{infinity, -infinity, infinity, -infinity, infinity, -1, 0.0};
  for (int e = 0; e < mesh.element_count(); ++e) {
    const double jacobian = scaled_jacobian(mesh, e);
    quality.min_scaled_jacobian = std::min(quality.min_scaled_jacobian, jacobian);
    quality.max_scaled_jacobian = std::max(quality.max_scaled_jacobian, jacobian);
    for (double length : edge_lengths(mesh, e)) {
      quality.min_edge_length = std::min(quality.min_edge_length, length);
      quality.max_edge_length = std::max(quality.max_edge_length, length);
    }
    const double length = characteristic_length(mesh, e);
    if (length < quality.min_characteristic_length) {
      quality.min_characteristic_length = length;
      quality.smallest_element = e;
    }
    quality.total_volume += element_volume(mesh, e);
  }
  return quality;
}

template double element_volume<2>(const Mesh<2>&, int);
template double element_volume<3>(const Mesh<3>&, int);
template double characteristic_length<2>(const Mesh<2>&, int);
template double characteristic_length<3>(const Mesh<3>&, int);
template double scaled_jacobian<2>(const Mesh<2>&, int);
template double scaled_jacobian<3>(const Mesh<3>&, int);
template MeshQuality mesh_quality<2>(const Mesh<2>&);
template MeshQuality mesh_quality<3>(const Mesh<3>&);

}  // namespace cellspread
