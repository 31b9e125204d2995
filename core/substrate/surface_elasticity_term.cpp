#include "substrate/surface_elasticity_term.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace cellspread {

namespace {

/// Takes a literal so that a check on every call allocates nothing unless it fails.
void require(bool condition, const char* message) {
  if (!condition) throw std::invalid_argument(message);
}

template <int dim>
using Tangents = std::array<Vec<dim>, dim - 1>;

/// dN_a/dxi_alpha at a parent point: alpha = 0 is xi, 1 is eta.
template <int dim>
double shape_derivative(const FaceReferencePoint<dim>& p, int a, int alpha) {
  return alpha == 0 ? p.d_xi[a] : p.d_eta[a];
}

/// The parametric tangents g_alpha = sum_a dN_a/dxi_alpha x_a of a face at a parent point.
template <int dim>
Tangents<dim> tangents_of(const FaceCorners<dim>& corners, const FaceReferencePoint<dim>& p) {
  Tangents<dim> g;
  for (int alpha = 0; alpha < dim - 1; ++alpha) {
    g[alpha].setZero();
    for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) g[alpha] += shape_derivative<dim>(p, a, alpha) * corners[a];
  }
  return g;
}

template <int dim>
SurfaceTensor<dim> metric_of(const Tangents<dim>& g) {
  SurfaceTensor<dim> m;
  for (int alpha = 0; alpha < dim - 1; ++alpha) {
    for (int beta = 0; beta < dim - 1; ++beta) m(alpha, beta) = g[alpha].dot(g[beta]);
  }
  return m;
}

/// The unit normal from the tangents, outward for an outward face (fem/face.hpp's orientation).
template <int dim>
Vec<dim> unit_normal(const Tangents<dim>& g) {
  Vec<dim> n;
  if constexpr (dim == 2) {
    n = Vec<2>(g[0][1], -g[0][0]);
  } else {
    n = g[0].cross(g[1]);
  }
  const double length = n.norm();
  return length > 0.0 ? Vec<dim>(n / length) : Vec<dim>::Zero();
}

/// The largest eigenvalue of the (similar-to-symmetric, positive) 1x1 or 2x2 matrix A M.
template <int dim>
double largest_eigenvalue(const SurfaceTensor<dim>& c) {
  if constexpr (dim == 2) {
    return c(0, 0);
  } else {
    const double half_trace = 0.5 * c.trace();
    const double discriminant = std::max(0.0, half_trace * half_trace - c.determinant());
    return half_trace + std::sqrt(discriminant);
  }
}

template <int dim>
FaceCorners<dim> corners_of(const std::vector<Vec<dim>>& x, const typename Mesh<dim>::Face& face) {
  FaceCorners<dim> corners;
  for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) corners[a] = x[face[a]];
  return corners;
}

template <int dim>
double shortest_edge(const FaceCorners<dim>& corners) {
  if constexpr (dim == 2) {
    return (corners[1] - corners[0]).norm();
  } else {
    double shortest = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 4; ++a) shortest = std::min(shortest, (corners[(a + 1) % 4] - corners[a]).norm());
    return shortest;
  }
}

}  // namespace

void validate(const SurfaceElasticityParams& p) {
  require(std::isfinite(p.lame_lambda) && p.lame_lambda >= 0.0,
          "surface elasticity: lame_lambda must be finite and >= 0 N/m");
  require(std::isfinite(p.lame_mu) && p.lame_mu >= 0.0, "surface elasticity: lame_mu must be finite and >= 0 N/m");
  require(std::isfinite(p.viscosity) && p.viscosity >= 0.0,
          "surface elasticity: viscosity must be finite and >= 0 Pa s m");
  require(p.quadrature_order >= 1 && p.quadrature_order <= 4, "surface elasticity: quadrature_order must be 1 to 4");
}

template <int dim>
SurfaceTensor<dim> surface_green_lagrange(const SurfaceTensor<dim>& reference_metric_inverse,
                                          const SurfaceTensor<dim>& current_metric) {
  return 0.5 * (reference_metric_inverse * current_metric - SurfaceTensor<dim>::Identity());
}

