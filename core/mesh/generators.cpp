#include "mesh/generators.hpp"

#include "mesh/quality.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>

namespace cellspread {
namespace {

void require(bool condition, const std::string& generator, const std::string& message) {
  if (!condition) throw std::invalid_argument(generator + ": " + message);
}

std::string number(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

/// Blend parameters t_0 = 0 < t_1 < ... < t_L = 1 of L layers whose thicknesses grow
/// geometrically from the first to the last by the factor `grading`:
///   h_j = g^(j/(L-1)),  t_k = sum_{j<k} h_j / sum_{j<L} h_j.
std::vector<double> layer_fractions(int layer_count, double grading) {
  std::vector<double> thickness(static_cast<std::size_t>(layer_count), 1.0);
  if (layer_count > 1) {
    const double ratio = std::pow(grading, 1.0 / (layer_count - 1));
    for (int j = 1; j < layer_count; ++j) thickness[j] = thickness[j - 1] * ratio;
  }
  double total = 0.0;
  for (double h : thickness) total += h;
  std::vector<double> fractions(static_cast<std::size_t>(layer_count) + 1, 0.0);
  for (int k = 1; k <= layer_count; ++k) fractions[k] = fractions[k - 1] + thickness[k - 1] / total;
  fractions.back() = 1.0;  // the last layer must land on the sphere, not a rounding away
  return fractions;
}

/// The uniform (n+1)^dim grid of the inner square/cube, with its boundary facets.
template <int dim>
class CoreGrid {
 public:
  using Index = std::array<int, dim>;
  using Face = typename Mesh<dim>::Face;

  explicit CoreGrid(int cells) : cells_(cells) {
    int node_count = 1;
    for (int d = 0; d < dim; ++d) node_count *= cells + 1;
    boundary_id_.assign(static_cast<std::size_t>(node_count), -1);
    for (int node = 0; node < node_count; ++node) {
      const Index index = unpack(node);
      if (std::any_of(index.begin(), index.end(), [&](int i) { return i == 0 || i == cells; })) {
        boundary_id_[node] = boundary_count_++;
      }
    }
  }

  int cells() const { return cells_; }
  int node_count() const { return static_cast<int>(boundary_id_.size()); }
  /// (n+1)^dim - (n-1)^dim: 6 n^2 + 2 in 3D, 4 n in 2D.
  int boundary_node_count() const { return boundary_count_; }
  /// Position among the boundary nodes, or -1 for an interior node.
  int boundary_id(int node) const { return boundary_id_[node]; }

  int node(const Index& index) const {
    int id = 0;
    for (int d = dim - 1; d >= 0; --d) id = id * (cells_ + 1) + index[d];
    return id;
  }

  Index unpack(int node) const {
    Index index{};
    for (int d = 0; d < dim; ++d) {
      index[d] = node % (cells_ + 1);
      node /= cells_ + 1;
    }
    return index;
  }

  /// Core elements in VTK order, cell (i, j, k) at i + n (j + n k).
  std::vector<typename Mesh<dim>::Element> elements() const {
    std::vector<typename Mesh<dim>::Element> result;
    int cell_count = 1;
    for (int d = 0; d < dim; ++d) cell_count *= cells_;
    for (int cell = 0; cell < cell_count; ++cell) {
      Index origin{};
      int rest = cell;
      for (int d = 0; d < dim; ++d) {
        origin[d] = rest % cells_;
        rest /= cells_;
      }
      typename Mesh<dim>::Element element{};
      for (int corner = 0; corner < Mesh<dim>::nodes_per_element; ++corner) {
        const Index offset = reference_corner<dim>(corner);
        Index index{};
        for (int d = 0; d < dim; ++d) index[d] = origin[d] + offset[d];
        element[corner] = node(index);
      }
      result.push_back(element);
    }
    return result;
  }

  /// Boundary facets of the grid, oriented outward by the convention of mesh.hpp.
  /// 3D: on the side d = max (min) the tangent axes (u, v) = (d+1, d+2) (swapped) make
  ///   e_u x e_v = +e_d (-e_d), so the corner order (0,0) (1,0) (1,1) (0,1) in (u, v)
  ///   points outward.
  /// 2D: the outward normal of segment (a, b) is (t_y, -t_x), so it must run along +y on
  ///   x = max, -y on x = min, -x on y = max and +x on y = min.
  std::vector<Face> boundary_faces() const {
    std::vector<Face> faces;
    for (int d = 0; d < dim; ++d) {
      for (int on_max_side = 0; on_max_side < 2; ++on_max_side) {
        if constexpr (dim == 3) {
          int u = (d + 1) % 3;
          int v = (d + 2) % 3;
          if (!on_max_side) std::swap(u, v);
          for (int iv = 0; iv < cells_; ++iv) {
            for (int iu = 0; iu < cells_; ++iu) {
              Face face{};
              for (int corner = 0; corner < 4; ++corner) {
                const auto offset = reference_corner<2>(corner);
                Index index{};
                index[d] = on_max_side ? cells_ : 0;
                index[u] = iu + offset[0];
                index[v] = iv + offset[1];
                face[corner] = node(index);
              }
              faces.push_back(face);
            }
          }
        } else {
          const int u = 1 - d;
          const bool runs_forward = (on_max_side == 1) == (d == 0);
          for (int iu = 0; iu < cells_; ++iu) {
            Index start{};
            Index end{};
            start[d] = end[d] = on_max_side ? cells_ : 0;
            start[u] = runs_forward ? iu : iu + 1;
            end[u] = runs_forward ? iu + 1 : iu;
            faces.push_back(Face{node(start), node(end)});
          }
        }
      }
    }
    return faces;
  }

 private:
  int cells_;
  int boundary_count_ = 0;
  std::vector<int> boundary_id_;
};

void validate(const BallSpec& spec, int dim) {
  const std::string where = "make_ball";
  require(spec.radius > 0.0, where, "radius must be positive, got " + number(spec.radius));
  require(spec.core_cells >= 1, where,
          "core_cells must be at least 1, got " + std::to_string(spec.core_cells));
  require(spec.shell_layers >= 1, where,
          "shell_layers must be at least 1, got " + std::to_string(spec.shell_layers));
  require(spec.core_fraction > 0.0 && spec.core_fraction < 1.0 / std::sqrt(double(dim)), where,
          "core_fraction must lie in (0, 1/sqrt(" + std::to_string(dim) +
              ")) so the inner cube stays inside the sphere, got " + number(spec.core_fraction));
  require(spec.shell_grading > 0.0, where,
          "shell_grading must be positive, got " + number(spec.shell_grading));
}

void validate(const SlabSpec& spec) {
  const std::string where = "make_substrate";
  require(spec.radius > 0.0, where, "radius must be positive, got " + number(spec.radius));
  require(spec.thickness > 0.0, where,
          "thickness must be positive, got " + number(spec.thickness));
  require(spec.core_cells >= 1, where,
          "core_cells must be at least 1, got " + std::to_string(spec.core_cells));
  require(spec.ring_layers >= 1, where,
          "ring_layers must be at least 1, got " + std::to_string(spec.ring_layers));
  require(spec.layers >= 1, where, "layers must be at least 1, got " + std::to_string(spec.layers));
  require(spec.core_fraction > 0.0 && spec.core_fraction < 1.0 / std::sqrt(2.0), where,
          "core_fraction must lie in (0, 1/sqrt(2)) so the core square stays inside the "
          "circle, got " +
              number(spec.core_fraction));
  require(spec.ring_grading > 0.0, where,
          "ring_grading must be positive, got " + number(spec.ring_grading));
}

Mesh<2> make_rectangle_section(const SlabSpec& spec) {
  const int columns = spec.core_cells + 2 * spec.ring_layers;
  const int rows = spec.layers;
  auto node = [columns](int i, int j) { return i + (columns + 1) * j; };
  Mesh<2> mesh;
  for (int j = 0; j <= rows; ++j) {
    for (int i = 0; i <= columns; ++i) {
      // Written as fractions of the extent so the edges land exactly on -R, R, 0 and H.
      mesh.nodes.push_back(Vec<2>(spec.radius * (2.0 * i / columns - 1.0),
                                  spec.thickness * (static_cast<double>(j) / rows)));
    }
  }
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < columns; ++i) {
      mesh.elements.push_back({node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)});
    }
  }
  // Segments run so that (t_y, -t_x) points out of the rectangle.
  auto& bottom = mesh.face_sets["bottom"];
  auto& top = mesh.face_sets["top"];
  auto& side = mesh.face_sets["side"];
  for (int i = 0; i < columns; ++i) {
    bottom.push_back({node(i, 0), node(i + 1, 0)});
    top.push_back({node(i + 1, rows), node(i, rows)});
  }
  for (int j = 0; j < rows; ++j) {
    side.push_back({node(columns, j), node(columns, j + 1)});
    side.push_back({node(0, j + 1), node(0, j)});
  }
  return mesh;
}

