#include "adhesion/pair_search.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cellspread {

namespace {

template <int dim>
double max_squared_displacement(const std::vector<int>& nodes, const std::vector<Vec<dim>>& x,
                                const std::vector<Vec<dim>>& built) {
  double worst = 0.0;
  for (std::size_t i = 0; i < nodes.size(); ++i) worst = std::max(worst, (x[nodes[i]] - built[i]).squaredNorm());
  return worst;
}

}  // namespace

template <int dim>
FaceSphere<dim> face_bounding_sphere(const typename Mesh<dim>::Face& face, const std::vector<Vec<dim>>& x) {
  FaceSphere<dim> sphere;
  sphere.centre.setZero();
  for (const int node : face) sphere.centre += x[node];
  sphere.centre /= static_cast<double>(face.size());
  double r_sq = 0.0;
  for (const int node : face) r_sq = std::max(r_sq, (x[node] - sphere.centre).squaredNorm());
  sphere.radius = std::sqrt(r_sq);
  return sphere;
}

template <int dim>
std::vector<std::pair<int, int>> brute_force_face_pairs(const std::vector<typename Mesh<dim>::Face>& faces_a,
                                                        const std::vector<Vec<dim>>& x_a,
                                                        const std::vector<typename Mesh<dim>::Face>& faces_b,
                                                        const std::vector<Vec<dim>>& x_b, double reach) {
  std::vector<FaceSphere<dim>> spheres_b;
  for (const auto& face : faces_b) spheres_b.push_back(face_bounding_sphere<dim>(face, x_b));
  std::vector<std::pair<int, int>> pairs;
  for (std::size_t a = 0; a < faces_a.size(); ++a) {
    const FaceSphere<dim> sphere_a = face_bounding_sphere<dim>(faces_a[a], x_a);
    for (std::size_t b = 0; b < faces_b.size(); ++b) {
      if (spheres_within<dim>(sphere_a, spheres_b[b], reach)) pairs.emplace_back(static_cast<int>(a), static_cast<int>(b));
    }
  }
  return pairs;
}

template <int dim>
PairSearch<dim>::PairSearch(std::vector<Face> faces_a, std::vector<Face> faces_b, double cutoff, double skin)
    : faces_a_(std::move(faces_a)), faces_b_(std::move(faces_b)), cutoff_(cutoff), skin_(skin) {
  if (!(cutoff > 0.0) || !std::isfinite(cutoff)) throw std::invalid_argument("PairSearch: the cutoff must be finite and > 0");
  if (!(skin >= 0.0) || !std::isfinite(skin)) throw std::invalid_argument("PairSearch: the skin must be finite and >= 0");
  nodes_a_ = face_set_nodes<dim>(faces_a_);
  nodes_b_ = face_set_nodes<dim>(faces_b_);
  built_a_.resize(nodes_a_.size());
  built_b_.resize(nodes_b_.size());
  a_offsets_.assign(faces_a_.size() + 1, 0);
  b_offsets_.assign(faces_b_.size() + 1, 0);
}

template <int dim>
double PairSearch<dim>::max_displacement(const std::vector<Vec<dim>>& x_a, const std::vector<Vec<dim>>& x_b) const {
  if (builds_ == 0) return std::numeric_limits<double>::infinity();
  return std::sqrt(std::max(max_squared_displacement<dim>(nodes_a_, x_a, built_a_),
                            max_squared_displacement<dim>(nodes_b_, x_b, built_b_)));
}

template <int dim>
bool PairSearch<dim>::update(const std::vector<Vec<dim>>& x_a, const std::vector<Vec<dim>>& x_b) {
  if (builds_ > 0) {
    const double half_skin_sq = 0.25 * skin_ * skin_;
    // Strictly beyond skin/2 rebuilds; skin = 0 rebuilds on any motion.
    if (max_squared_displacement<dim>(nodes_a_, x_a, built_a_) <= half_skin_sq &&
        max_squared_displacement<dim>(nodes_b_, x_b, built_b_) <= half_skin_sq) {
      return false;
    }
  }
  rebuild(x_a, x_b);
  return true;
}

