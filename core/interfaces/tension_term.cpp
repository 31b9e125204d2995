#include "interfaces/tension_term.hpp"

#include "solver/deterministic_sum.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace cellspread {

namespace {

/// Face loops fork a thread team above this many faces: each face costs a few face_point
/// evaluations and a bin search (microseconds), far more than a node update, so the break-even
/// is lower than kParallelThreshold.
constexpr std::size_t kFaceParallelThreshold = 256;

/// A point is inside a face when its parametric coordinates lie within this of [-1, 1]
/// (2D: [0, 1]): round-off in the inversion of a face of unit parametric size.
constexpr double kParametricTolerance = 1e-12;

/// Newton on the bilinear horizontal map stops when the parametric step is below this: the
/// map is smooth and the iteration quadratic, so the next step would be at round-off.
constexpr double kNewtonTolerance = 1e-14;
constexpr int kNewtonIterations = 30;

template <int dim>
Vec<dim> up_vector() {
  Vec<dim> e = Vec<dim>::Zero();
  e[dim - 1] = 1.0;
  return e;
}

/// The shortest edge of a face at positions x, m (a segment's length in 2D).
template <int dim>
double shortest_edge(const std::vector<Vec<dim>>& x, const typename Mesh<dim>::Face& face) {
  constexpr int corners = Mesh<dim>::nodes_per_face;
  double shortest = std::numeric_limits<double>::infinity();
  for (int a = 0; a < (dim == 2 ? 1 : corners); ++a) {  // a segment has one edge
    shortest = std::min(shortest, (x[face[(a + 1) % corners]] - x[face[a]]).norm());
  }
  return shortest;
}

/// Takes a literal so that a check on every call allocates nothing unless it fails.
void require(bool condition, const char* message) {
  if (!condition) throw std::invalid_argument(message);
}

}  // namespace

void validate(const TensionParams& p) {
  require(std::isfinite(p.gamma_cm) && p.gamma_cm > 0.0, "tension: gamma_cm must be finite and > 0 N/m");
  require(std::isfinite(p.gamma_cs) && p.gamma_cs > 0.0, "tension: gamma_cs must be finite and > 0 N/m");
  require(std::isfinite(p.gamma_ms) && p.gamma_ms >= 0.0, "tension: gamma_ms must be finite and >= 0 N/m");
  require(std::isfinite(p.gamma_actin) && p.gamma_actin >= 0.0, "tension: gamma_actin must be finite and >= 0 N/m");
  require(!std::isnan(p.actin_on_time), "tension: actin_on_time must be a number (s; +inf: never)");
  require(std::isfinite(p.contact_gap), "tension: contact_gap must be finite (m)");
  require(std::isfinite(p.contact_transition) && p.contact_transition > 0.0,
          "tension: contact_transition must be finite and > 0 m");
  require(p.quadrature_order >= 1 && p.quadrature_order <= 4, "tension: quadrature_order must be 1 to 4");
  require(p.actin_asymmetry >= 0.0 && p.actin_asymmetry <= 1.0, "tension: actin_asymmetry must lie in [0, 1]");
  require(std::isfinite(p.actin_polarity), "tension: actin_polarity must be finite (rad)");
  require(std::isfinite(p.actin_turn_polarity), "tension: actin_turn_polarity must be finite (rad)");
  require(!(p.actin_turn_time < 0.0), "tension: actin_turn_time must be >= 0 s (+inf: never)");
}

ContactWeight contact_weight(double gap, double contact_gap, double transition) {
  const double u = (gap - contact_gap) / transition;
  if (u <= 0.0) return {1.0, 0.0};
  if (u >= 1.0) return {0.0, 0.0};
  return {1.0 - u * u * (3.0 - 2.0 * u), -6.0 * u * (1.0 - u) / transition};
}

PointTension cell_point_tension(const TensionParams& p, double gamma_line, double area_length, double area_up,
                                const ContactWeight& contact) {
  const double excess = p.gamma_cs - p.gamma_cm;
  PointTension t;
  t.d_length = p.gamma_cm + excess * contact.w;
  t.d_up = gamma_line * contact.w;
  t.energy = t.d_length * area_length + t.d_up * area_up;
  t.d_gap = (excess * area_length + gamma_line * area_up) * contact.dw_dg;
  return t;
}

// ---------------------------------------------------------------------------------------------
// TopSurfaceLocator

template <int dim>
TopSurfaceLocator<dim>::TopSurfaceLocator(const std::vector<Face>& faces) {
  for (const Face& face : faces) {
    for (const int node : face) {
      require(node >= 0, "tension: negative node index in a substrate face");
      nodes_.push_back(node);
    }
  }
  std::sort(nodes_.begin(), nodes_.end());
  nodes_.erase(std::unique(nodes_.begin(), nodes_.end()), nodes_.end());
  faces_.reserve(faces.size());
  for (const Face& face : faces) {
    std::array<int, nodes_per_face> local;
    for (int a = 0; a < nodes_per_face; ++a) {
      local[a] = static_cast<int>(std::lower_bound(nodes_.begin(), nodes_.end(), face[a]) - nodes_.begin());
    }
    faces_.push_back(local);
  }
  positions_.assign(nodes_.size(), Vec<dim>::Zero());
  const double count = static_cast<double>(faces_.size());
  bins_per_axis_ = std::max(1, static_cast<int>(dim == 2 ? count : std::ceil(std::sqrt(count))));
  int bins = 1;
  for (int d = 0; d < dim - 1; ++d) bins *= bins_per_axis_;
  bin_offsets_.assign(static_cast<std::size_t>(bins) + 1, 0);
  face_bins_.resize(faces_.size());
  face_boxes_.resize(faces_.size());
  // A face of a regular grid overlaps up to 2^(dim-1) bins: room for that before any growth.
  bin_faces_.reserve(faces_.size() * (dim == 2 ? 2 : 4));
}