Mesh<3> make_cylinder(const SlabSpec& spec) {
  const BallSpec disk_spec{spec.radius, spec.core_cells, spec.ring_layers, spec.core_fraction,
                           spec.ring_grading};
  const Mesh<2> disk = make_ball<2>(disk_spec, Vec<2>::Zero());
  const int per_layer = disk.node_count();
  auto node = [per_layer](int layer, int disk_node) { return layer * per_layer + disk_node; };

  Mesh<3> mesh;
  for (int layer = 0; layer <= spec.layers; ++layer) {
    // layer / T is exactly 1 on the top, so the top sits exactly at z = H.
    const double z = spec.thickness * (static_cast<double>(layer) / spec.layers);
    for (const Vec<2>& p : disk.nodes) mesh.nodes.push_back(Vec<3>(p.x(), p.y(), z));
  }
  // A quad counter-clockwise seen from +z is a valid hex8 bottom face: stack it on itself.
  for (int layer = 0; layer < spec.layers; ++layer) {
    for (const auto& quad : disk.elements) {
      Mesh<3>::Element hex{};
      for (int c = 0; c < 4; ++c) {
        hex[c] = node(layer, quad[c]);
        hex[c + 4] = node(layer + 1, quad[c]);
      }
      mesh.elements.push_back(hex);
    }
  }
  auto& bottom = mesh.face_sets["bottom"];
  auto& top = mesh.face_sets["top"];
  for (const auto& quad : disk.elements) {
    top.push_back({node(spec.layers, quad[0]), node(spec.layers, quad[1]),
                   node(spec.layers, quad[2]), node(spec.layers, quad[3])});
    // Reversed so (x1 - x0) x (x3 - x0) points along -z.
    bottom.push_back({node(0, quad[0]), node(0, quad[3]), node(0, quad[2]), node(0, quad[1])});
  }
  // An outward segment (a, b) of the circle has t x e_z = (t_y, -t_x, 0) outward, so the
  // quad (a, b, b', a') with primes one layer up is outward too.
  auto& side = mesh.face_sets["side"];
  for (int layer = 0; layer < spec.layers; ++layer) {
    for (const auto& segment : disk.face_sets.at("outer")) {
      side.push_back({node(layer, segment[0]), node(layer, segment[1]),
                      node(layer + 1, segment[1]), node(layer + 1, segment[0])});
    }
  }
  return mesh;
}

}  // namespace

