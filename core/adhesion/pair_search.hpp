#pragma once
// Neighbour search between two face sets (the cell's "outer" faces, set a, and the
// substrate's "top" faces, set b) for the adhesion term: a Verlet list with a skin over
// uniform bins.
//
// Criterion. Each face is bounded by the sphere about the mean of its corners whose radius is
// the largest corner distance; every point of a Q1 face is a convex combination of its
// corners, so it lies inside. A pair (a, b) is listed when the spheres come within
// rc + skin: |c_a - c_b| < r_a + r_b + rc + skin.
//
// Validity. While no node has moved more than skin/2 since the list was built, no point of a
// face has either (a convex combination of displacements is no longer than the largest), so
// the distance between any two face points has changed by less than skin: every pair of points
// now closer than rc belongs to a listed face pair. update() measures the largest nodal
// displacement since the last build and rebuilds only beyond skin/2.
//
// Cost. The b faces' centres are counting-sorted into a uniform grid of bins of width
// h >= rc + skin + 2 max r_b (coarsened while the grid would hold more than 2 bins per b
// face); each a face visits the bins its reach overlaps, so a build is linear in the number of
// faces for a surface of bounded face size. Deterministic order: pairs are grouped by a face
// in increasing index, and within a face by increasing b index; the transposed lists (pairs of
// each b face) are in increasing a index.

#include "mesh/mesh.hpp"

#include <utility>
#include <vector>

namespace cellspread {

/// Bounding sphere of a face (see the file comment), m.
template <int dim>
struct FaceSphere {
  Vec<dim> centre;
  double radius = 0.0;
};

/// The bounding sphere of `face` with node positions x.
template <int dim>
FaceSphere<dim> face_bounding_sphere(const typename Mesh<dim>::Face& face, const std::vector<Vec<dim>>& x);

/// The listing criterion |c_a - c_b| < r_a + r_b + reach (reach = rc + skin), in squares.
template <int dim>
bool spheres_within(const FaceSphere<dim>& a, const FaceSphere<dim>& b, double reach) {
  const double limit = a.radius + b.radius + reach;
  return (a.centre - b.centre).squaredNorm() < limit * limit;
}

/// Every pair (a, b) meeting spheres_within at `reach`, by comparing all pairs: the reference
/// the binned search is tested against. Sorted by a, then b.
template <int dim>
std::vector<std::pair<int, int>> brute_force_face_pairs(const std::vector<typename Mesh<dim>::Face>& faces_a,
                                                        const std::vector<Vec<dim>>& x_a,
                                                        const std::vector<typename Mesh<dim>::Face>& faces_b,
                                                        const std::vector<Vec<dim>>& x_b, double reach);

template <int dim>
class PairSearch {
 public:
  using Face = typename Mesh<dim>::Face;

  /// cutoff rc > 0 and skin >= 0 in m. Throws std::invalid_argument otherwise.
  PairSearch(std::vector<Face> faces_a, std::vector<Face> faces_b, double cutoff, double skin);

  /// Rebuilds the list if it was never built or some node of either face set has moved more
  /// than skin/2 since the last build; returns whether it rebuilt. x_a, x_b: the positions of
  /// the bodies that faces_a and faces_b index.
  bool update(const std::vector<Vec<dim>>& x_a, const std::vector<Vec<dim>>& x_b);
  /// Builds the list from scratch.
  void rebuild(const std::vector<Vec<dim>>& x_a, const std::vector<Vec<dim>>& x_b);
  /// The positions of faces_a's and faces_b's unique nodes at the last build (a checkpoint:
  /// restoring them keeps the rebuild schedule, hence the list, of an uninterrupted run).
  const std::vector<Vec<dim>>& built_positions_a() const { return built_a_; }
  const std::vector<Vec<dim>>& built_positions_b() const { return built_b_; }
  /// The faces' bounding spheres at the last build (centre: the mean of the corners).
  const std::vector<FaceSphere<dim>>& built_spheres_a() const { return spheres_a_; }
  const std::vector<FaceSphere<dim>>& built_spheres_b() const { return spheres_b_; }
  /// Rebuilds the list at those positions (sized like built_positions_a/b) and sets the build
  /// count. Throws std::invalid_argument for sizes that do not match.
  void restore_build(const std::vector<Vec<dim>>& built_a, const std::vector<Vec<dim>>& built_b, long long builds);
  /// Largest nodal displacement since the last build, m (infinite before the first).
  double max_displacement(const std::vector<Vec<dim>>& x_a, const std::vector<Vec<dim>>& x_b) const;

  const std::vector<Face>& faces_a() const { return faces_a_; }
  const std::vector<Face>& faces_b() const { return faces_b_; }
  double cutoff() const { return cutoff_; }
  double skin() const { return skin_; }
  long long build_count() const { return builds_; }

  int pair_count() const { return static_cast<int>(partner_.size()); }
  /// The pairs of a face fa are p in [a_begin(fa), a_begin(fa + 1)); partner(p) is its b face.
  int a_begin(int fa) const { return a_offsets_[fa]; }
  int partner(int p) const { return partner_[p]; }
  /// The pairs of b face fb are b_pair(k) for k in [b_begin(fb), b_begin(fb + 1)), increasing.
  int b_begin(int fb) const { return b_offsets_[fb]; }
  int b_pair(int k) const { return b_pairs_[k]; }
  /// The listed pairs as (a, b), in list order (allocates: for tests and diagnostics).
  std::vector<std::pair<int, int>> pairs() const;

 private:
  std::vector<Face> faces_a_, faces_b_;
  double cutoff_, skin_;
  std::vector<int> nodes_a_, nodes_b_;              // unique nodes of each face set
  std::vector<Vec<dim>> built_a_, built_b_;         // their positions at the last build
  long long builds_ = 0;
  std::vector<int> a_offsets_, partner_;            // CSR by a face
  std::vector<int> b_offsets_, b_pairs_;            // transposed: pair indices by b face
  // Build buffers, kept to reuse their storage (the spheres: those of the last build).
  std::vector<FaceSphere<dim>> spheres_a_, spheres_b_;
  std::vector<int> bin_of_b_, bin_offsets_, bin_items_, fill_;
};

}  // namespace cellspread
