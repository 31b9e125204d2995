#include "solver/mesh_smoothing.hpp"

#include "mesh/quality.hpp"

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
  throw std::invalid_argument("CellMeshSmoother: unknown smoothing target \"" + name +
                              "\" (expected neighbour_mean or reference_shape)");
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
  if (target_ == SmoothingTarget::ReferenceShape) {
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
  previous_.assign(node_count, Vec<dim>::Zero());
  quality_before_.assign(mesh.element_count(), 0.0);
  bad_.assign(mesh.element_count(), 0);
  held_.assign(node_count, 0);
}

template <int dim>
int CellMeshSmoother<dim>::smooth(std::span<Vec<dim>> x) {
  if (x.size() != previous_.size()) throw std::invalid_argument("CellMeshSmoother::smooth: one position per node expected");
  const int element_count = work_.element_count();
  const int interior_count = interior_node_count();
  std::copy(x.begin(), x.end(), previous_.begin());
  std::copy(x.begin(), x.end(), work_.nodes.begin());
#pragma omp parallel for schedule(static) if (element_count > kParallelElements)
  for (int e = 0; e < element_count; ++e) quality_before_[e] = scaled_jacobian(work_, e);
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
      if (target_ == SmoothingTarget::ReferenceShape) {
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
#pragma omp parallel for schedule(static) if (element_count > kParallelElements)
    for (int e = 0; e < element_count; ++e) {
      const double after = scaled_jacobian(work_, e);
      bad_[e] = !(after >= std::min(quality_before_[e], kFloor)) ? 1 : 0;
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
  return moved;
}

template <int dim>
int CellMeshSmoother<dim>::rezone(BodyState<dim>& body, CellFluidKernel<dim>& kernel, double density) {
  const int moved = smooth(body.x);
  kernel.rezone(previous_, body.x);
  kernel.lumped_masses_into(density, body.mass);
  return moved;
}

template class CellMeshSmoother<2>;
template class CellMeshSmoother<3>;

}  // namespace cellspread