template <int dim>
Mesh<dim> make_ball(const BallSpec& spec, const Vec<dim>& center) {
  validate(spec, dim);
  const int n = spec.core_cells;
  const int shell_layers = spec.shell_layers;
  const double half_width = spec.core_fraction * spec.radius;
  const CoreGrid<dim> grid(n);
  const int surface_count = grid.boundary_node_count();

  // Node id of the copy of core boundary node `core_node` on shell layer k (k = 0: itself).
  auto shell_node = [&](int core_node, int layer) {
    return layer == 0 ? core_node
                      : grid.node_count() + (layer - 1) * surface_count + grid.boundary_id(core_node);
  };

  Mesh<dim> mesh;
  mesh.nodes.resize(static_cast<std::size_t>(grid.node_count()) +
                    static_cast<std::size_t>(shell_layers) * surface_count);
  const std::vector<double> blend = layer_fractions(shell_layers, spec.shell_grading);
  for (int core_node = 0; core_node < grid.node_count(); ++core_node) {
    const auto index = grid.unpack(core_node);
    Vec<dim> q;
    for (int d = 0; d < dim; ++d) q[d] = half_width * (2.0 * index[d] / n - 1.0);
    mesh.nodes[core_node] = center + q;
    if (grid.boundary_id(core_node) < 0) continue;
    const Vec<dim> on_sphere = spec.radius * q.normalized();
    for (int layer = 1; layer <= shell_layers; ++layer) {
      const double t = blend[layer];
      mesh.nodes[shell_node(core_node, layer)] = center + (1.0 - t) * q + t * on_sphere;
    }
  }

  mesh.elements = grid.elements();
  auto& outer = mesh.face_sets["outer"];
  for (const auto& facet : grid.boundary_faces()) {
    auto lifted = [&](int layer) {
      typename Mesh<dim>::Face face{};
      for (std::size_t c = 0; c < face.size(); ++c) face[c] = shell_node(facet[c], layer);
      return face;
    };
    for (int layer = 0; layer < shell_layers; ++layer) {
      const auto inner = lifted(layer);
      const auto outer_face = lifted(layer + 1);
      if constexpr (dim == 3) {
        // The outward facet's normal points from the inner layer to the outer one, which is
        // what a hex8 bottom face needs.
        mesh.elements.push_back({inner[0], inner[1], inner[2], inner[3], outer_face[0],
                                 outer_face[1], outer_face[2], outer_face[3]});
      } else {
        // The outward segment (a, b) has the outside on its right; a counter-clockwise quad
        // needs it on the left of its first edge, hence (b, a, a', b').
        mesh.elements.push_back({inner[1], inner[0], outer_face[0], outer_face[1]});
      }
    }
    outer.push_back(lifted(shell_layers));
  }
  mesh.node_sets["outer"] = face_set_nodes<dim>(outer);
  return mesh;
}