template <int dim>
void TopSurfaceLocator<dim>::update(std::span<const Vec<dim>> x) {
  bool moved = !built_;
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const Vec<dim>& now = x[nodes_[i]];
    if (now != positions_[i]) {
      positions_[i] = now;
      moved = true;
    }
  }
  if (moved && !faces_.empty()) rebuild();
  built_ = true;
}

template <int dim>
void TopSurfaceLocator<dim>::set_reference(std::span<const Vec<dim>> reference) {
  reference_.resize(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    require(static_cast<std::size_t>(nodes_[i]) < reference.size(), "tension: a top face node beyond the reference");
    reference_[i] = reference[nodes_[i]];
  }
}

template <int dim>
int TopSurfaceLocator<dim>::bin_along(int d, double coordinate) const {
  // Coordinates within the padded bounding box only: the cast cannot overflow.
  const int i = static_cast<int>(std::floor((coordinate - lower_[d]) / bin_size_[d]));
  return std::clamp(i, 0, bins_per_axis_ - 1);
}

template <int dim>
void TopSurfaceLocator<dim>::rebuild() {
  constexpr int h = dim - 1;  // horizontal axes 0 .. h-1
  for (int d = 0; d < h; ++d) {
    lower_[d] = std::numeric_limits<double>::infinity();
    upper_[d] = -std::numeric_limits<double>::infinity();
  }
  for (const Vec<dim>& p : positions_) {
    for (int d = 0; d < h; ++d) {
      lower_[d] = std::min(lower_[d], p[d]);
      upper_[d] = std::max(upper_[d], p[d]);
    }
  }
  double top = -std::numeric_limits<double>::infinity();
  double bottom = std::numeric_limits<double>::infinity();
  for (const Vec<dim>& p : positions_) {
    top = std::max(top, p[dim - 1]);
    bottom = std::min(bottom, p[dim - 1]);
  }
  // A foot's h is a combination of its face's corner heights with shape functions that sum
  // to 1 and are >= -1e-12 (the parametric tolerance): at most the top corner plus that
  // tolerance times the height range, plus round-off; padded generously beyond both.
  highest_foot_ = top + 1e-9 * (top - bottom) + 1e-12 * std::fabs(top);
  double extent = 0.0;
  for (int d = 0; d < h; ++d) extent = std::max(extent, upper_[d] - lower_[d]);
  // Tolerance of the bounding box: round-off on coordinates of size `extent`.
  padding_ = 1e-12 * std::max(extent, std::numeric_limits<double>::min());
  for (int d = 0; d < h; ++d) {
    const double span = std::max(upper_[d] - lower_[d], padding_);
    bin_size_[d] = span / bins_per_axis_;
  }
  std::fill(bin_offsets_.begin(), bin_offsets_.end(), 0);
  for (std::size_t f = 0; f < faces_.size(); ++f) {
    std::array<int, 2 * h> range;
    for (int d = 0; d < h; ++d) {
      double lo = std::numeric_limits<double>::infinity();
      double hi = -lo;
      for (const int node : faces_[f]) {
        lo = std::min(lo, positions_[node][d]);
        hi = std::max(hi, positions_[node][d]);
      }
      range[2 * d] = bin_along(d, lo - padding_);
      range[2 * d + 1] = bin_along(d, hi + padding_);
      // A foot's shape functions are >= -1e-12 (the parametric tolerance) and sum to 1, so its
      // horizontal position lies within the corners' box widened by a few 1e-12 of its width:
      // padded to 1e-9 of the width plus the round-off, a point outside cannot have a foot here.
      const double widening = 1e-9 * (hi - lo) + padding_;
      face_boxes_[f][2 * d] = lo - widening;
      face_boxes_[f][2 * d + 1] = hi + widening;
    }
    face_bins_[f] = range;
    if constexpr (dim == 2) {
      for (int i = range[0]; i <= range[1]; ++i) ++bin_offsets_[i + 1];
    } else {
      for (int j = range[2]; j <= range[3]; ++j) {
        for (int i = range[0]; i <= range[1]; ++i) ++bin_offsets_[i + bins_per_axis_ * j + 1];
      }
    }
  }
  for (std::size_t b = 1; b < bin_offsets_.size(); ++b) bin_offsets_[b] += bin_offsets_[b - 1];
  bin_faces_.resize(static_cast<std::size_t>(bin_offsets_.back()));  // keeps its capacity
  // Fill in face order, so every bin lists its faces in increasing index. The fill position
  // of each bin is its offset itself, advanced as it fills and shifted back afterwards.
  for (std::size_t f = 0; f < faces_.size(); ++f) {
    const auto& range = face_bins_[f];
    if constexpr (dim == 2) {
      for (int i = range[0]; i <= range[1]; ++i) bin_faces_[bin_offsets_[i]++] = static_cast<int>(f);
    } else {
      for (int j = range[2]; j <= range[3]; ++j) {
        for (int i = range[0]; i <= range[1]; ++i) {
          bin_faces_[bin_offsets_[i + bins_per_axis_ * j]++] = static_cast<int>(f);
        }
      }
    }
  }
  // Each offset now points at the end of its bin, i.e. the start of the next: shift back.
  for (std::size_t b = bin_offsets_.size() - 1; b > 0; --b) bin_offsets_[b] = bin_offsets_[b - 1];
  bin_offsets_[0] = 0;
}

