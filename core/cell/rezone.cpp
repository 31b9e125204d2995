#include "cell/rezone.hpp"

#include "mesh/quality.hpp"

#include <Eigen/Geometry>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cellspread {

namespace {

constexpr int kParallelElements = 512;

/// The 2^dim corners joined to VTK corner a by an element edge: those whose reference offset
/// differs from a's along exactly one axis.
template <int dim>
bool is_edge(int a, int b) {
  const auto pa = reference_corner<dim>(a);
  const auto pb = reference_corner<dim>(b);
  int differences = 0;
  for (int d = 0; d < dim; ++d) differences += pa[d] != pb[d] ? 1 : 0;
  return differences == 1;
}

}  // namespace

SmoothingTarget smoothing_target_from_name(const std::string& name) {
  if (name == "neighbour_mean") return SmoothingTarget::NeighbourMean;
  if (name == "reference_shape") return SmoothingTarget::ReferenceShape;
  if (name == "reference_shape_repair") return SmoothingTarget::ReferenceShapeRepair;
  throw std::invalid_argument("CellMeshSmoother: unknown smoothing target \"" + name +
                              "\" (expected neighbour_mean, reference_shape or reference_shape_repair)");
}

template <int dim>
CellMeshSmoother<dim>::CellMeshSmoother(const Mesh<dim>& mesh, const std::vector<std::uint8_t>& fixed, double weight,
                                        SmoothingTarget target)
    : weight_(weight), target_(target), work_(mesh) {
  if (!(weight >= 0.0 && weight <= 1.0)) throw std::invalid_argument("CellMeshSmoother: weight must be in [0, 1]");
  const int node_count = mesh.node_count();
  if (fixed.size() != static_cast<std::size_t>(node_count)) {
    throw std::invalid_argument("CellMeshSmoother: one fixed mask per node expected");
  }
  std::vector<std::uint8_t> moves(node_count, 1);
  const auto outer = mesh.node_sets.find("outer");
  if (outer == mesh.node_sets.end()) throw std::invalid_argument("CellMeshSmoother: the mesh has no \"outer\" node set");
  for (const int node : outer->second) moves.at(node) = 0;
  for (int n = 0; n < node_count; ++n) {
    if (fixed[n] != 0) moves[n] = 0;
  }
  // Edge neighbours of every node, sorted and unique (the fixed summation order).
  std::vector<std::vector<int>> adjacent(node_count);
  for (const auto& element : mesh.elements) {
    for (int a = 0; a < Mesh<dim>::nodes_per_element; ++a) {
      if (element[a] < 0 || element[a] >= node_count) throw std::invalid_argument("CellMeshSmoother: node index out of range");
      for (int b = 0; b < Mesh<dim>::nodes_per_element; ++b) {
        if (is_edge<dim>(a, b)) adjacent[element[a]].push_back(element[b]);
      }
    }
  }
  neighbour_offsets_.push_back(0);
  for (int n = 0; n < node_count; ++n) {
    if (!moves[n]) continue;
    auto& list = adjacent[n];
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    if (list.empty()) continue;
    interior_.push_back(n);
    neighbours_.insert(neighbours_.end(), list.begin(), list.end());
    neighbour_offsets_.push_back(static_cast<int>(neighbours_.size()));
  }
  if (target_ != SmoothingTarget::NeighbourMean) {
    using Matrix = Eigen::Matrix<double, dim, dim>;
    coefficients_.resize(neighbours_.size());
    for (int i = 0; i < interior_node_count(); ++i) {
      const Vec<dim>& X = mesh.nodes[interior_[i]];
      const int first = neighbour_offsets_[i];
      const int end = neighbour_offsets_[i + 1];
      const double mean_weight = 1.0 / static_cast<double>(end - first);
      Vec<dim> sum = Vec<dim>::Zero();
      Matrix gram = Matrix::Zero();
      for (int k = first; k < end; ++k) {
        const Vec<dim> dX = mesh.nodes[neighbours_[k]] - X;
        sum += dX;
        gram += dX * dX.transpose();
      }
      // G_i^-1 (X_i - mean_j X_j). Neighbours that do not span dim dimensions (G_i singular
      // relative to their spacing) give no F_i: that node falls back to the neighbour mean.
      const double scale = gram.trace() / dim;
      const bool spans = gram.determinant() > 1e-10 * std::pow(scale, dim);
      const Vec<dim> direction = spans ? Vec<dim>(gram.inverse() * (-mean_weight * sum)) : Vec<dim>::Zero();
      for (int k = first; k < end; ++k) {
        coefficients_[k] = mean_weight + (mesh.nodes[neighbours_[k]] - X).dot(direction);
      }
    }
  }
  {
    std::vector<std::vector<int>> elements_of(node_count);
    for (int e = 0; e < mesh.element_count(); ++e) {
      for (const int node : mesh.elements[e]) elements_of[node].push_back(e);
    }
    node_element_offsets_.assign(1, 0);
    for (const int node : interior_) {
      node_elements_.insert(node_elements_.end(), elements_of[node].begin(), elements_of[node].end());
      node_element_offsets_.push_back(static_cast<int>(node_elements_.size()));
    }
    // Elements sharing a node with each element (itself included), sorted and unique.
    element_neighbour_offsets_.assign(1, 0);
    std::vector<int> list;
    for (int e = 0; e < mesh.element_count(); ++e) {
      list.clear();
      for (const int node : mesh.elements[e]) list.insert(list.end(), elements_of[node].begin(), elements_of[node].end());
      std::sort(list.begin(), list.end());
      list.erase(std::unique(list.begin(), list.end()), list.end());
      element_neighbours_.insert(element_neighbours_.end(), list.begin(), list.end());
      element_neighbour_offsets_.push_back(static_cast<int>(element_neighbours_.size()));
    }
  }
  fixed_.assign(node_count, 0);
  for (int n = 0; n < node_count; ++n) fixed_[n] = fixed[n] != 0 ? 1 : 0;
  previous_.assign(node_count, Vec<dim>::Zero());
  quality_before_.assign(mesh.element_count(), 0.0);
  guard_floor_.assign(mesh.element_count(), 0.0);
  bad_.assign(mesh.element_count(), 0);
  held_.assign(node_count, 0);
}