template <int dim>
Mesh<dim> make_substrate(const SlabSpec& spec) {
  validate(spec);
  Mesh<dim> mesh;
  if constexpr (dim == 3) {
    mesh = make_cylinder(spec);
  } else {
    mesh = make_rectangle_section(spec);
  }
  for (const char* name : {"top", "bottom", "side"}) {
    mesh.node_sets[name] = face_set_nodes<dim>(mesh.face_sets.at(name));
  }
  return mesh;
}

Mesh<2> meridional_half(const Mesh<2>& full) {
  double extent = 0.0;
  for (const Vec<2>& x : full.nodes) extent = std::max(extent, std::fabs(x[0]));
  const double on_axis = 1e-12 * extent;
  Mesh<2> half;
  std::vector<int> renumbered(full.nodes.size(), -1);
  std::vector<char> used(full.nodes.size(), 0);
  std::vector<const Mesh<2>::Element*> kept;
  for (const Mesh<2>::Element& element : full.elements) {
    double lowest = std::numeric_limits<double>::infinity(), highest = -lowest;
    for (const int node : element) {
      lowest = std::min(lowest, full.nodes[node][0]);
      highest = std::max(highest, full.nodes[node][0]);
    }
    if (lowest < -on_axis && highest > on_axis) {
      throw std::invalid_argument("meridional_half: an element straddles the axis x = 0");
    }
    if (highest <= on_axis) continue;
    kept.push_back(&element);
    for (const int node : element) used[node] = 1;
  }
  for (std::size_t i = 0; i < full.nodes.size(); ++i) {
    if (!used[i]) continue;
    renumbered[i] = static_cast<int>(half.nodes.size());
    Vec<2> x = full.nodes[i];
    if (std::fabs(x[0]) <= on_axis) {
      x[0] = 0.0;
      half.node_sets["axis"].push_back(renumbered[i]);
    }
    half.nodes.push_back(x);
  }
  if (half.node_sets["axis"].empty()) throw std::invalid_argument("meridional_half: no node lies on the axis x = 0");
  for (const Mesh<2>::Element* element : kept) {
    Mesh<2>::Element copy{};
    for (int a = 0; a < Mesh<2>::nodes_per_element; ++a) copy[a] = renumbered[(*element)[a]];
    half.elements.push_back(copy);
  }
  for (const auto& [name, faces] : full.face_sets) {
    std::vector<Mesh<2>::Face>& kept_faces = half.face_sets[name];
    for (const Mesh<2>::Face& face : faces) {
      const int a = renumbered[face[0]], b = renumbered[face[1]];
      if (a < 0 || b < 0 || (half.nodes[a][0] == 0.0 && half.nodes[b][0] == 0.0)) continue;
      kept_faces.push_back({a, b});
    }
    half.node_sets[name] = face_set_nodes<2>(kept_faces);
  }
  return half;
}