template <int dim>
bool TopSurfaceLocator<dim>::invert(int face, const Vec<dim>& point, Foot& foot) const {
  const auto& corner = faces_[face];
  if constexpr (dim == 2) {
    const Vec<2>& y0 = positions_[corner[0]];
    const Vec<2>& y1 = positions_[corner[1]];
    const double dx = y1[0] - y0[0];
    if (dx == 0.0) return false;  // a vertical segment has no point directly above it
    const double t = (point[0] - y0[0]) / dx;
    if (t < -kParametricTolerance || t > 1.0 + kParametricTolerance) return false;
    const double slope = (y1[1] - y0[1]) / dx;
    foot.face = face;
    foot.shape = {1.0 - t, t};
    foot.height = y0[1] + t * (y1[1] - y0[1]);
    foot.gap_gradient = Vec<2>(-slope, 1.0);
    if (!reference_.empty()) {
      const double reference_dx = reference_[corner[1]][0] - reference_[corner[0]][0];
      foot.material = Vec<2>(reference_[corner[0]][0] + t * reference_dx, 0.0);
      foot.material_jacobian(0, 0) = reference_dx / dx;  // dt/dx = 1 / dx
    }
    return true;
  } else {
    // Solve P X(xi, eta) = P point by Newton, X = sum_a N_a Y_a with the corners
    // counter-clockwise at (-1,-1), (1,-1), (1,1), (-1,1) as fem/face.hpp.
    const double sx[4] = {-1, 1, 1, -1};
    const double sy[4] = {-1, -1, 1, 1};
    double xi = 0.0;
    double eta = 0.0;
    Eigen::Matrix2d jacobian;  // J_h = P dX/d(xi, eta)
    Eigen::Vector2d z_gradient;  // dZ/d(xi, eta)
    std::array<double, 4> shape{};
    bool converged = false;
    for (int iteration = 0;; ++iteration) {
      Eigen::Vector2d residual(-point[0], -point[1]);
      jacobian.setZero();
      z_gradient.setZero();
      for (int a = 0; a < 4; ++a) {
        const Vec<3>& y = positions_[corner[a]];
        shape[a] = 0.25 * (1 + sx[a] * xi) * (1 + sy[a] * eta);
        const double d_xi = 0.25 * sx[a] * (1 + sy[a] * eta);
        const double d_eta = 0.25 * sy[a] * (1 + sx[a] * xi);
        residual += shape[a] * y.head<2>();
        jacobian.col(0) += d_xi * y.head<2>();
        jacobian.col(1) += d_eta * y.head<2>();
        z_gradient += Eigen::Vector2d(d_xi, d_eta) * y[2];
      }
      const double det = jacobian(0, 0) * jacobian(1, 1) - jacobian(0, 1) * jacobian(1, 0);
      if (!(std::fabs(det) > 0.0)) return false;
      if (converged) break;  // shape, jacobian and z_gradient are those of the final (xi, eta)
      if (iteration == kNewtonIterations) return false;
      // step = -J_h^-1 r, the 2x2 inverse written out.
      const Eigen::Vector2d step(-(jacobian(1, 1) * residual[0] - jacobian(0, 1) * residual[1]) / det,
                                 -(jacobian(0, 0) * residual[1] - jacobian(1, 0) * residual[0]) / det);
      xi += step[0];
      eta += step[1];
      if (!std::isfinite(xi) || !std::isfinite(eta) || std::fabs(xi) > 4.0 || std::fabs(eta) > 4.0) return false;
      converged = step.cwiseAbs().maxCoeff() < kNewtonTolerance;
    }
    const double limit = 1.0 + kParametricTolerance;
    if (std::fabs(xi) > limit || std::fabs(eta) > limit) return false;
    // s = grad h = J_h^-T dZ/dxi.
    const double det = jacobian(0, 0) * jacobian(1, 1) - jacobian(0, 1) * jacobian(1, 0);
    const Eigen::Vector2d slope((jacobian(1, 1) * z_gradient[0] - jacobian(1, 0) * z_gradient[1]) / det,
                                (jacobian(0, 0) * z_gradient[1] - jacobian(0, 1) * z_gradient[0]) / det);
    foot.face = face;
    foot.shape = shape;
    foot.height = 0.0;
    for (int a = 0; a < 4; ++a) foot.height += shape[a] * positions_[corner[a]][2];
    foot.gap_gradient = Vec<3>(-slope[0], -slope[1], 1.0);
    if (!reference_.empty()) {
      // M = (P dX_ref/dxi) J_h^-1 at the foot's (xi, eta).
      Eigen::Matrix2d reference_jacobian = Eigen::Matrix2d::Zero();
      foot.material.setZero();
      for (int a = 0; a < 4; ++a) {
        const Vec<3>& r = reference_[corner[a]];
        foot.material[0] += shape[a] * r[0];
        foot.material[1] += shape[a] * r[1];
        reference_jacobian.col(0) += 0.25 * sx[a] * (1 + sy[a] * eta) * r.head<2>();
        reference_jacobian.col(1) += 0.25 * sy[a] * (1 + sx[a] * xi) * r.head<2>();
      }
      Eigen::Matrix2d inverse;
      inverse << jacobian(1, 1), -jacobian(0, 1), -jacobian(1, 0), jacobian(0, 0);
      foot.material_jacobian.setZero();
      const Eigen::Matrix2d m = reference_jacobian * (inverse / det);
      for (int i = 0; i < 2; ++i) {
        for (int j = 0; j < 2; ++j) foot.material_jacobian(i, j) = m(i, j);
      }
    }
    return true;
  }
}