template <int dim>
void CellMeshSmoother<dim>::slide_contact_patch(std::vector<typename Mesh<dim>::Face> faces) {
  const int node_count = static_cast<int>(previous_.size());
  std::vector<std::vector<int>> neighbours(node_count);
  std::vector<std::vector<int>> node_faces(node_count);
  constexpr int corners = Mesh<dim>::nodes_per_face;
  for (std::size_t f = 0; f < faces.size(); ++f) {
    for (int a = 0; a < corners; ++a) {
      const int node = faces[f][a];
      if (node < 0 || node >= node_count) throw std::invalid_argument("CellMeshSmoother: face node out of range");
      node_faces[node].push_back(static_cast<int>(f));
      // Face edges: consecutive corners (a segment in 2D, a quad's perimeter in 3D).
      if (dim == 2) {
        neighbours[node].push_back(faces[f][1 - a]);
      } else {
        neighbours[node].push_back(faces[f][(a + 1) % corners]);
        neighbours[node].push_back(faces[f][(a + corners - 1) % corners]);
      }
    }
  }
  faces_ = std::move(faces);
  surface_.clear();
  surface_neighbours_.clear();
  surface_faces_.clear();
  surface_neighbour_offsets_.assign(1, 0);
  surface_face_offsets_.assign(1, 0);
  for (int n = 0; n < node_count; ++n) {
    if (node_faces[n].empty() || fixed_[n]) continue;
    auto& list = neighbours[n];
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    surface_.push_back(n);
    surface_neighbours_.insert(surface_neighbours_.end(), list.begin(), list.end());
    surface_neighbour_offsets_.push_back(static_cast<int>(surface_neighbours_.size()));
    surface_faces_.insert(surface_faces_.end(), node_faces[n].begin(), node_faces[n].end());
    surface_face_offsets_.push_back(static_cast<int>(surface_faces_.size()));
  }
  slides_.assign(surface_.size(), 0);
}

