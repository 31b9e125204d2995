#pragma once
// Unstructured Q1 meshes shared by every body: quad4 for dim = 2, hex8 for dim = 3.
//
// Node ordering follows VTK/XDMF so meshes go to ParaView unchanged:
//   quad4: counter-clockwise (0,0) (1,0) (1,1) (0,1) in the reference square;
//   hex8:  bottom face counter-clockwise seen from +z, then the top face above it.
// Boundary faces (segments in 2D, quads in 3D) are ordered so that the right-hand rule
// gives the outward normal of the body they bound: in 2D the outward normal of segment
// (a, b) is (t_y, -t_x) with t = x_b - x_a; in 3D it is (x1 - x0) x (x3 - x0) normalised.
// All coordinates are in metres.

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <map>
#include <string>
#include <vector>

namespace cellspread {

template <int dim>
using Vec = Eigen::Matrix<double, dim, 1>;

template <int dim>
struct Mesh {
  static_assert(dim == 2 || dim == 3, "Q1 meshes exist for dim = 2 (quad4) and dim = 3 (hex8)");
  static constexpr int nodes_per_element = 1 << dim;
  static constexpr int nodes_per_face = 1 << (dim - 1);
  using Element = std::array<int, nodes_per_element>;
  using Face = std::array<int, nodes_per_face>;

  std::vector<Vec<dim>> nodes;    ///< node positions, m
  std::vector<Element> elements;  ///< node indices per element, VTK order
  /// Named boundary face sets, outward-oriented: "outer" (cell), "top", "bottom", "side" (substrate).
  std::map<std::string, std::vector<Face>> face_sets;
  /// Named node sets, sorted and unique: the nodes of each face set, plus any others a scene needs.
  std::map<std::string, std::vector<int>> node_sets;

  int node_count() const { return static_cast<int>(nodes.size()); }
  int element_count() const { return static_cast<int>(elements.size()); }
};

/// The nodes of a face set, sorted and unique.
template <int dim>
std::vector<int> face_set_nodes(const std::vector<typename Mesh<dim>::Face>& faces) {
  std::vector<int> nodes;
  for (const auto& face : faces) nodes.insert(nodes.end(), face.begin(), face.end());
  std::sort(nodes.begin(), nodes.end());
  nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
  return nodes;
}

}  // namespace cellspread