template <int dim>
typename TopSurfaceLocator<dim>::Foot TopSurfaceLocator<dim>::locate(const Vec<dim>& point) const {
  Foot foot;
  if (faces_.empty()) return foot;
  int bin = 0;
  int stride = 1;
  for (int d = 0; d < dim - 1; ++d) {
    if (point[d] < lower_[d] - padding_ || point[d] > upper_[d] + padding_) return foot;
    bin += stride * bin_along(d, point[d]);
    stride *= bins_per_axis_;
  }
  for (int k = bin_offsets_[bin]; k < bin_offsets_[bin + 1]; ++k) {
    const int face = bin_faces_[k];
    // The face's box first: most candidates of a bin are rejected without the Newton solve
    // (the same answer, since invert() fails for every point outside it).
    bool inside = true;
    for (int d = 0; d < dim - 1; ++d) {
      inside = inside && point[d] >= face_boxes_[face][2 * d] && point[d] <= face_boxes_[face][2 * d + 1];
    }
    if (inside && invert(face, point, foot)) return foot;
  }
  return Foot{};
}

// ---------------------------------------------------------------------------------------------
// TensionTerm

template <int dim>
typename TensionTerm<dim>::SurfaceAdjacency TensionTerm<dim>::adjacency_of(const std::vector<Face>& faces) {
  std::vector<std::pair<int, int>> pairs;  // (node, slot)
  pairs.reserve(faces.size() * nodes_per_face);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    for (int a = 0; a < nodes_per_face; ++a) {
      pairs.emplace_back(faces[f][a], static_cast<int>(f) * nodes_per_face + a);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  SurfaceAdjacency adjacency;
  adjacency.offsets.push_back(0);
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    if (k == 0 || pairs[k].first != pairs[k - 1].first) {
      if (k > 0) adjacency.offsets.push_back(static_cast<int>(k));
      adjacency.nodes.push_back(pairs[k].first);
    }
    adjacency.slots.push_back(pairs[k].second);
  }
  adjacency.offsets.push_back(static_cast<int>(pairs.size()));
  if (pairs.empty()) adjacency.offsets.assign(1, 0);
  return adjacency;
}

double capillary_wave_critical_step(double density, double edge, double tension, double implicit_viscosity) {
  const double undamped = std::sqrt(density * edge * edge * edge / (2.0 * std::numbers::pi * tension));
  if (!(implicit_viscosity > 0.0)) return undamped;
  const double wavenumber = std::cbrt(2.0 * std::numbers::pi) / edge;
  const double damping_rate = implicit_viscosity / density * wavenumber * wavenumber;
  return 0.5 * damped_leapfrog_critical_step(1.0 / undamped, damping_rate);
}

template <int dim>
TensionTerm<dim>::TensionTerm(int cell_body, std::vector<Face> cell_faces, int substrate_body,
                              std::vector<Face> substrate_faces, const TensionParams& params, double cell_density,
                              double implicit_viscosity, SurfaceGeometry geometry)
    : cell_body_(cell_body),
      substrate_body_(substrate_body),
      cell_faces_(std::move(cell_faces)),
      substrate_faces_(std::move(substrate_faces)),
      params_(params),
      cell_density_(cell_density),
      implicit_viscosity_(implicit_viscosity),
      geometry_(geometry),
      points_per_face_(0),
      locator_(substrate_faces_) {
  validate(params_);
  check_surface_geometry<dim>(geometry_);
  no_contact_height_ = params_.contact_gap + params_.contact_transition * (1.0 + 1e-6) +
                       1e-9 * std::fabs(params_.contact_gap);
  require(std::isfinite(cell_density_) && cell_density_ > 0.0, "tension: cell density must be finite and > 0 kg/m^3");
  require(std::isfinite(implicit_viscosity_) && implicit_viscosity_ >= 0.0,
          "tension: the implicit viscosity for the capillary step must be finite and >= 0 Pa s");
  require(cell_body_ >= 0, "tension: the cell body index must be >= 0");
  require(!cell_faces_.empty(), "tension: the cell has no outer faces");
  require(substrate_body_ >= -1, "tension: the substrate body index must be >= 0, or -1 for none");
  require((substrate_body_ >= 0) == !substrate_faces_.empty(),
          "tension: give the substrate's top faces exactly when a substrate body is given");
  require(substrate_body_ != cell_body_, "tension: the cell and the substrate must be different bodies");
  require(params_.actin_asymmetry == 0.0 || geometry_ == SurfaceGeometry::planar,
          "tension: a polarised actin tension breaks the revolved scene's symmetry");
  for (const Face& face : cell_faces_) {
    for (const int node : face) {
      require(node >= 0, "tension: negative node index in a cell face");
      max_cell_node_ = std::max(max_cell_node_, node);
    }
  }
  for (const Face& face : substrate_faces_) {
    for (const int node : face) max_substrate_node_ = std::max(max_substrate_node_, node);
  }
  points_per_face_ = face_point_count<dim>(params_.quadrature_order);
  cell_adjacency_ = adjacency_of(cell_faces_);
  substrate_adjacency_ = adjacency_of(substrate_faces_);
  top_row_sums_.assign(substrate_faces_.empty() ? 0 : static_cast<std::size_t>(max_substrate_node_) + 1, 0.0);
  cell_gradients_.resize(cell_faces_.size());
  top_gradients_.resize(substrate_faces_.size());
  links_.resize(cell_faces_.size() * static_cast<std::size_t>(points_per_face_));
  face_energies_.assign(cell_faces_.size(), 0.0);
}