template <int dim>
double gurtin_murdoch_energy(const SurfaceElasticityParams& p, const SurfaceTensor<dim>& strain) {
  const double trace = strain.trace();
  return 0.5 * p.lame_lambda * trace * trace + p.lame_mu * (strain * strain).trace();
}

template <int dim>
SurfaceTensor<dim> gurtin_murdoch_second_piola(const SurfaceElasticityParams& p,
                                               const SurfaceTensor<dim>& reference_metric_inverse,
                                               const SurfaceTensor<dim>& strain) {
  // E M0^-1 = M0^-1 (M - M0) M0^-1 / 2 is symmetric; symmetrise away the round-off.
  const SurfaceTensor<dim> contravariant_strain = strain * reference_metric_inverse;
  return p.lame_lambda * strain.trace() * reference_metric_inverse +
         p.lame_mu * (contravariant_strain + contravariant_strain.transpose());
}

template <int dim>
Eigen::Matrix<double, dim, dim> surface_rate_of_deformation(const Eigen::Matrix<double, dim, dim>& velocity_gradient,
                                                            const Vec<dim>& normal) {
  using Matrix = Eigen::Matrix<double, dim, dim>;
  const Matrix projection = Matrix::Identity() - normal * normal.transpose();
  return projection * (0.5 * (velocity_gradient + velocity_gradient.transpose())) * projection;
}

template <int dim>
Eigen::Matrix<double, dim, dim> surface_viscous_stress(double viscosity, const Eigen::Matrix<double, dim, dim>& rate) {
  return viscosity * rate;
}

template <int dim>
SurfaceElasticityTerm<dim>::SurfaceElasticityTerm(const SurfaceElasticityParams& params, int substrate_body,
                                                  const Mesh<dim>& substrate_reference, int cell_body,
                                                  std::vector<Face> cell_faces)
    : params_(params),
      substrate_body_(substrate_body),
      cell_body_(cell_body),
      points_per_face_(face_point_count<dim>(params.quadrature_order)) {
  validate(params_);
  const bool elastic_on = params_.lame_lambda > 0.0 || params_.lame_mu > 0.0;
  const bool viscous_on = params_.viscosity > 0.0;
  require(elastic_on || viscous_on,
          "surface elasticity: every constant is zero; build no term (default runs must not change)");
  if (elastic_on) {
    require(substrate_body_ >= 0, "surface elasticity: surface Lame constants need a substrate body");
    const auto top = substrate_reference.face_sets.find("top");
    require(top != substrate_reference.face_sets.end() && !top->second.empty(),
            "surface elasticity: the substrate has no \"top\" faces");
    top_faces_ = top->second;
    require(substrate_body_ != cell_body_ || !viscous_on, "surface elasticity: the cell and the substrate must differ");
    reference_points_.reserve(top_faces_.size() * static_cast<std::size_t>(points_per_face_));
    for (const Face& face : top_faces_) {
      for (const int node : face) {
        require(node >= 0 && node < substrate_reference.node_count(),
                "surface elasticity: a top face refers to a node outside the substrate mesh");
        max_top_node_ = std::max(max_top_node_, node);
      }
      const FaceCorners<dim> corners = corners_of<dim>(substrate_reference.nodes, face);
      for (int q = 0; q < points_per_face_; ++q) {
        const FaceReferencePoint<dim> p = face_reference_point<dim>(params_.quadrature_order, q);
        const SurfaceTensor<dim> metric = metric_of<dim>(tangents_of<dim>(corners, p));
        const double det = metric.determinant();
        require(det > 0.0, "surface elasticity: a top face is degenerate in the reference configuration");
        reference_points_.push_back({metric.inverse(), p.weight * std::sqrt(det)});
      }
    }
  }
  if (viscous_on) {
    require(cell_body_ >= 0, "surface elasticity: a surface viscosity needs the cell body");
    require(!cell_faces.empty(), "surface elasticity: a surface viscosity needs the cell's outer faces");
    cell_faces_ = std::move(cell_faces);
    for (const Face& face : cell_faces_) {
      for (const int node : face) {
        require(node >= 0, "surface elasticity: negative node index in a cell face");
        max_cell_node_ = std::max(max_cell_node_, node);
      }
    }
  }
}