template <int dim>
int CellMeshSmoother<dim>::smooth(std::span<Vec<dim>> x, std::span<const double> face_contact_weights) {
  if (x.size() != previous_.size()) throw std::invalid_argument("CellMeshSmoother::smooth: one position per node expected");
  const bool sliding = !faces_.empty() && !face_contact_weights.empty();
  if (sliding && face_contact_weights.size() != faces_.size()) {
    throw std::invalid_argument("CellMeshSmoother::smooth: one contact weight per patch face expected");
  }
  const int surface_count = static_cast<int>(surface_.size());
  for (int i = 0; i < surface_count; ++i) {
    bool in_contact = sliding;
    for (int k = surface_face_offsets_[i]; in_contact && k < surface_face_offsets_[i + 1]; ++k) {
      in_contact = face_contact_weights[surface_faces_[k]] >= kSlidingContactWeight;
    }
    slides_[i] = in_contact ? 1 : 0;
  }
  const int element_count = work_.element_count();
  const int interior_count = interior_node_count();
  std::copy(x.begin(), x.end(), previous_.begin());
  std::copy(x.begin(), x.end(), work_.nodes.begin());
#pragma omp parallel for schedule(static) if (element_count > kParallelElements)
  for (int e = 0; e < element_count; ++e) quality_before_[e] = scaled_jacobian(work_, e);
  // The guard's floor per element: min(kFloor, the worst element sharing a node with it).
#pragma omp parallel for schedule(static) if (element_count > kParallelElements)
  for (int e = 0; e < element_count; ++e) {
    double floor = kFloor;
    for (int k = element_neighbour_offsets_[e]; k < element_neighbour_offsets_[e + 1]; ++k) {
      floor = std::min(floor, quality_before_[element_neighbours_[k]]);
    }
    guard_floor_[e] = floor;
  }
  std::fill(held_.begin(), held_.end(), std::uint8_t{0});
  // Each pass holds back at least one more node or ends; with every node held the candidate
  // is the old mesh, which passes the guard, so the loop ends.
  for (;;) {
#pragma omp parallel for schedule(static) if (interior_count > kParallelElements)
    for (int i = 0; i < interior_count; ++i) {
      const int node = interior_[i];
      if (held_[node]) {
        work_.nodes[node] = previous_[node];
        continue;
      }
      Vec<dim> target;  // x*_i - x_i
      bool keep_shape = target_ == SmoothingTarget::ReferenceShape;
      if (target_ == SmoothingTarget::ReferenceShapeRepair) {
        keep_shape = true;
        for (int k = node_element_offsets_[i]; keep_shape && k < node_element_offsets_[i + 1]; ++k) {
          keep_shape = quality_before_[node_elements_[k]] >= kRepairBelow;
        }
      }
      if (keep_shape) {
        target = Vec<dim>::Zero();
        for (int k = neighbour_offsets_[i]; k < neighbour_offsets_[i + 1]; ++k) {
          target += coefficients_[k] * (previous_[neighbours_[k]] - previous_[node]);
        }
      } else {
        Vec<dim> sum = Vec<dim>::Zero();
        for (int k = neighbour_offsets_[i]; k < neighbour_offsets_[i + 1]; ++k) sum += previous_[neighbours_[k]];
        target = sum / static_cast<double>(neighbour_offsets_[i + 1] - neighbour_offsets_[i]) - previous_[node];
      }
      work_.nodes[node] = previous_[node] + weight_ * target;
    }
    for (int i = 0; i < surface_count; ++i) {
      if (!slides_[i]) continue;
      const int node = surface_[i];
      if (held_[node]) {
        work_.nodes[node] = previous_[node];
        continue;
      }
      Vec<dim> sum = Vec<dim>::Zero();
      const int first = surface_neighbour_offsets_[i];
      const int end = surface_neighbour_offsets_[i + 1];
      for (int k = first; k < end; ++k) sum += previous_[surface_neighbours_[k]];
      Vec<dim> move = weight_ * (sum / static_cast<double>(end - first) - previous_[node]);
      Vec<dim> normal = Vec<dim>::Zero();  // area-weighted outward normal of the node's faces
      for (int k = surface_face_offsets_[i]; k < surface_face_offsets_[i + 1]; ++k) {
        const auto& face = faces_[surface_faces_[k]];
        if constexpr (dim == 2) {
          const Vec<2> t = previous_[face[1]] - previous_[face[0]];
          normal += Vec<2>(t.y(), -t.x());
        } else {
          normal += 0.5 * (previous_[face[2]] - previous_[face[0]]).cross(previous_[face[3]] - previous_[face[1]]);
        }
      }
      const double length = normal.norm();
      if (length > 0.0) {
        normal /= length;
        move -= move.dot(normal) * normal;
      }
      work_.nodes[node] = previous_[node] + move;
    }
#pragma omp parallel for schedule(static) if (element_count > kParallelElements)
    for (int e = 0; e < element_count; ++e) {
      const double after = scaled_jacobian(work_, e);
      bad_[e] = !(after >= guard_floor_[e]) ? 1 : 0;
    }
    bool newly_held = false;
    for (int e = 0; e < element_count; ++e) {
      if (!bad_[e]) continue;
      for (const int node : work_.elements[e]) {
        if (!held_[node]) {
          held_[node] = 1;
          newly_held = true;
        }
      }
    }
    if (!newly_held) break;
  }
  std::copy(work_.nodes.begin(), work_.nodes.end(), x.begin());
  int moved = 0;
  for (const int node : interior_) moved += held_[node] ? 0 : 1;
  slid_ = 0;
  for (int i = 0; i < surface_count; ++i) slid_ += slides_[i] && !held_[surface_[i]] ? 1 : 0;
  return moved + slid_;
}

template <int dim>
int CellMeshSmoother<dim>::rezone(BodyState<dim>& body, RezonableFluid<dim>& fluid,
                                  std::span<const double> face_contact_weights) {
  const int moved = smooth(body.x, face_contact_weights);
  fluid.rezone(previous_, body.x);
  fluid.lumped_masses_into(body.mass);
  return moved;
}

template class CellMeshSmoother<2>;
template class CellMeshSmoother<3>;

}  // namespace cellspread