template <int dim>
void TensionTerm<dim>::check_state(const SystemState<dim>& state) const {
  require(params_.actin_asymmetry == 0.0 || actin_frame_.radius > 0.0,
          "tension: a polarised actin tension needs its frame (set_actin_frame) before use");
  const int bodies = static_cast<int>(state.bodies.size());
  require(cell_body_ < bodies, "tension: the state has no body at the cell's index");
  require(max_cell_node_ < static_cast<int>(state.bodies[cell_body_].x.size()),
          "tension: a cell face refers to a node beyond the cell body");
  if (substrate_body_ >= 0) {
    require(substrate_body_ < bodies, "tension: the state has no body at the substrate's index");
    require(max_substrate_node_ < static_cast<int>(state.bodies[substrate_body_].x.size()),
            "tension: a substrate face refers to a node beyond the substrate body");
  }
}

template <int dim>
void TensionTerm<dim>::subtract_gathered(const SurfaceAdjacency& adjacency,
                                         const std::vector<FaceGradient<dim>>& gradients, std::vector<Vec<dim>>& out) {
  const int nodes = static_cast<int>(adjacency.nodes.size());
#pragma omp parallel for schedule(static) if (adjacency.nodes.size() > kParallelThreshold)
  for (int i = 0; i < nodes; ++i) {
    Vec<dim> sum = Vec<dim>::Zero();
    for (int k = adjacency.offsets[i]; k < adjacency.offsets[i + 1]; ++k) {
      const int slot = adjacency.slots[k];
      sum += gradients[slot / nodes_per_face][slot % nodes_per_face];
    }
    out[adjacency.nodes[i]] -= sum;
  }
}

template <int dim>
void TensionTerm<dim>::update_locator(const SystemState<dim>& state) const {
  if (substrate_body_ < 0) return;
  // A polarised actin tension lives on the substrate's material: the feet carry reference positions.
  if (params_.actin_asymmetry > 0.0 && !locator_.has_reference()) {
    locator_.set_reference(state.bodies[substrate_body_].reference.nodes);
  }
  locator_.update(state.bodies[substrate_body_].x);
}

template <int dim>
void TensionTerm<dim>::set_actin_frame(const ActinFrame<dim>& frame) {
  require(params_.actin_asymmetry == 0.0 || (frame.radius > 0.0 && std::isfinite(frame.radius)),
          "tension: a polarised actin tension needs a frame radius > 0 m");
  require(frame.centre.allFinite(), "tension: the actin frame's centre must be finite");
  actin_frame_ = frame;
}

template <int dim>
double TensionTerm<dim>::cell_face(const std::vector<Vec<dim>>& x, int f, double time,
                                   const FaceOutputs& out) const {
  const FaceCorners<dim> corners = face_corners<dim>(x, cell_faces_[f]);
  const int order = params_.quadrature_order;
  const Vec<dim> up = up_vector<dim>();
  const bool has_substrate = substrate_body_ >= 0;
  FaceGradient<dim>* const gradient = out.gradient;
  double energy = 0.0;
  double weight_sum = 0.0;
  double covered = 0.0;
  double actin_covered = 0.0;
  if (gradient) gradient->fill(Vec<dim>::Zero());
  const bool polarised = params_.actin_asymmetry > 0.0 && has_substrate;
  for (int q = 0; q < points_per_face_; ++q) {
    const FacePoint<dim> point = face_point<dim>(corners, order, q, geometry_);
    const double length = point.area.norm();
    ContactWeight contact;
    typename TopSurfaceLocator<dim>::Foot foot;
    // Far above the substrate the contact weight is exactly 0 (the default `contact`): skip
    // the search for the foot. Same results, bit for bit; most of the cell's surface is there.
    if (has_substrate && point.x[dim - 1] < locator_.highest_foot() + no_contact_height_) {
      foot = locator_.locate(point.x);
      if (foot.face >= 0) contact = contact_weight(point.x[dim - 1] - foot.height, params_.contact_gap,
                                                   params_.contact_transition);
    }
    // A polarised actin tension is read at the foot's reference position (a point with no foot has w = 0).
    const ActinTension<dim> actin = actin_tension<dim>(params_, actin_frame_, polarised ? foot.material : point.x, time);
    const PointTension t =
        cell_point_tension(params_, params_.gamma_ms + actin.value, length, point.area[dim - 1], contact);
    energy += t.energy;
    weight_sum += contact.w;
    covered -= contact.w * point.area[dim - 1];
    if (out.actin_covered && params_.gamma_actin > 0.0) {
      actin_covered -= (actin.value / params_.gamma_actin) * contact.w * point.area[dim - 1];
    }
    if (out.footprint && polarised && foot.face >= 0 && contact.w > 0.0) {
      const double projected = -contact.w * point.area[dim - 1];  // the area this point covers
      out.footprint->area += projected;
      out.footprint->moment += projected * foot.material;
      if (out.next_frame) {
        const double next = actin_tension<dim>(params_, *out.next_frame, foot.material, time).value;
        out.footprint->frame_change += (next - actin.value) * contact.w * point.area[dim - 1];
      }
    }
    if (gradient) {
      // d|a| = (a/|a|) . da and d(a . e_up) = e_up . da: one flux gradient with their sum.
      const Vec<dim> flux = (length > 0.0 ? Vec<dim>((t.d_length / length) * point.area) : Vec<dim>::Zero()) +
                            t.d_up * up;
      const FaceGradient<dim> area_gradient = area_flux_gradient<dim>(corners, order, q, flux, geometry_);
      Vec<dim> gap_force = t.d_gap * foot.gap_gradient;  // dE/dg n; zero unless in the band
      // The polarised actin: d(gamma(X) w (a . e_up))/dx = w (a . e_up) M^T grad gamma, and on the
      // top face's nodes minus N_b(xi) times it (X moves by M (dx - sum_b N_b dY_b)).
      bool linked = t.d_gap != 0.0;
      if (polarised && contact.w > 0.0 && actin.gradient != Vec<dim>::Zero()) {
        gap_force += (contact.w * point.area[dim - 1]) * (foot.material_jacobian.transpose() * actin.gradient);
        linked = true;
      }
      for (int a = 0; a < nodes_per_face; ++a) (*gradient)[a] += area_gradient[a] + point.shape[a] * gap_force;
      GapLink& link = out.links[q];
      link.face = linked ? foot.face : -1;
      link.shape = foot.shape;
      link.coefficient = gap_force;
    }
  }
  if (out.weight) *out.weight = weight_sum / points_per_face_;
  if (out.covered) *out.covered = covered;
  if (out.actin_covered) *out.actin_covered = actin_covered;
  return energy;
}