template <int dim>
void SurfaceElasticityTerm<dim>::check_state(const SystemState<dim>& state) const {
  const int bodies = static_cast<int>(state.bodies.size());
  if (elastic()) {
    require(substrate_body_ < bodies, "surface elasticity: the state has no body at the substrate's index");
    require(max_top_node_ < static_cast<int>(state.bodies[substrate_body_].x.size()),
            "surface elasticity: a top face refers to a node beyond the substrate body");
  }
  if (viscous()) {
    require(cell_body_ < bodies, "surface elasticity: the state has no body at the cell's index");
    const BodyState<dim>& cell = state.bodies[cell_body_];
    require(max_cell_node_ < static_cast<int>(cell.x.size()) && cell.v.size() == cell.x.size(),
            "surface elasticity: a cell face refers to a node beyond the cell body (or v is not sized like x)");
  }
}

template <int dim>
double SurfaceElasticityTerm<dim>::elastic_face(const std::vector<Vec<dim>>& y, int f,
                                                FaceGradient<dim>* gradient) const {
  const FaceCorners<dim> corners = corners_of<dim>(y, top_faces_[f]);
  if (gradient) gradient->fill(Vec<dim>::Zero());
  double energy = 0.0;
  for (int q = 0; q < points_per_face_; ++q) {
    const FaceReferencePoint<dim> p = face_reference_point<dim>(params_.quadrature_order, q);
    const ReferencePoint& reference = reference_points_[static_cast<std::size_t>(f) * points_per_face_ + q];
    const Tangents<dim> g = tangents_of<dim>(corners, p);
    const SurfaceTensor<dim> strain = surface_green_lagrange<dim>(reference.metric_inverse, metric_of<dim>(g));
    energy += reference.weighted_area * gurtin_murdoch_energy<dim>(params_, strain);
    if (!gradient) continue;
    // dE/dx_a = w J0 S^{alpha beta} dN_a/dxi_alpha g_beta.
    const SurfaceTensor<dim> stress = gurtin_murdoch_second_piola<dim>(params_, reference.metric_inverse, strain);
    for (int a = 0; a < nodes_per_face; ++a) {
      for (int alpha = 0; alpha < dim - 1; ++alpha) {
        const double coefficient = reference.weighted_area * shape_derivative<dim>(p, a, alpha);
        for (int beta = 0; beta < dim - 1; ++beta) (*gradient)[a] += coefficient * stress(alpha, beta) * g[beta];
      }
    }
  }
  return energy;
}

template <int dim>
double SurfaceElasticityTerm<dim>::viscous_face(const std::vector<Vec<dim>>& x, const std::vector<Vec<dim>>& v, int f,
                                                FaceGradient<dim>* force) const {
  using Matrix = Eigen::Matrix<double, dim, dim>;
  const Face& face = cell_faces_[f];
  const FaceCorners<dim> corners = corners_of<dim>(x, face);
  if (force) force->fill(Vec<dim>::Zero());
  double dissipation = 0.0;
  for (int q = 0; q < points_per_face_; ++q) {
    const FaceReferencePoint<dim> p = face_reference_point<dim>(params_.quadrature_order, q);
    const Tangents<dim> g = tangents_of<dim>(corners, p);
    const SurfaceTensor<dim> metric = metric_of<dim>(g);
    const double det = metric.determinant();
    if (!(det > 0.0)) continue;  // a collapsed face has no area to dissipate on
    const SurfaceTensor<dim> metric_inverse = metric.inverse();
    const double area = p.weight * std::sqrt(det);
    // grad_S N_a = dN_a/dxi_alpha M^{alpha beta} g_beta (Eq. 14 on the discrete surface).
    std::array<Vec<dim>, Mesh<dim>::nodes_per_face> surface_gradient;
    Matrix velocity_gradient = Matrix::Zero();
    for (int a = 0; a < nodes_per_face; ++a) {
      surface_gradient[a].setZero();
      for (int alpha = 0; alpha < dim - 1; ++alpha) {
        for (int beta = 0; beta < dim - 1; ++beta) {
          surface_gradient[a] += shape_derivative<dim>(p, a, alpha) * metric_inverse(alpha, beta) * g[beta];
        }
      }
      velocity_gradient += v[face[a]] * surface_gradient[a].transpose();
    }
    const Matrix rate = surface_rate_of_deformation<dim>(velocity_gradient, unit_normal<dim>(g));
    const Matrix stress = surface_viscous_stress<dim>(params_.viscosity, rate);
    dissipation += area * (stress.array() * rate.array()).sum();
    if (force) {
      for (int a = 0; a < nodes_per_face; ++a) (*force)[a] -= area * (stress * surface_gradient[a]);
    }
  }
  return dissipation;
}

