#include "mesh/box.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace cellspread {

template <int dim>
Mesh<dim> make_box(const Vec<dim>& lower, const Vec<dim>& upper, const std::array<int, dim>& cells) {
  for (int d = 0; d < dim; ++d) {
    if (cells[d] < 1) throw std::invalid_argument("make_box: need at least one cell per axis");
    if (!(upper[d] > lower[d])) throw std::invalid_argument("make_box: upper must exceed lower on every axis");
  }
  std::array<int, 3> n{1, 1, 1};  // nodes per axis
  for (int d = 0; d < dim; ++d) n[d] = cells[d] + 1;
  const auto node = [&](int i, int j, int k) { return i + n[0] * (j + n[1] * k); };

  Mesh<dim> mesh;
  const int nz = dim == 3 ? n[2] : 1;
  for (int k = 0; k < nz; ++k) {
    for (int j = 0; j < n[1]; ++j) {
      for (int i = 0; i < n[0]; ++i) {
        const int index[3] = {i, j, k};
        Vec<dim> x;
        for (int d = 0; d < dim; ++d) x[d] = lower[d] + (upper[d] - lower[d]) * index[d] / cells[d];
        mesh.nodes.push_back(x);
      }
    }
  }
  const int ez = dim == 3 ? cells[2] : 1;
  for (int k = 0; k < ez; ++k) {
    for (int j = 0; j < cells[1]; ++j) {
      for (int i = 0; i < cells[0]; ++i) {
        if constexpr (dim == 2) {
          mesh.elements.push_back({node(i, j, 0), node(i + 1, j, 0), node(i + 1, j + 1, 0), node(i, j + 1, 0)});
        } else {
          mesh.elements.push_back({node(i, j, k), node(i + 1, j, k), node(i + 1, j + 1, k), node(i, j + 1, k),
                                   node(i, j, k + 1), node(i + 1, j, k + 1), node(i + 1, j + 1, k + 1),
                                   node(i, j + 1, k + 1)});
        }
      }
    }
  }

  // Boundary faces: for side (axis, high), every face of the boundary layer, ordered so the
  // right-hand rule points out of the box.
  const char* axis_names[3] = {"x", "y", "z"};
  for (int axis = 0; axis < dim; ++axis) {
    for (const bool high : {false, true}) {
      const std::string name = std::string(axis_names[axis]) + (high ? "+" : "-");
      auto& faces = mesh.face_sets[name];
      auto& nodes = mesh.node_sets[name];
      const int fixed_index = high ? cells[axis] : 0;
      const int a = (axis + 1) % dim;  // the in-face axes, cyclic so (a, b, axis) is right-handed
      const int b = (axis + 2) % dim;
      if constexpr (dim == 2) {
        for (int s = 0; s < cells[a]; ++s) {
          int p0[3] = {0, 0, 0}, p1[3] = {0, 0, 0};
          p0[axis] = p1[axis] = fixed_index;
          p0[a] = s;
          p1[a] = s + 1;
          const int n0 = node(p0[0], p0[1], 0), n1 = node(p1[0], p1[1], 0);
          // Segment (n0, n1) runs along +a; its normal (t_y, -t_x) points along +x for a = y
          // and along -y for a = x. Reverse it where that is not the outward direction.
          const bool normal_along_plus_axis = axis == 0;
          faces.push_back(normal_along_plus_axis == high ? typename Mesh<dim>::Face{n0, n1}
                                                         : typename Mesh<dim>::Face{n1, n0});
        }
      } else {
        for (int t = 0; t < cells[b]; ++t) {
          for (int s = 0; s < cells[a]; ++s) {
            int p[4][3];
            const int offsets[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
            for (int c = 0; c < 4; ++c) {
              p[c][axis] = fixed_index;
              p[c][a] = s + offsets[c][0];
              p[c][b] = t + offsets[c][1];
            }
            typename Mesh<dim>::Face face{node(p[0][0], p[0][1], p[0][2]), node(p[1][0], p[1][1], p[1][2]),
                                          node(p[2][0], p[2][1], p[2][2]), node(p[3][0], p[3][1], p[3][2])};
            // (e_a x e_b) = e_axis: counter-clockwise in (a, b) points along +axis.
            if (!high) std::swap(face[1], face[3]);
            faces.push_back(face);
          }
        }
      }
      nodes = face_set_nodes<dim>(faces);
    }
  }
  return mesh;
}

template Mesh<2> make_box<2>(const Vec<2>&, const Vec<2>&, const std::array<int, 2>&);
template Mesh<3> make_box<3>(const Vec<3>&, const Vec<3>&, const std::array<int, 3>&);

}  // namespace cellspread