template <int dim>
void TensionTerm<dim>::add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) {
  check_state(state);
  update_locator(state);
  const std::vector<Vec<dim>>& x = state.bodies[cell_body_].x;
  const int face_count = static_cast<int>(cell_faces_.size());
  const int points = points_per_face_;

#pragma omp parallel for schedule(static) if (cell_faces_.size() > kFaceParallelThreshold)
  for (int f = 0; f < face_count; ++f) {
    face_energies_[f] =
        cell_face(x, f, state.time, {&cell_gradients_[f], &links_[static_cast<std::size_t>(f) * points], nullptr, nullptr});
  }

  // Gather per node over its faces in increasing face order: f = -dE/dx.
  subtract_gathered(cell_adjacency_, cell_gradients_, forces[cell_body_]);
  if (substrate_body_ < 0) return;

  // The substrate's own tension, gamma_ms sum_q |a_q| over its top faces.
  const std::vector<Vec<dim>>& y = state.bodies[substrate_body_].x;
  const int top_count = static_cast<int>(substrate_faces_.size());
#pragma omp parallel for schedule(static) if (substrate_faces_.size() > kFaceParallelThreshold)
  for (int f = 0; f < top_count; ++f) {
    const FaceCorners<dim> corners = face_corners<dim>(y, substrate_faces_[f]);
    FaceGradient<dim>& gradient = top_gradients_[f];
    gradient.fill(Vec<dim>::Zero());
    for (int q = 0; q < points; ++q) {
      const FaceGradient<dim> g = area_length_gradient<dim>(corners, params_.quadrature_order, q, geometry_);
      for (int a = 0; a < nodes_per_face; ++a) gradient[a] += params_.gamma_ms * g[a];
    }
  }
  std::vector<Vec<dim>>& out = forces[substrate_body_];
  subtract_gathered(substrate_adjacency_, top_gradients_, out);
  // The gap's reaction: -dE/dY_a = N_a(xi) dE/dg n, in the fixed order (cell face, point).
  for (const GapLink& link : links_) {
    if (link.face < 0) continue;
    const Face& face = substrate_faces_[link.face];
    for (int a = 0; a < nodes_per_face; ++a) out[face[a]] += link.shape[a] * link.coefficient;
  }
}

template <int dim>
std::vector<StepLimit> TensionTerm<dim>::step_limits(const SystemState<dim>& state) const {
  check_state(state);
  const std::vector<Vec<dim>>& x = state.bodies[cell_body_].x;
  double shortest = std::numeric_limits<double>::infinity();
  for (const Face& face : cell_faces_) shortest = std::min(shortest, shortest_edge<dim>(x, face));
  const double gamma_max = std::max(
      {params_.gamma_cm, params_.gamma_cs, params_.gamma_ms + (1.0 + params_.actin_asymmetry) * params_.gamma_actin});
  const char* formula = implicit_viscosity_ > 0.0
                            ? "damped: (r + sqrt(r^2 + 4 w^2)) / (2 w^2), w^2 = gamma_max k^3 / rho_c, r = mu k^2 / rho_c, "
                              "k = (2 pi)^(1/3) / l, l the shortest surface edge"
                            : "sqrt(rho_c l^3 / (2 pi gamma_max)), l the shortest surface edge, "
                              "gamma_max = max(gamma_cm, gamma_cs, gamma_ms + (1 + a) gamma_actin)";
  std::vector<StepLimit> limits{StepLimit{
      "capillary_wave", capillary_wave_critical_step(cell_density_, shortest, gamma_max, implicit_viscosity_),
      cell_body_, -1, formula}};
  if (substrate_body_ >= 0 && params_.gamma_ms > 0.0) limits.push_back(substrate_tension_limit(state));
  return limits;
}