template <int dim>
void SurfaceElasticityTerm<dim>::add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) {
  check_state(state);
  if (elastic()) {
    const std::vector<Vec<dim>>& y = state.bodies[substrate_body_].x;
    std::vector<Vec<dim>>& out = forces[substrate_body_];
    FaceGradient<dim> gradient;
    for (int f = 0; f < static_cast<int>(top_faces_.size()); ++f) {
      elastic_face(y, f, &gradient);
      for (int a = 0; a < nodes_per_face; ++a) out[top_faces_[f][a]] -= gradient[a];
    }
  }
  if (viscous()) {
    const BodyState<dim>& cell = state.bodies[cell_body_];
    std::vector<Vec<dim>>& out = forces[cell_body_];
    FaceGradient<dim> force;
    for (int f = 0; f < static_cast<int>(cell_faces_.size()); ++f) {
      viscous_face(cell.x, cell.v, f, &force);
      for (int a = 0; a < nodes_per_face; ++a) out[cell_faces_[f][a]] += force[a];
    }
  }
}

template <int dim>
template <class Limit>
std::pair<double, int> SurfaceElasticityTerm<dim>::smallest_step(const BodyState<dim>& body,
                                                                 const std::vector<Face>& faces,
                                                                 const Limit& limit) const {
  // Tributary current area of each node: a face's area shared equally among its corners.
  std::vector<double> tributary(body.x.size(), 0.0);
  for (const Face& face : faces) {
    const FaceCorners<dim> corners = corners_of<dim>(body.x, face);
    double area = 0.0;
    for (int q = 0; q < points_per_face_; ++q) area += face_point<dim>(corners, params_.quadrature_order, q).area.norm();
    for (const int node : face) tributary[node] += area / nodes_per_face;
  }
  double smallest = std::numeric_limits<double>::infinity();
  int binding = -1;
  for (int f = 0; f < static_cast<int>(faces.size()); ++f) {
    double density = std::numeric_limits<double>::infinity();  // rho_A, kg/m^2 (kg/m per metre in 2D)
    for (const int node : faces[f]) {
      if (tributary[node] > 0.0) density = std::min(density, body.mass[node] / tributary[node]);
    }
    const double h = shortest_edge<dim>(corners_of<dim>(body.x, faces[f]));
    if (!std::isfinite(density) || !(h > 0.0)) continue;
    const double dt = limit(f, density, h);
    if (dt < smallest) {
      smallest = dt;
      binding = f;
    }
  }
  return {smallest, binding};
}