template <int dim>
void PairSearch<dim>::rebuild(const std::vector<Vec<dim>>& x_a, const std::vector<Vec<dim>>& x_b) {
  ++builds_;
  for (std::size_t i = 0; i < nodes_a_.size(); ++i) built_a_[i] = x_a[nodes_a_[i]];
  for (std::size_t i = 0; i < nodes_b_.size(); ++i) built_b_[i] = x_b[nodes_b_[i]];
  const int count_a = static_cast<int>(faces_a_.size());
  const int count_b = static_cast<int>(faces_b_.size());
  const double reach = cutoff_ + skin_;

  spheres_a_.resize(faces_a_.size());
  spheres_b_.resize(faces_b_.size());
  for (int a = 0; a < count_a; ++a) spheres_a_[a] = face_bounding_sphere<dim>(faces_a_[a], x_a);
  double max_radius_b = 0.0;
  Vec<dim> lower = Vec<dim>::Constant(std::numeric_limits<double>::infinity());
  Vec<dim> upper = -lower;
  for (int b = 0; b < count_b; ++b) {
    spheres_b_[b] = face_bounding_sphere<dim>(faces_b_[b], x_b);
    max_radius_b = std::max(max_radius_b, spheres_b_[b].radius);
    lower = lower.cwiseMin(spheres_b_[b].centre);
    upper = upper.cwiseMax(spheres_b_[b].centre);
  }

  partner_.clear();
  a_offsets_.assign(faces_a_.size() + 1, 0);
  if (count_b > 0) {
    // Uniform grid over the b centres: bin width at least the largest reach of a b face, so
    // an a face's candidates lie in the bins overlapping [c_a - R_a, c_a + R_a], R_a =
    // r_a + max r_b + rc + skin; coarsened (doubling) while it would hold more than
    // max(64, 2 count_b) bins, which keeps the build linear for any surface shape.
    double width = reach + 2.0 * max_radius_b;
    std::array<int, dim> bins{};
    const double bin_cap = std::max(64.0, 2.0 * count_b);
    for (;;) {
      double total = 1.0;
      for (int d = 0; d < dim; ++d) {
        const double n = std::floor((upper[d] - lower[d]) / width) + 1.0;
        total *= n;
        bins[d] = static_cast<int>(std::min(n, bin_cap + 1.0));
      }
      if (total <= bin_cap) break;
      width *= 2.0;
    }
    int bin_count = 1;
    for (int d = 0; d < dim; ++d) bin_count *= bins[d];
    const auto bin_coordinate = [&](double value, int d) {
      const double c = std::floor((value - lower[d]) / width);
      return static_cast<int>(std::clamp(c, -1.0, static_cast<double>(bins[d])));  // -1, bins[d]: outside
    };
    const auto bin_index = [&](const std::array<int, dim>& c) {
      int index = 0;
      for (int d = dim - 1; d >= 0; --d) index = index * bins[d] + c[d];
      return index;
    };

    // Counting sort of the b faces into bins, increasing b within a bin.
    bin_of_b_.resize(faces_b_.size());
    bin_offsets_.assign(static_cast<std::size_t>(bin_count) + 1, 0);
    for (int b = 0; b < count_b; ++b) {
      std::array<int, dim> c;
      for (int d = 0; d < dim; ++d) c[d] = std::clamp(bin_coordinate(spheres_b_[b].centre[d], d), 0, bins[d] - 1);
      bin_of_b_[b] = bin_index(c);
      ++bin_offsets_[bin_of_b_[b] + 1];
    }
    for (int i = 0; i < bin_count; ++i) bin_offsets_[i + 1] += bin_offsets_[i];
    bin_items_.resize(faces_b_.size());
    fill_.assign(bin_offsets_.begin(), bin_offsets_.end() - 1);
    for (int b = 0; b < count_b; ++b) bin_items_[fill_[bin_of_b_[b]]++] = b;

    for (int a = 0; a < count_a; ++a) {
      const FaceSphere<dim>& sphere = spheres_a_[a];
      const double R = sphere.radius + max_radius_b + reach;
      std::array<int, dim> lo, hi;
      bool outside = false;
      for (int d = 0; d < dim; ++d) {
        lo[d] = std::max(bin_coordinate(sphere.centre[d] - R, d), 0);
        hi[d] = std::min(bin_coordinate(sphere.centre[d] + R, d), bins[d] - 1);
        outside = outside || lo[d] > hi[d];
      }
      if (!outside) {
        std::array<int, dim> c = lo;
        for (;;) {
          const int bin = bin_index(c);
          for (int k = bin_offsets_[bin]; k < bin_offsets_[bin + 1]; ++k) {
            const int b = bin_items_[k];
            if (spheres_within<dim>(sphere, spheres_b_[b], reach)) partner_.push_back(b);
          }
          int d = 0;
          while (d < dim && ++c[d] > hi[d]) {
            c[d] = lo[d];
            ++d;
          }
          if (d == dim) break;
        }
        std::sort(partner_.begin() + a_offsets_[a], partner_.end());
      }
      a_offsets_[a + 1] = static_cast<int>(partner_.size());
    }
  }

  // Transposed lists: the pairs of each b face in increasing a (the order they were listed).
  b_offsets_.assign(faces_b_.size() + 1, 0);
  for (const int b : partner_) ++b_offsets_[b + 1];
  for (int b = 0; b < count_b; ++b) b_offsets_[b + 1] += b_offsets_[b];
  b_pairs_.resize(partner_.size());
  fill_.assign(b_offsets_.begin(), b_offsets_.end() - 1);
  for (int p = 0; p < static_cast<int>(partner_.size()); ++p) b_pairs_[fill_[partner_[p]]++] = p;
}