template <int dim>
double TensionTerm<dim>::top_face_area(const std::vector<Vec<dim>>& y, std::size_t f) const {
  const FaceCorners<dim> corners = face_corners<dim>(y, substrate_faces_[f]);
  double area = 0.0;
  for (int q = 0; q < points_per_face_; ++q) area += face_point<dim>(corners, params_.quadrature_order, q, geometry_).area.norm();
  return area;
}

template <int dim>
StepLimit TensionTerm<dim>::substrate_tension_limit(const SystemState<dim>& state) const {
  // gamma_ms |a| on the top faces is an explicit stiffness on the substrate's top nodes: for a
  // face of area |a_f| and shortest edge h_f, its normal stiffness gamma_ms int grad N_a . grad
  // N_b has the row sums sum_b |K_ab| <= 2 gamma_ms |a_f| / h_f^2 (a segment's exactly, a
  // rectangle's 4/3 of it), so by Gershgorin the largest eigenvalue of M^-1 K is at most
  // max_a (sum_f 2 gamma_ms |a_f| / h_f^2) / m_a, m_a the lumped mass of node a (exact for
  // a uniform string: 8 gamma / (rho h^2 h_z)). Additive: it adds to the substrate's own.
  const BodyState<dim>& substrate = state.bodies[substrate_body_];
  std::fill(top_row_sums_.begin(), top_row_sums_.end(), 0.0);
  for (std::size_t f = 0; f < substrate_faces_.size(); ++f) {
    const Face& face = substrate_faces_[f];
    const double edge = shortest_edge<dim>(substrate.x, face);
    const double row_sum = 2.0 * params_.gamma_ms * top_face_area(substrate.x, f) / (edge * edge);
    for (int a = 0; a < nodes_per_face; ++a) top_row_sums_[face[a]] += row_sum;
  }
  double largest = 0.0;
  for (const Face& face : substrate_faces_) {
    for (const int node : face) {
      if (substrate.mass[node] > 0.0) largest = std::max(largest, top_row_sums_[node] / substrate.mass[node]);
    }
  }
  StepLimit limit{"substrate_surface_tension", largest > 0.0 ? 2.0 / std::sqrt(largest) : std::numeric_limits<double>::infinity(),
                  substrate_body_, -1,
                  "2 / sqrt(max_a sum_f 2 gamma_ms |a_f| / (h_f^2 m_a)) over the substrate's top nodes (Gershgorin)"};
  limit.additive = true;
  return limit;
}

template <int dim>
TermEnergy TensionTerm<dim>::energy(const SystemState<dim>& state) const {
  check_state(state);
  update_locator(state);
  const std::vector<Vec<dim>>& x = state.bodies[cell_body_].x;
  return energy_from(state, [&](std::size_t f) { return cell_face(x, static_cast<int>(f), state.time, {}); });
}

template <int dim>
TermEvaluation TensionTerm<dim>::add_forces_and_evaluate(const SystemState<dim>& state, BodyForces<dim>& forces) {
  add_forces(state, forces);
  return {energy_from(state, [&](std::size_t f) { return face_energies_[f]; }), std::nullopt};
}

template <int dim>
template <typename FaceEnergy>
TermEnergy TensionTerm<dim>::energy_from(const SystemState<dim>& state, const FaceEnergy& face_energy) const {
  double stored = deterministic_sum(cell_faces_.size(), face_energy);
  if (substrate_body_ >= 0) {
    const std::vector<Vec<dim>>& y = state.bodies[substrate_body_].x;
    stored += params_.gamma_ms *
              deterministic_sum(substrate_faces_.size(), [&](std::size_t f) { return top_face_area(y, f); });
  }
  // The actin tension switching on lowers E by gamma_actin x covered area at fixed positions:
  // work done on the system by the switch, booked once at the first evaluation after it (the
  // positions there are the ones E_with - E_without is taken at, so the balance stays exact).
  const bool actin_on = params_.gamma_actin > 0.0 && state.time >= params_.actin_on_time;
  if (!switch_seen_) {
    switch_seen_ = true;
    actin_was_on_ = actin_on;
  } else if (!actin_was_on_ && actin_on) {
    actin_was_on_ = true;
    switch_work_ = -params_.gamma_actin * covered_area(state, true);
  }
  return {stored, 0.0, switch_work_ + frame_work_};
}

template <int dim>
typename TensionTerm<dim>::Footprint TensionTerm<dim>::footprint(const SystemState<dim>& state,
                                                                 const ActinFrame<dim>* next_frame) const {
  const std::vector<Vec<dim>>& x = state.bodies[cell_body_].x;
  Footprint total;
  for (std::size_t f = 0; f < cell_faces_.size(); ++f) {  // serial, in face order: deterministic
    FaceOutputs out;
    Footprint face;
    out.footprint = &face;
    out.next_frame = next_frame;
    cell_face(x, static_cast<int>(f), state.time, out);
    total.area += face.area;
    total.moment += face.moment;
    total.frame_change += face.frame_change;
  }
  return total;
}