template <int dim>
std::vector<StepLimit> SurfaceElasticityTerm<dim>::step_limits(const SystemState<dim>& state) const {
  check_state(state);
  std::vector<StepLimit> limits;
  const double lattice = std::sqrt(static_cast<double>(dim - 1));  // a square lattice's extra frequency
  if (elastic()) {
    const BodyState<dim>& substrate = state.bodies[substrate_body_];
    const double small_strain_modulus = params_.lame_lambda + 2.0 * params_.lame_mu;
    const auto elastic_limit = [&](int f, double density, double h) {
      // The SVK tangent stiffness along the face's largest stretch, relative to small strain.
      const FaceCorners<dim> corners = corners_of<dim>(substrate.x, top_faces_[f]);
      double stiffening = 1.0;
      for (int q = 0; q < points_per_face_; ++q) {
        const FaceReferencePoint<dim> p = face_reference_point<dim>(params_.quadrature_order, q);
        const SurfaceTensor<dim> stretch = reference_points_[static_cast<std::size_t>(f) * points_per_face_ + q]
                                               .metric_inverse * metric_of<dim>(tangents_of<dim>(corners, p));
        stiffening = std::max(stiffening, 0.5 * (3.0 * largest_eigenvalue<dim>(stretch) - 1.0));
      }
      return h * std::sqrt(density / (small_strain_modulus * stiffening)) / lattice;
    };
    const auto [dt, face] = smallest_step(substrate, top_faces_, elastic_limit);
    limits.push_back(StepLimit{"surface_elastic_wave", dt, substrate_body_, face,
                               "min_f h_f sqrt(rho_A / ((lambda^S + 2 mu^S) s_f)) / sqrt(d - 1), h_f a face's shortest edge, rho_A its smallest "
                               "areal mass, s_f its SVK stiffening"});
  }
  if (viscous()) {
    const BodyState<dim>& cell = state.bodies[cell_body_];
    const auto viscous_limit = [&](int, double density, double h) {
      return density * h * h / (2.0 * (dim - 1) * params_.viscosity);
    };
    const auto [dt, face] = smallest_step(cell, cell_faces_, viscous_limit);
    limits.push_back(StepLimit{"surface_viscous", dt, cell_body_, face, "min_f rho_A h_f^2 / (2 (d - 1) mu_S)"});
  }
  return limits;
}

template <int dim>
TermEnergy SurfaceElasticityTerm<dim>::energy(const SystemState<dim>& state) const {
  check_state(state);
  TermEnergy energy;
  // Serial sums in face order: bitwise the same for any thread count.
  if (elastic()) {
    const std::vector<Vec<dim>>& y = state.bodies[substrate_body_].x;
    for (int f = 0; f < static_cast<int>(top_faces_.size()); ++f) energy.stored += elastic_face(y, f, nullptr);
  }
  if (viscous()) {
    const BodyState<dim>& cell = state.bodies[cell_body_];
    for (int f = 0; f < static_cast<int>(cell_faces_.size()); ++f) {
      energy.dissipation_rate += viscous_face(cell.x, cell.v, f, nullptr);
    }
  }
  return energy;
}

template SurfaceTensor<2> surface_green_lagrange<2>(const SurfaceTensor<2>&, const SurfaceTensor<2>&);
template SurfaceTensor<3> surface_green_lagrange<3>(const SurfaceTensor<3>&, const SurfaceTensor<3>&);
template double gurtin_murdoch_energy<2>(const SurfaceElasticityParams&, const SurfaceTensor<2>&);
template double gurtin_murdoch_energy<3>(const SurfaceElasticityParams&, const SurfaceTensor<3>&);
template SurfaceTensor<2> gurtin_murdoch_second_piola<2>(const SurfaceElasticityParams&, const SurfaceTensor<2>&,
                                                         const SurfaceTensor<2>&);
template SurfaceTensor<3> gurtin_murdoch_second_piola<3>(const SurfaceElasticityParams&, const SurfaceTensor<3>&,
                                                         const SurfaceTensor<3>&);
template Eigen::Matrix<double, 2, 2> surface_rate_of_deformation<2>(const Eigen::Matrix<double, 2, 2>&, const Vec<2>&);
template Eigen::Matrix<double, 3, 3> surface_rate_of_deformation<3>(const Eigen::Matrix<double, 3, 3>&, const Vec<3>&);
template Eigen::Matrix<double, 2, 2> surface_viscous_stress<2>(double, const Eigen::Matrix<double, 2, 2>&);
template Eigen::Matrix<double, 3, 3> surface_viscous_stress<3>(double, const Eigen::Matrix<double, 3, 3>&);
template class SurfaceElasticityTerm<2>;
template class SurfaceElasticityTerm<3>;

}  // namespace cellspread