template <int dim>
Mesh<dim> numbered_along(const Mesh<dim>& mesh, int axis) {
  if (axis < 0 || axis >= dim) {
    throw std::invalid_argument("numbered_along: axis " + std::to_string(axis) + " outside [0, " +
                                std::to_string(dim) + ")");
  }
  const std::size_t count = mesh.nodes.size();
  std::vector<int> old_of_new(count);
  std::iota(old_of_new.begin(), old_of_new.end(), 0);
  std::stable_sort(old_of_new.begin(), old_of_new.end(), [&](int a, int b) {
    return mesh.nodes[static_cast<std::size_t>(a)][axis] < mesh.nodes[static_cast<std::size_t>(b)][axis];
  });
  std::vector<int> new_of_old(count);
  for (std::size_t k = 0; k < count; ++k) new_of_old[static_cast<std::size_t>(old_of_new[k])] = static_cast<int>(k);
  Mesh<dim> renumbered;
  renumbered.nodes.reserve(count);
  for (int old : old_of_new) renumbered.nodes.push_back(mesh.nodes[static_cast<std::size_t>(old)]);
  const auto renumber = [&](auto corners) {
    for (int& node : corners) node = new_of_old[static_cast<std::size_t>(node)];
    return corners;
  };
  renumbered.elements.reserve(mesh.elements.size());
  for (const auto& element : mesh.elements) renumbered.elements.push_back(renumber(element));
  for (const auto& [name, faces] : mesh.face_sets) {
    auto& into = renumbered.face_sets[name];
    into.reserve(faces.size());
    for (const auto& face : faces) into.push_back(renumber(face));
  }
  for (const auto& [name, nodes] : mesh.node_sets) {
    std::vector<int> into = renumber(nodes);
    std::sort(into.begin(), into.end());
    renumbered.node_sets[name] = std::move(into);
  }
  return renumbered;
}

template Mesh<2> make_ball<2>(const BallSpec&, const Vec<2>&);
template Mesh<3> make_ball<3>(const BallSpec&, const Vec<3>&);
template Mesh<2> make_substrate<2>(const SlabSpec&);
template Mesh<3> make_substrate<3>(const SlabSpec&);
template Mesh<2> numbered_along<2>(const Mesh<2>&, int);
template Mesh<3> numbered_along<3>(const Mesh<3>&, int);

}  // namespace cellspread