template <int dim>
void TensionTerm<dim>::advance(const SystemState<dim>& state, double /*dt*/) {
  if (!(params_.actin_asymmetry > 0.0) || substrate_body_ < 0) return;
  check_state(state);
  update_locator(state);
  // The frame follows the footprint: its centroid and the radius of a disc (half-width in plane
  // strain) of its area, in the substrate's reference coordinates. No contact: it stays.
  const Footprint now = footprint(state, nullptr);
  if (!(now.area > 0.0)) return;
  ActinFrame<dim> next;
  next.turned = actin_frame_.turned || state.time >= params_.actin_turn_time;
  next.centre = now.moment / now.area;
  next.radius = dim == 3 ? std::sqrt(now.area / std::numbers::pi) : 0.5 * now.area;
  // E changes by this at fixed positions: the work of the active cell, booked as external work.
  frame_work_ += footprint(state, &next).frame_change;
  actin_frame_ = next;
}

template <int dim>
void TensionTerm<dim>::contact_weights(const SystemState<dim>& state, std::span<double> weights) const {
  require(weights.size() == cell_faces_.size(), "tension: contact_weights needs one entry per cell face");
  check_state(state);
  update_locator(state);
  const std::vector<Vec<dim>>& x = state.bodies[cell_body_].x;
  const int face_count = static_cast<int>(cell_faces_.size());
#pragma omp parallel for schedule(static) if (cell_faces_.size() > kFaceParallelThreshold)
  for (int f = 0; f < face_count; ++f) cell_face(x, f, state.time, {nullptr, nullptr, &weights[f], nullptr});
}

template <int dim>
double TensionTerm<dim>::covered_area(const SystemState<dim>& state, bool weighted_by_actin) const {
  check_state(state);
  if (substrate_body_ < 0) return 0.0;
  update_locator(state);
  const std::vector<Vec<dim>>& x = state.bodies[cell_body_].x;
  return deterministic_sum(cell_faces_.size(), [&](std::size_t f) {
    double covered = 0.0;
    FaceOutputs out;
    (weighted_by_actin ? out.actin_covered : out.covered) = &covered;
    cell_face(x, static_cast<int>(f), state.time, out);
    return covered;
  });
}

template <int dim>
std::vector<double> TensionTerm<dim>::contact_weights(const SystemState<dim>& state) const {
  std::vector<double> weights(cell_faces_.size(), 0.0);
  contact_weights(state, weights);
  return weights;
}

template <int dim>
std::vector<double> TensionTerm<dim>::node_gaps(const SystemState<dim>& state) const {
  const std::vector<Vec<dim>>& x = state.bodies[cell_body_].x;
  std::vector<double> gaps(x.size(), std::numeric_limits<double>::infinity());
  if (substrate_body_ < 0) return gaps;
  check_state(state);
  update_locator(state);
  for (const Face& face : cell_faces_) {
    for (const int node : face) {
      if (!std::isinf(gaps[node]) || !std::isfinite(x[node][dim - 1])) continue;
      const auto foot = locator_.locate(x[node]);
      if (foot.face >= 0) gaps[node] = x[node][dim - 1] - foot.height;
    }
  }
  return gaps;
}

template <int dim>
double TensionTerm<dim>::gap(const SystemState<dim>& state, const Vec<dim>& point) const {
  if (substrate_body_ < 0) return std::numeric_limits<double>::infinity();
  check_state(state);
  update_locator(state);
  const auto foot = locator_.locate(point);
  return foot.face >= 0 ? point[dim - 1] - foot.height : std::numeric_limits<double>::infinity();
}

template class TopSurfaceLocator<2>;
template class TopSurfaceLocator<3>;
template <int dim>
TermStateArrays TensionTerm<dim>::internal_state() const {
  TermStateArrays arrays{{"actin_switch", {switch_seen_ ? 1.0 : 0.0, actin_was_on_ ? 1.0 : 0.0, switch_work_}}};
  if (params_.actin_asymmetry > 0.0) {
    std::vector<double> frame(actin_frame_.centre.data(), actin_frame_.centre.data() + dim);
    frame.push_back(actin_frame_.radius);
    frame.push_back(frame_work_);
    frame.push_back(actin_frame_.turned ? 1.0 : 0.0);
    arrays.emplace_back("actin_frame", std::move(frame));
  }
  return arrays;
}

template <int dim>
void TensionTerm<dim>::restore_internal_state(const TermStateArrays& arrays) {
  const std::vector<double>* values = find_state_array(arrays, "actin_switch");
  require(values != nullptr, "tension: no actin_switch state to restore");
  require(values->size() == 3, "tension: actin_switch state needs 3 values");
  switch_seen_ = (*values)[0] != 0.0;
  actin_was_on_ = (*values)[1] != 0.0;
  switch_work_ = (*values)[2];
  if (params_.actin_asymmetry > 0.0) {
    const std::vector<double>* frame = find_state_array(arrays, "actin_frame");
    // dim + 2 values: a checkpoint from before turning cells (never turned).
    require(frame != nullptr && (frame->size() == dim + 2 || frame->size() == dim + 3),
            "tension: a polarised actin tension needs its actin_frame state");
    for (int d = 0; d < dim; ++d) actin_frame_.centre[d] = (*frame)[d];
    actin_frame_.radius = (*frame)[dim];
    frame_work_ = (*frame)[dim + 1];
    actin_frame_.turned = frame->size() == dim + 3 && (*frame)[dim + 2] != 0.0;
  }
}

template class TensionTerm<2>;
template class TensionTerm<3>;

}  // namespace cellspread