template <int dim>
std::vector<std::pair<int, int>> PairSearch<dim>::pairs() const {
  std::vector<std::pair<int, int>> list;
  list.reserve(partner_.size());
  for (int a = 0; a < static_cast<int>(faces_a_.size()); ++a) {
    for (int p = a_offsets_[a]; p < a_offsets_[a + 1]; ++p) list.emplace_back(a, partner_[p]);
  }
  return list;
}

template FaceSphere<2> face_bounding_sphere<2>(const Mesh<2>::Face&, const std::vector<Vec<2>>&);
template FaceSphere<3> face_bounding_sphere<3>(const Mesh<3>::Face&, const std::vector<Vec<3>>&);
template std::vector<std::pair<int, int>> brute_force_face_pairs<2>(const std::vector<Mesh<2>::Face>&,
                                                                    const std::vector<Vec<2>>&,
                                                                    const std::vector<Mesh<2>::Face>&,
                                                                    const std::vector<Vec<2>>&, double);
template std::vector<std::pair<int, int>> brute_force_face_pairs<3>(const std::vector<Mesh<3>::Face>&,
                                                                    const std::vector<Vec<3>>&,
                                                                    const std::vector<Mesh<3>::Face>&,
                                                                    const std::vector<Vec<3>>&, double);
template <int dim>
void PairSearch<dim>::restore_build(const std::vector<Vec<dim>>& built_a, const std::vector<Vec<dim>>& built_b,
                                    long long builds) {
  if (built_a.size() != nodes_a_.size() || built_b.size() != nodes_b_.size()) {
    throw std::invalid_argument("PairSearch::restore_build: one position per face-set node expected");
  }
  // rebuild() reads body-indexed arrays: scatter the face nodes' positions into arrays that
  // reach the largest node index (the other entries are never read).
  const auto scatter = [](const std::vector<int>& nodes, const std::vector<Vec<dim>>& positions) {
    const int largest = nodes.empty() ? -1 : *std::max_element(nodes.begin(), nodes.end());
    std::vector<Vec<dim>> body(static_cast<std::size_t>(largest + 1), Vec<dim>::Zero());
    for (std::size_t i = 0; i < nodes.size(); ++i) body[nodes[i]] = positions[i];
    return body;
  };
  rebuild(scatter(nodes_a_, built_a), scatter(nodes_b_, built_b));
  builds_ = builds;
}

template class PairSearch<2>;
template class PairSearch<3>;

}  // namespace cellspread
