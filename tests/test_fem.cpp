// Q1 element, St. Venant-Kirchhoff and cell-fluid laws, and the two bulk force kernels:
// patch tests on distorted meshes, homogeneous finite deformation against the closed form,
// forces against finite differences of the energies, thread-count determinism, masses,
// rigid motions, hourglass control and the critical time steps.
#include "helpers/measurement.hpp"
#include "cell/fluid_kernel.hpp"
#include "cell/fluid_law.hpp"
#include "fem/nodal_block.hpp"
#include "fem/q1.hpp"
#include "helpers/jitter.hpp"
#include "helpers/operator_products.hpp"
#include "helpers/threads.hpp"
#include "mesh/generators.hpp"
#include "mesh/quality.hpp"
#include "substrate/elastic_kernel.hpp"
#include "substrate/svk_law.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

namespace cellspread {
namespace {

using fixtures::record_measurement;

using fixtures::jittered;
using fixtures::random_field;
using fixtures::with_threads;

using Dimensions = ::testing::Types<std::integral_constant<int, 2>, std::integral_constant<int, 3>>;

struct ElementName {
  template <typename T>
  static std::string GetName(int) {
    return T::value == 2 ? "quad4" : "hex8";
  }
};

// The paper's substrate (Sec. 3.1: E = 220 kPa, nu = 0.493) and cell (kappa = 2.2e8 Pa,
// mu = 1e-2 Pa s), both at rho = 1e3 kg/m^3.
const SvkMaterial paper_substrate_material = svk_from_young_poisson(220e3, 0.493);
constexpr CellFluid paper_cell_fluid{2.2e8, 1.0e-2};
constexpr double paper_density = 1.0e3;

constexpr double patch_side = 2.0e-6;  // m: the patches are cell-sized, not unit, to keep SI honest

template <int dim>
using Tensor = Eigen::Matrix<double, dim, dim>;


/// A structured patch of cells^dim Q1 elements on [0, side]^dim + offset, interior nodes moved
/// at random by up to `distortion` element sizes per axis (boundary nodes stay on the grid, so
/// the boundary faces are exact squares/segments).
template <int dim>
struct Patch {
  Mesh<dim> mesh;
  int cells;
  double spacing;
  std::vector<bool> on_boundary;
  std::vector<std::array<int, dim>> grid_index;
};

template <int dim>
Patch<dim> distorted_patch(int cells, double distortion, unsigned seed) {
  Patch<dim> patch;
  patch.cells = cells;
  patch.spacing = patch_side / cells;
  const int per_axis = cells + 1;
  const int node_count = dim == 2 ? per_axis * per_axis : per_axis * per_axis * per_axis;
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> jitter(-distortion, distortion);
  Vec<dim> offset;
  for (int d = 0; d < dim; ++d) offset[d] = 0.7e-6 * (d + 1);  // away from the origin on purpose
  for (int n = 0; n < node_count; ++n) {
    std::array<int, dim> index{};
    int rest = n;
    bool boundary = false;
    for (int d = 0; d < dim; ++d) {
      index[d] = rest % per_axis;
      rest /= per_axis;
      boundary = boundary || index[d] == 0 || index[d] == cells;
    }
    Vec<dim> position;
    for (int d = 0; d < dim; ++d) position[d] = offset[d] + index[d] * patch.spacing;
    if (!boundary) {
      for (int d = 0; d < dim; ++d) position[d] += jitter(random) * patch.spacing;
    }
    patch.mesh.nodes.push_back(position);
    patch.on_boundary.push_back(boundary);
    patch.grid_index.push_back(index);
  }
  const int element_count = dim == 2 ? cells * cells : cells * cells * cells;
  for (int e = 0; e < element_count; ++e) {
    std::array<int, dim> base{};
    int rest = e;
    for (int d = 0; d < dim; ++d) {
      base[d] = rest % cells;
      rest /= cells;
    }
    typename Mesh<dim>::Element element{};
    for (int a = 0; a < Mesh<dim>::nodes_per_element; ++a) {
      const auto corner = reference_corner<dim>(a);
      int node = 0;
      int stride = 1;
      for (int d = 0; d < dim; ++d) {
        node += (base[d] + corner[d]) * stride;
        stride *= per_axis;
      }
      element[a] = node;
    }
    patch.mesh.elements.push_back(element);
  }
  return patch;
}

template <int dim>
std::vector<Vec<dim>> affine_map(const std::vector<Vec<dim>>& X, const Tensor<dim>& F, const Vec<dim>& shift) {
  std::vector<Vec<dim>> x(X.size());
  for (std::size_t n = 0; n < X.size(); ++n) x[n] = F * X[n] + shift;
  return x;
}

/// Largest difference between the closed-form nodal blocks of an operator A (diagonal and
/// off-diagonal entries, fem/nodal_block.hpp) and A's own entries at each node, probed column by
/// column (apply(w, f) writes f = -A w), over the largest diagonal entry.
template <int dim, typename Apply>
double relative_block_error(const std::vector<Vec<dim>>& diagonal, const std::vector<Vec<dim>>& off_diagonal,
                            Apply&& apply) {
  const std::size_t n = diagonal.size();
  std::vector<Vec<dim>> unit(n, Vec<dim>::Zero()), column(n);
  double largest = 0.0;
  double worst = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto block = SymmetricBlock<dim>{diagonal[i], off_diagonal[i]}.matrix();
    if constexpr (dim == 2) worst = std::max(worst, std::abs(off_diagonal[i][1]));  // the unused slot stays 0
    for (int d = 0; d < dim; ++d) {
      unit[i][d] = 1.0;
      apply(unit, column);
      unit[i][d] = 0.0;
      const Vec<dim> probed = -column[i];  // A_(i., id)
      largest = std::max(largest, probed[d]);
      worst = std::max(worst, (block.col(d) - probed).cwiseAbs().maxCoeff());
    }
  }
  return worst / largest;
}

template <int dim>
Tensor<dim> finite_deformation() {
  Tensor<dim> F;
  if constexpr (dim == 2) {
    F << 1.25, 0.30, -0.10, 0.85;
  } else {
    F << 1.20, 0.25, -0.05, 0.10, 0.90, 0.15, -0.20, 0.05, 1.10;
  }
  return F;
}

template <int dim>
Tensor<dim> rotation(double angle) {
  if constexpr (dim == 2) {
    return Eigen::Rotation2Dd(angle).toRotationMatrix();
  } else {
    return Eigen::AngleAxisd(angle, Vec<3>(1.0, -2.0, 0.5).normalized()).toRotationMatrix();
  }
}

template <int dim>
double max_norm(const std::vector<Vec<dim>>& values, const std::vector<bool>& mask, bool wanted) {
  double largest = 0.0;
  for (std::size_t n = 0; n < values.size(); ++n) {
    if (mask[n] == wanted) largest = std::max(largest, values[n].norm());
  }
  return largest;
}

template <int dim>
double max_norm(const std::vector<Vec<dim>>& values) {
  double largest = 0.0;
  for (const auto& value : values) largest = std::max(largest, value.norm());
  return largest;
}

/// -(exact traction resultants) at the nodes of a patch under the constant first Piola stress
/// P: each boundary face (a square/segment of the grid) gives every one of its nodes
/// P N A / 2^(dim-1). The internal force of a node is minus the load that holds it.
template <int dim>
std::vector<Vec<dim>> minus_traction_resultants(const Patch<dim>& patch, const Tensor<dim>& P) {
  std::vector<Vec<dim>> expected(patch.mesh.nodes.size(), Vec<dim>::Zero());
  const double face_area = std::pow(patch.spacing, dim - 1);
  for (const auto& element : patch.mesh.elements) {
    for (int d = 0; d < dim; ++d) {
      for (int side = 0; side < 2; ++side) {
        std::vector<int> face;
        for (int a = 0; a < Mesh<dim>::nodes_per_element; ++a) {
          if (reference_corner<dim>(a)[d] == side) face.push_back(element[a]);
        }
        const bool on_outer_plane = std::all_of(face.begin(), face.end(), [&](int node) {
          return patch.grid_index[node][d] == (side == 0 ? 0 : patch.cells);
        });
        if (!on_outer_plane) continue;
        const Vec<dim> normal = Vec<dim>::Unit(d) * (side == 0 ? -1.0 : 1.0);
        const Vec<dim> share = P * normal * (face_area / static_cast<double>(face.size()));
        for (int node : face) expected[node] -= share;
      }
    }
  }
  return expected;
}

template <int dim>
std::vector<Vec<dim>> forces_of(SvkKernel<dim>& kernel, const std::vector<Vec<dim>>& x) {
  std::vector<Vec<dim>> f(x.size(), Vec<dim>::Constant(12345.0));  // garbage: must be overwritten
  kernel.internal_forces(x, f);
  return f;
}

template <int dim>
std::vector<Vec<dim>> forces_of(CellFluidKernel<dim>& kernel, const std::vector<Vec<dim>>& x,
                                const std::vector<Vec<dim>>& v) {
  std::vector<Vec<dim>> f(x.size(), Vec<dim>::Constant(12345.0));
  kernel.internal_forces(x, v, f);
  return f;
}

template <int dim>
Mesh<dim> paper_ball() {
  Vec<dim> center = Vec<dim>::Zero();
  center[dim - 1] = 10e-6;
  return make_ball<dim>({5e-6, 10, 5, 0.358, 1.0}, center);
}

template <int dim>
Mesh<dim> paper_substrate() {
  return make_substrate<dim>({20e-6, 4.75e-6, 18, 9, 3, 0.428, 1.0});
}

// ------------------------------------------------------------------------------------------
// The element

template <typename T>
class FemQ1 : public ::testing::Test {};
TYPED_TEST_SUITE(FemQ1, Dimensions, ElementName);

TYPED_TEST(FemQ1, ShapeFunctionsInterpolateAndPartitionUnity) {
  constexpr int dim = TypeParam::value;
  using Element = Q1<dim>;
  for (int a = 0; a < Element::node_count; ++a) {
    // The VTK corner order of the mesh module.
    for (int d = 0; d < dim; ++d) EXPECT_EQ(Element::corner(a)[d], 2.0 * reference_corner<dim>(a)[d] - 1.0);
    const auto at_corner = Element::shape_functions(Element::corner(a));
    for (int b = 0; b < Element::node_count; ++b) EXPECT_EQ(at_corner[b], a == b ? 1.0 : 0.0);
  }
  const Vec<dim> xi = Vec<dim>::LinSpaced(-0.3, 0.6);
  EXPECT_NEAR(Element::shape_functions(xi).sum(), 1.0, 1e-15);
  EXPECT_LT(Element::reference_gradients(xi).rowwise().sum().norm(), 1e-15);
  // Reference gradients against central differences (exact for a multilinear N up to round-off).
  const double step = 1e-6;
  for (int d = 0; d < dim; ++d) {
    const Vec<dim> shift = step * Vec<dim>::Unit(d);
    const typename Element::NodalValues difference =
        (Element::shape_functions(xi + shift) - Element::shape_functions(xi - shift)) / (2 * step);
    EXPECT_LT((difference.transpose() - Element::reference_gradients(xi).row(d)).norm(), 1e-9);
  }
}

TYPED_TEST(FemQ1, GaussRuleAndMonomialBasis) {
  constexpr int dim = TypeParam::value;
  using Element = Q1<dim>;
  // The rule integrates xi_0^2 xi_1^2 (degree 2 per axis) exactly: (2/3)^2 2^(dim-2).
  double volume = 0.0;
  double moment = 0.0;
  for (int q = 0; q < Element::gauss_point_count; ++q) {
    const Vec<dim> xi = Element::gauss_point(q);
    volume += Element::gauss_weight;
    moment += Element::gauss_weight * xi[0] * xi[0] * xi[1] * xi[1];
  }
  EXPECT_DOUBLE_EQ(volume, std::pow(2.0, dim));
  EXPECT_NEAR(moment, 4.0 / 9.0 * std::pow(2.0, dim - 2), 1e-15);
  // Monomials are orthogonal at the corners; N_a = 2^-dim sum_k psi_k(a) psi_k(xi).
  const Vec<dim> xi = Vec<dim>::LinSpaced(0.2, -0.7);
  int hourglass_modes = 0;
  for (int k = 0; k < Element::mode_count; ++k) {
    hourglass_modes += Element::is_hourglass_mode(k) ? 1 : 0;
    for (int m = 0; m < Element::mode_count; ++m) {
      int sum = 0;
      for (int a = 0; a < Element::node_count; ++a) sum += Element::monomial_sign(k, a) * Element::monomial_sign(m, a);
      EXPECT_EQ(sum, k == m ? Element::node_count : 0);
    }
  }
  EXPECT_EQ(hourglass_modes, dim == 2 ? 1 : 4);
  for (int a = 0; a < Element::node_count; ++a) {
    double from_modes = 0.0;
    for (int k = 0; k < Element::mode_count; ++k) {
      double psi = 1.0;
      for (int d = 0; d < dim; ++d) psi *= (k & (1 << d)) ? xi[d] : 1.0;
      from_modes += Element::monomial_sign(k, a) * psi;
    }
    EXPECT_NEAR(from_modes / Element::node_count, Element::shape_functions(xi)[a], 1e-15);
  }
}

TYPED_TEST(FemQ1, JacobianOfAffineElementIsItsMatrix) {
  constexpr int dim = TypeParam::value;
  using Element = Q1<dim>;
  const Tensor<dim> A = finite_deformation<dim>();
  typename Element::NodalVectors corners;
  for (int a = 0; a < Element::node_count; ++a) corners.col(a) = A * Element::corner(a) + Vec<dim>::Constant(3.0);
  const Vec<dim> xi = Vec<dim>::LinSpaced(-0.5, 0.4);
  EXPECT_LT((Element::jacobian(corners, Element::reference_gradients(xi)) - A).norm(), 1e-14);
}

// ------------------------------------------------------------------------------------------
// Materials

TEST(MaterialSvk, LameConstantsOfThePaperSubstrate) {
  // Eq. 47-48 with E = 220 kPa, nu = 0.493.
  const double E = 220e3;
  const double nu = 0.493;
  EXPECT_NEAR(paper_substrate_material.lambda, nu * E / ((1 + nu) * (1 - 2 * nu)), 1e-9);
  EXPECT_NEAR(paper_substrate_material.mu, E / (2 * (1 + nu)), 1e-9);
  EXPECT_NEAR(paper_substrate_material.mu, 73677.1, 0.1);
  EXPECT_THROW(svk_from_young_poisson(E, 0.5), std::invalid_argument);
  EXPECT_THROW(svk_from_young_poisson(-1.0, 0.3), std::invalid_argument);
}

TEST(MaterialSvk, StressIsEnergyDerivative) {
  // S = dW/dE (Eq. 30-31) by central differences over the symmetric strain, 3D and plane strain.
  const SvkMaterial material{3.0e6, 1.0e5};
  Tensor<3> E;
  E << 0.03, 0.01, -0.02, 0.01, -0.04, 0.005, -0.02, 0.005, 0.02;
  const Tensor<3> S = second_piola_kirchhoff<3>(material, E);
  const double step = 1e-7;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      Tensor<3> bump = Tensor<3>::Zero();
      bump(i, j) += 0.5 * step;
      bump(j, i) += 0.5 * step;  // symmetric perturbation: dW = S : bump
      const double derivative =
          (svk_energy_density<3>(material, E + bump) - svk_energy_density<3>(material, E - bump)) / (2 * step);
      EXPECT_NEAR(derivative, S(i, j), 1e-6 * S.norm());
    }
  }
  const Tensor<2> in_plane = E.topLeftCorner<2, 2>();
  const Tensor<2> S2 = second_piola_kirchhoff<2>(material, in_plane);
  EXPECT_NEAR(S2(0, 0), material.lambda * in_plane.trace() + 2 * material.mu * in_plane(0, 0), 1e-9);
  EXPECT_NEAR(svk_energy_density<2>(material, in_plane),
              0.5 * material.lambda * std::pow(in_plane.trace(), 2) + material.mu * in_plane.squaredNorm(), 1e-9);
}

TEST(MaterialNeoHookean, StressIsEnergyDerivativeAndLinearisesToSvk) {
  SvkMaterial material = paper_substrate_material;
  material.law = substrate_law_index("neo_hookean");
  Tensor<3> F;
  F << 1.10, 0.05, -0.02, 0.01, 0.85, 0.04, -0.03, 0.02, 1.05;
  const Tensor<3> P = neo_hookean_first_piola<3>(material, F);
  // P = dW/dF by central differences, each component: truncation (step^2 ~ 1e-14 of W'') and
  // round-off (1e-16 W / step ~ 1e-9 relative) well inside 1e-6 of |P|.
  const double step = 1e-7;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      Tensor<3> bump = Tensor<3>::Zero();
      bump(i, j) = step;
      const double derivative = (neo_hookean_energy_density<3>(material, F + bump) -
                                 neo_hookean_energy_density<3>(material, F - bump)) / (2 * step);
      EXPECT_NEAR(derivative, P(i, j), 1e-6 * P.norm());
    }
  }
  // Plane strain: the 2x2 block with F_33 = 1 is the 3D law's value.
  Tensor<3> planar = Tensor<3>::Identity();
  planar.topLeftCorner<2, 2>() = F.topLeftCorner<2, 2>();
  EXPECT_NEAR(neo_hookean_energy_density<2>(material, Tensor<2>(F.topLeftCorner<2, 2>())),
              neo_hookean_energy_density<3>(material, planar), 1e-12 * neo_hookean_energy_density<3>(material, planar));
  EXPECT_EQ(neo_hookean_energy_density<3>(material, Tensor<3>::Identity()), 0.0);
  // First order in the strain it is Eq. 31: for F = I + t G the two stresses differ by O(t^2),
  // so their difference over the stress falls 10x when t falls 10x (ratio 0.1 +- 0.01).
  Tensor<3> G;
  G << 0.3, 0.2, -0.1, 0.0, -0.5, 0.4, 0.1, 0.2, 0.6;
  double previous = 0.0;
  for (const double t : {1e-3, 1e-4}) {
    const Tensor<3> Ft = Tensor<3>::Identity() + t * G;
    const Tensor<3> Psvk = Ft * second_piola_kirchhoff<3>(material, Tensor<3>(0.5 * (Ft.transpose() * Ft - Tensor<3>::Identity())));
    const double relative = (neo_hookean_first_piola<3>(material, Ft) - Psvk).norm() / Psvk.norm();
    if (previous > 0.0) {
      EXPECT_NEAR(relative / previous, 0.1, 0.01);
    }
    previous = relative;
  }
}

TEST(MaterialNeoHookean, NoCompressiveLimitPointWhereSvkHasOne) {
  // Uniaxial stretch s along z, lateral stretches held at 1 (a layer pressed flat): SVK's
  // nominal stress P_zz = (lambda + 2 mu) s (s^2 - 1) / 2 peaks in magnitude at s = 1/sqrt(3),
  // 2 / (3 sqrt(3)) / 2 = 0.19245 (lambda + 2 mu), and falls beyond (the collapse of substrate I's
  // elements); the neo-Hookean P_zz = mu (s - 1/s) + lambda ln(s) / s grows without bound.
  SvkMaterial neo = paper_substrate_material;
  neo.law = substrate_law_index("neo_hookean");
  const double modulus = paper_substrate_material.lambda + 2 * paper_substrate_material.mu;
  const auto svk_pzz = [&](double s) {
    Tensor<3> F = Tensor<3>::Identity();
    F(2, 2) = s;
    return (F * second_piola_kirchhoff<3>(paper_substrate_material, Tensor<3>(0.5 * (F.transpose() * F - Tensor<3>::Identity()))))(2, 2);
  };
  const auto neo_pzz = [&](double s) {
    Tensor<3> F = Tensor<3>::Identity();
    F(2, 2) = s;
    return neo_hookean_first_piola<3>(neo, F)(2, 2);
  };
  const double peak = 1.0 / std::sqrt(3.0);
  EXPECT_NEAR(-svk_pzz(peak) / modulus, 1.0 / (3.0 * std::sqrt(3.0)), 1e-12);  // closed form, round-off
  EXPECT_LT(-svk_pzz(0.3), -svk_pzz(peak));  // past the peak: softer
  double previous = 0.0;
  for (double s = 0.95; s > 0.05; s -= 0.05) {
    EXPECT_GT(-neo_pzz(s), previous) << s;  // monotone
    previous = -neo_pzz(s);
  }
  EXPECT_GT(-neo_pzz(0.1), 4.0 * -svk_pzz(peak));
}

TEST(MaterialCellFluid, VolumetricEnergyIsThePotentialOfKappaLnJ) {
  const double kappa = paper_cell_fluid.bulk_modulus;
  EXPECT_EQ(volumetric_energy_density(kappa, 1.0), 0.0);
  for (double J : {0.7, 0.999, 1.001, 1.4}) {
    EXPECT_GT(volumetric_energy_density(kappa, J), 0.0);
    // dU/dJ = kappa ln J.
    const double step = 1e-7;
    const double derivative =
        (volumetric_energy_density(kappa, J + step) - volumetric_energy_density(kappa, J - step)) / (2 * step);
    EXPECT_NEAR(derivative, kappa * std::log(J), 1e-6 * kappa * std::abs(std::log(J)));
  }
  // Per current volume: sigma = (1/J) dU(det F)/dF F^T = kappa ln J 1, by differences over F.
  const Tensor<3> F = finite_deformation<3>();
  const double J = F.determinant();
  Tensor<3> dU_dF;
  const double step = 1e-7;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      Tensor<3> plus = F;
      Tensor<3> minus = F;
      plus(i, j) += step;
      minus(i, j) -= step;
      dU_dF(i, j) = (volumetric_energy_density(kappa, plus.determinant()) -
                     volumetric_energy_density(kappa, minus.determinant())) / (2 * step);
    }
  }
  const Tensor<3> sigma = dU_dF * F.transpose() / J;
  EXPECT_LT((sigma - kappa * std::log(J) * Tensor<3>::Identity()).norm(), 1e-6 * kappa * std::abs(std::log(J)));
}

TEST(MaterialCellFluid, CauchyStressAndDissipation) {
  Tensor<3> d;
  d << 1.0, 2.0, 0.5, 2.0, -3.0, 0.0, 0.5, 0.0, 2.0;
  const double J = 1.02;
  const Tensor<3> sigma = cell_fluid_cauchy<3>(paper_cell_fluid, J, d);
  const Tensor<3> expected = paper_cell_fluid.bulk_modulus * std::log(J) * Tensor<3>::Identity() +
                             2 * paper_cell_fluid.viscosity * d;
  EXPECT_LT((sigma - expected).norm(), 1e-15 * expected.norm());
  EXPECT_DOUBLE_EQ(viscous_dissipation_density<3>(paper_cell_fluid.viscosity, d),
                   2 * paper_cell_fluid.viscosity * (d.array() * d.array()).sum());
}

// ------------------------------------------------------------------------------------------
// Patch tests on distorted meshes

template <typename T>
class FemPatch : public ::testing::Test {};
TYPED_TEST_SUITE(FemPatch, Dimensions, ElementName);

/// Patch sizes: quad4 3x3; hex8 2x2x2 (one interior node) and 3x3x3 (eight).
template <int dim>
std::vector<int> patch_sizes() {
  return dim == 2 ? std::vector<int>{3} : std::vector<int>{2, 3};
}

TYPED_TEST(FemPatch, SvkLinearDisplacementGivesNoInteriorForce) {
  constexpr int dim = TypeParam::value;
  for (int cells : patch_sizes<dim>()) {
    const auto patch = distorted_patch<dim>(cells, 0.25, 7u + cells);
    ASSERT_GT(mesh_quality(patch.mesh).min_scaled_jacobian, 0.3);
    SvkKernel<dim> kernel(patch.mesh, paper_substrate_material);
    Tensor<dim> small_gradient;  // displacement gradient ~1e-3: small strain
    small_gradient.setRandom();
    const std::vector<Tensor<dim>> fields{Tensor<dim>::Identity() + 1e-3 * small_gradient, finite_deformation<dim>()};
    for (const auto& F : fields) {
      const auto x = affine_map<dim>(patch.mesh.nodes, F, Vec<dim>::Constant(0.3e-6));
      const auto f = forces_of(kernel, x);
      const double boundary = max_norm<dim>(f, patch.on_boundary, true);
      const double interior = max_norm<dim>(f, patch.on_boundary, false);
      ASSERT_GT(boundary, 0.0);
      EXPECT_LT(interior / boundary, 1e-10) << cells << " cells, |F - I| = " << (F - Tensor<dim>::Identity()).norm();
      std::string name("interior_over_boundary_cells_");
      name.append(std::to_string(cells)).append(F.isApprox(finite_deformation<dim>()) ? "_finite" : "_small");
      record_measurement(name, interior / boundary);
    }
  }
}

TYPED_TEST(FemPatch, FluidLinearVelocityGivesNoInteriorOrHourglassForce) {
  constexpr int dim = TypeParam::value;
  for (int cells : patch_sizes<dim>()) {
    const auto patch = distorted_patch<dim>(cells, 0.25, 11u + cells);
    Tensor<dim> L;  // 1/s
    L.setRandom();
    L *= 1e3;
    const Vec<dim> v0 = Vec<dim>::Constant(1e-3);
    // Both terms together (J_bar = det F in every element, kappa ln J dominates), and the
    // viscous term alone (kappa = 0) so its own round-off is measured at its own scale.
    for (const CellFluid& fluid : {paper_cell_fluid, CellFluid{0.0, paper_cell_fluid.viscosity}}) {
      CellFluidKernel<dim> kernel(patch.mesh, fluid);
      const auto x = affine_map<dim>(patch.mesh.nodes, finite_deformation<dim>(), Vec<dim>::Constant(-0.2e-6));
      std::vector<Vec<dim>> v(x.size());
      for (std::size_t n = 0; n < x.size(); ++n) v[n] = v0 + L * x[n];
      const auto f = forces_of(kernel, x, v);
      const double boundary = max_norm<dim>(f, patch.on_boundary, true);
      const double interior = max_norm<dim>(f, patch.on_boundary, false);
      ASSERT_GT(boundary, 0.0);
      EXPECT_LT(interior / boundary, 1e-10) << cells << " cells, kappa = " << fluid.bulk_modulus;
      std::string name("interior_over_boundary_cells_");
      name.append(std::to_string(cells)).append(fluid.bulk_modulus > 0.0 ? "_kappa_mu" : "_mu_only");
      record_measurement(name, interior / boundary);
      std::vector<Vec<dim>> hourglass(x.size());
      kernel.hourglass_forces(x, v, hourglass);
      // Against the viscous force scale mu |L| h^(dim-1) of one element.
      const double viscous_scale = fluid.viscosity * L.norm() * std::pow(patch.spacing, dim - 1);
      EXPECT_LT(max_norm<dim>(hourglass) / viscous_scale, 1e-10) << cells << " cells";
      record_measurement(std::string("hourglass_over_viscous_cells_").append(std::to_string(cells)),
                         max_norm<dim>(hourglass) / viscous_scale);
    }
  }
}

TYPED_TEST(FemPatch, SvkHomogeneousFiniteStretchMatchesClosedForm) {
  constexpr int dim = TypeParam::value;
  const Tensor<dim> F = finite_deformation<dim>();
  const Tensor<dim> E = 0.5 * (F.transpose() * F - Tensor<dim>::Identity());
  const SvkMaterial& material = paper_substrate_material;
  const Tensor<dim> S_expected = material.lambda * E.trace() * Tensor<dim>::Identity() + 2 * material.mu * E;
  const Tensor<dim> P = F * S_expected;
  // One undistorted element (cells = 1) and a distorted patch.
  for (int cells : {1, 3}) {
    const auto patch = distorted_patch<dim>(cells, 0.25, 5u);
    SvkKernel<dim> kernel(patch.mesh, material);
    const auto x = affine_map<dim>(patch.mesh.nodes, F, Vec<dim>::Constant(1e-6));
    for (int e = 0; e < kernel.element_count(); ++e) {
      for (int q = 0; q < Q1<dim>::gauss_point_count; ++q) {
        EXPECT_LT((kernel.deformation_gradient(x, e, q) - F).norm(), 1e-14);
        EXPECT_LT((kernel.second_piola_kirchhoff_stress(x, e, q) - S_expected).norm(), 1e-12 * S_expected.norm());
      }
    }
    const auto f = forces_of(kernel, x);
    const auto expected = minus_traction_resultants(patch, P);
    double error = 0.0;
    for (std::size_t n = 0; n < f.size(); ++n) error = std::max(error, (f[n] - expected[n]).norm());
    EXPECT_LT(error / max_norm<dim>(expected), 1e-12) << cells << " cells";
    record_measurement(std::string("force_vs_traction_cells_").append(std::to_string(cells)), error / max_norm<dim>(expected));
    const double volume = std::pow(patch_side, dim);
    EXPECT_NEAR(kernel.stored_energy(x), svk_energy_density<dim>(material, E) * volume,
                1e-12 * svk_energy_density<dim>(material, E) * volume);
  }
}

TYPED_TEST(FemPatch, NeoHookeanHomogeneousFiniteStretchMatchesClosedForm) {
  constexpr int dim = TypeParam::value;
  const Tensor<dim> F = finite_deformation<dim>();
  SvkMaterial material = paper_substrate_material;
  material.law = substrate_law_index("neo_hookean");
  const Tensor<dim> P = neo_hookean_first_piola<dim>(material, F);
  const auto patch = distorted_patch<dim>(3, 0.25, 5u);
  SvkKernel<dim> kernel(patch.mesh, material);
  const auto x = affine_map<dim>(patch.mesh.nodes, F, Vec<dim>::Constant(1e-6));
  for (int e = 0; e < kernel.element_count(); ++e) {
    // S = F^-1 P at every point of a homogeneous field: round-off of the Gauss-point gradients.
    EXPECT_LT((kernel.second_piola_kirchhoff_stress(x, e, 0) - F.inverse() * P).norm(), 1e-12 * P.norm());
  }
  const auto f = forces_of(kernel, x);
  const auto expected = minus_traction_resultants(patch, P);
  double error = 0.0;
  for (std::size_t n = 0; n < f.size(); ++n) error = std::max(error, (f[n] - expected[n]).norm());
  EXPECT_LT(error / max_norm<dim>(expected), 1e-12);  // interior forces cancel to round-off, as for SVK
  const double volume = std::pow(patch_side, dim);
  EXPECT_NEAR(kernel.stored_energy(x), neo_hookean_energy_density<dim>(material, F) * volume,
              1e-12 * neo_hookean_energy_density<dim>(material, F) * volume);
}

TYPED_TEST(FemPatch, SvkRigidRotationGivesNoForce) {
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(3, 0.25, 3u);
  SvkKernel<dim> kernel(patch.mesh, paper_substrate_material);
  const auto x = affine_map<dim>(patch.mesh.nodes, rotation<dim>(0.9), Vec<dim>::Constant(5e-6));
  const auto f = forces_of(kernel, x);
  // Force of a unit strain on one face: (lambda + 2 mu) h^(dim-1).
  const double unit_strain_force =
      (paper_substrate_material.lambda + 2 * paper_substrate_material.mu) * std::pow(patch.spacing, dim - 1);
  EXPECT_LT(max_norm<dim>(f) / unit_strain_force, 1e-13);
  record_measurement("force_over_unit_strain_force", max_norm<dim>(f) / unit_strain_force);
  EXPECT_LT(kernel.stored_energy(x), 1e-26 * unit_strain_force * patch_side);
}

TYPED_TEST(FemPatch, FluidRigidMotionDissipatesNothing) {
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(3, 0.25, 4u);
  CellFluidKernel<dim> kernel(patch.mesh, paper_cell_fluid);
  const auto x = affine_map<dim>(patch.mesh.nodes, rotation<dim>(0.4), Vec<dim>::Constant(1e-6));
  Tensor<dim> spin = Tensor<dim>::Zero();  // skew: v = w x (x - c) + v0
  spin(0, 1) = -2e3;
  spin(1, 0) = 2e3;
  std::vector<Vec<dim>> v(x.size());
  for (std::size_t n = 0; n < x.size(); ++n) v[n] = spin * x[n] + Vec<dim>::Constant(0.01);
  const double scale = paper_cell_fluid.viscosity * std::pow(2e3, 2) * std::pow(patch_side, dim);
  EXPECT_LT(std::abs(kernel.dissipation_rate(x, v)) / scale, 1e-20);
}

// ------------------------------------------------------------------------------------------
// Forces against the energies (central differences)

template <typename T>
class FemEnergy : public ::testing::Test {};
TYPED_TEST_SUITE(FemEnergy, Dimensions, ElementName);

/// max_n |f_n + dPi/dx_n| / max_n |f_n| with dPi/dx by central differences of step h.
template <int dim, typename Energy>
double force_energy_mismatch(const std::vector<Vec<dim>>& x, const std::vector<Vec<dim>>& f, double step,
                             Energy&& energy) {
  double mismatch = 0.0;
  std::vector<Vec<dim>> probe = x;
  for (std::size_t n = 0; n < x.size(); ++n) {
    for (int d = 0; d < dim; ++d) {
      probe[n][d] = x[n][d] + step;
      const double plus = energy(probe);
      probe[n][d] = x[n][d] - step;
      const double minus = energy(probe);
      probe[n][d] = x[n][d];
      mismatch = std::max(mismatch, std::abs(f[n][d] + (plus - minus) / (2 * step)));
    }
  }
  return mismatch / max_norm<dim>(f);
}

TYPED_TEST(FemEnergy, SvkForcesAreMinusStoredEnergyGradient) {
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(3, 0.25, 21u);
  SvkKernel<dim> kernel(patch.mesh, paper_substrate_material);
  // Every node moved at random by up to 8% of an element: strains ~0.1, no symmetry left.
  const auto x = jittered<dim>(affine_map<dim>(patch.mesh.nodes, finite_deformation<dim>(), Vec<dim>::Zero()),
                               0.08 * patch.spacing, 22u);
  const auto f = forces_of(kernel, x);
  const double mismatch = force_energy_mismatch<dim>(x, f, 1e-5 * patch.spacing,
                                                     [&](const std::vector<Vec<dim>>& y) { return kernel.stored_energy(y); });
  EXPECT_LT(mismatch, 1e-6);
  record_measurement("relative_mismatch", mismatch);
}

TYPED_TEST(FemEnergy, NeoHookeanForcesAreMinusStoredEnergyGradient) {
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(3, 0.25, 21u);
  SvkMaterial material = paper_substrate_material;
  material.law = substrate_law_index("neo_hookean");
  SvkKernel<dim> kernel(patch.mesh, material);
  const auto x = jittered<dim>(affine_map<dim>(patch.mesh.nodes, finite_deformation<dim>(), Vec<dim>::Zero()),
                               0.08 * patch.spacing, 22u);
  std::vector<Vec<dim>> f(x.size());
  const double energy = kernel.internal_forces_and_energy(x, f);
  EXPECT_EQ(energy, kernel.stored_energy(x));  // the fused pass's energy is bit for bit the energy pass's
  // The tolerance of the SVK test: central differences at 1e-5 of an element.
  const double mismatch = force_energy_mismatch<dim>(x, f, 1e-5 * patch.spacing,
                                                     [&](const std::vector<Vec<dim>>& y) { return kernel.stored_energy(y); });
  EXPECT_LT(mismatch, 1e-6);
  record_measurement("relative_mismatch", mismatch);
}

TYPED_TEST(FemEnergy, FluidVolumetricForcesAreMinusVolumetricEnergyGradient) {
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(3, 0.25, 31u);
  CellFluidKernel<dim> kernel(patch.mesh, CellFluid{paper_cell_fluid.bulk_modulus, 0.0});
  const auto x = jittered<dim>(patch.mesh.nodes, 0.08 * patch.spacing, 32u);
  const auto v = random_field<dim>(x.size(), 1.0, 33u);
  const auto f = forces_of(kernel, x, v);  // mu = 0: v must not matter
  const double mismatch = force_energy_mismatch<dim>(x, f, 1e-5 * patch.spacing,
                                                     [&](const std::vector<Vec<dim>>& y) { return kernel.volumetric_energy(y); });
  EXPECT_LT(mismatch, 1e-6);
  record_measurement("relative_mismatch", mismatch);
}

TYPED_TEST(FemEnergy, FluidPowerBalance) {
  // kappa = 0: the work rate of the internal forces is minus the dissipation (viscous plus
  // hourglass), on a distorted, randomly moving patch.
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(3, 0.25, 41u);
  CellFluidKernel<dim> kernel(patch.mesh, CellFluid{0.0, paper_cell_fluid.viscosity});
  const auto x = jittered<dim>(patch.mesh.nodes, 0.1 * patch.spacing, 42u);
  const auto v = random_field<dim>(x.size(), 0.01, 43u);
  const auto f = forces_of(kernel, x, v);
  double power = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) power += f[n].dot(v[n]);
  const double dissipation = kernel.dissipation_rate(x, v);
  EXPECT_GT(dissipation, 0.0);
  EXPECT_NEAR(-power, dissipation, 1e-12 * dissipation);
  record_measurement("power_balance_error", std::abs(-power - dissipation) / dissipation);
}

TYPED_TEST(FemEnergy, FluidViscousPartsSplitAndTheirDiagonalIsExact) {
  // The implicit-viscosity (IMEX) split: volumetric + viscous = all forces, the viscous part is
  // linear in v (f(2v) = 2 f(v)), prepare_viscous_operator's diagonal is that of C = -df_visc/dv,
  // probed column by column with unit velocities on a distorted, deformed patch, and the
  // prepared operator equals the full pass.
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(2, 0.25, 51u);
  CellFluidKernel<dim> kernel(patch.mesh, paper_cell_fluid);
  const auto x = jittered<dim>(patch.mesh.nodes, 0.1 * patch.spacing, 52u);
  const auto v = random_field<dim>(x.size(), 0.01, 53u);
  const std::size_t n = x.size();
  std::vector<Vec<dim>> all(n), volumetric(n), viscous(n), doubled(n), twice_v(n);
  kernel.internal_forces(x, v, all);
  (void)kernel.internal_forces_and_energy(x, v, volumetric, FluidForceParts::volumetric);
  kernel.viscous_forces(x, v, viscous);
  double scale = 0.0;
  double split_error = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    scale = std::max(scale, all[i].cwiseAbs().maxCoeff());
    split_error = std::max(split_error, (volumetric[i] + viscous[i] - all[i]).cwiseAbs().maxCoeff());
    twice_v[i] = 2.0 * v[i];
  }
  kernel.viscous_forces(x, twice_v, doubled);
  double linearity_error = 0.0;
  double viscous_scale = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    viscous_scale = std::max(viscous_scale, viscous[i].cwiseAbs().maxCoeff());
    linearity_error = std::max(linearity_error, (doubled[i] - 2.0 * viscous[i]).cwiseAbs().maxCoeff());
  }
  // Round-off: the passes regroup the same sums (a few ulps of the largest force).
  EXPECT_LT(split_error, 1e-12 * scale);
  EXPECT_LT(linearity_error, 1e-12 * viscous_scale);

  std::vector<Vec<dim>> diagonal(n), unit(n, Vec<dim>::Zero()), column(n);
  kernel.prepare_viscous_operator(x, diagonal);
  // The prepared (cached-geometry) operator against the full pass.
  std::vector<Vec<dim>> prepared(n);
  kernel.viscous_forces_prepared(v, prepared);
  double prepared_error = 0.0;
  for (std::size_t i = 0; i < n; ++i) prepared_error = std::max(prepared_error, (prepared[i] - viscous[i]).cwiseAbs().maxCoeff());
  EXPECT_LT(prepared_error, 1e-12 * viscous_scale);  // same sums regrouped: round-off
  record_measurement("prepared_error", prepared_error / viscous_scale);
  double largest = 0.0;
  double worst = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < dim; ++d) {
      unit[i][d] = 1.0;
      kernel.viscous_forces(x, unit, column);
      unit[i][d] = 0.0;
      const double probed = -column[i][d];  // C_(id,id) = -df_id / dv_id
      EXPECT_GT(probed, 0.0);
      largest = std::max(largest, probed);
      worst = std::max(worst, std::abs(diagonal[i][d] - probed));
    }
  }
  EXPECT_LT(worst, 1e-12 * largest);  // closed form against the operator: round-off only
  record_measurement("diagonal_error", worst / largest);
}

TYPED_TEST(FemEnergy, FluidBulkTangentIsTheVolumetricForcesDerivative) {
  // The implicit bulk's operator (prepare_viscous_operator with a bulk weight w_K): its bulk
  // part -w_K K w must be w_K times the directional derivative of the volumetric forces along
  // w. At the reference positions of a distorted patch (J_bar = 1, ln J_bar = 0) the pressure
  // vanishes, so the geometric part kappa ln J dB that K leaves out is exactly zero and the
  // material tangent is the whole derivative. Then: the full prepared operator is the viscous
  // one plus the bulk part, and its diagonal is exact.
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(2, 0.25, 61u);
  CellFluidKernel<dim> kernel(patch.mesh, paper_cell_fluid);
  const std::vector<Vec<dim>> x = patch.mesh.nodes;
  const auto w = random_field<dim>(x.size(), 1.0, 62u);
  const std::size_t n = x.size();
  const double weight = 1.0e-9;  // s: theta dt of the fast settings' steps
  std::vector<Vec<dim>> diagonal(n), bulk(n), viscous(n), combined(n), plus(n), minus(n), shifted(n);
  kernel.prepare_viscous_operator(x, diagonal);
  kernel.viscous_forces_prepared(w, viscous);
  kernel.bulk_forces_prepared(w, bulk);
  for (const Vec<dim>& value : bulk) EXPECT_TRUE(value.isZero(0.0));  // no bulk weight: zeros
  kernel.prepare_viscous_operator(x, diagonal, weight);
  kernel.bulk_forces_prepared(w, bulk);
  kernel.viscous_forces_prepared(w, combined);
  // Central difference of the volumetric forces along w, step 1e-4 of the patch spacing.
  const double epsilon = 1.0e-4 * patch.spacing;
  for (const double sign : {1.0, -1.0}) {
    for (std::size_t i = 0; i < n; ++i) shifted[i] = x[i] + sign * epsilon * w[i];
    const std::vector<Vec<dim>> zero(n, Vec<dim>::Zero());
    (void)kernel.internal_forces_and_energy(shifted, zero, sign > 0.0 ? plus : minus, FluidForceParts::volumetric);
  }
  double scale = 0.0;
  double tangent_error = 0.0;
  double split_error = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec<dim> derivative = (plus[i] - minus[i]) / (2.0 * epsilon);  // d f_vol / dx . w = -K w
    scale = std::max(scale, derivative.cwiseAbs().maxCoeff());
    tangent_error = std::max(tangent_error, (bulk[i] / weight - derivative).cwiseAbs().maxCoeff());
    split_error = std::max(split_error, (combined[i] - viscous[i] - bulk[i]).cwiseAbs().maxCoeff());
  }
  ASSERT_GT(scale, 0.0);
  // Central differences err by (epsilon |w| / h)^2 ~ 1e-8 relative (ln J is smooth); round-off
  // in the difference of forces of size kappa h^2 is 1e-16 / 1e-4 = 1e-12 relative.
  EXPECT_LT(tangent_error, 1e-6 * scale);
  record_measurement("bulk_tangent_error", tangent_error / scale);
  double combined_scale = 0.0;
  for (const Vec<dim>& value : combined) combined_scale = std::max(combined_scale, value.cwiseAbs().maxCoeff());
  EXPECT_LT(split_error, 1e-12 * combined_scale);  // the same sums regrouped: round-off
  // The nodal blocks of C + w_K K (the nodal-block preconditioner's) against the operator's
  // columns; asking for the off-diagonals leaves the diagonal bit for bit the same.
  std::vector<Vec<dim>> block_diagonal(n), off_diagonal(n);
  kernel.prepare_viscous_operator(x, block_diagonal, weight, off_diagonal);
  EXPECT_EQ(block_diagonal, diagonal);
  const double block_error = relative_block_error<dim>(
      diagonal, off_diagonal, [&](const std::vector<Vec<dim>>& unit, std::vector<Vec<dim>>& column) {
        kernel.viscous_forces_prepared(unit, column);
      });
  EXPECT_LT(block_error, 1e-12);  // closed form against the operator: round-off only
  record_measurement("bulk_block_error", block_error);
}

TYPED_TEST(FemEnergy, VolumetricOperatorIsTheLambdaForcesDerivative) {
  // The implicit substrate bulk's operator (SvkKernel::prepare_volumetric_operator), for each law:
  // -w_K K_lambda w must be w_K times the directional derivative along w of the lambda part of the
  // forces, f_lambda = f(lambda, mu) - f(0, mu) (both kernels on the same patch). At a rigidly
  // rotated and shifted distorted patch E = 0 and ln J = 0, so the geometric part that K_lambda
  // leaves out (lambda tr(E) grad N . grad N for SVK, -lambda ln J F^-T dF^T F^-T for
  // neo-Hookean) is exactly zero and the operator is the whole derivative; F = R != I checks that
  // the operator is formed in the current configuration. Then: K_lambda is symmetric,
  // w . K_lambda w >= 0, and the diagonal is exact.
  for (const std::string_view law : substrate_law_names()) {
  SCOPED_TRACE(std::string(law));
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(2, 0.25, 71u);
  SvkMaterial material = paper_substrate_material;
  material.law = substrate_law_index(law);
  SvkMaterial no_lambda = material;
  no_lambda.lambda = 0.0;
  SvkKernel<dim> kernel(patch.mesh, material);
  SvkKernel<dim> shear_only(patch.mesh, no_lambda);
  Tensor<dim> rotation;
  if constexpr (dim == 2) {
    rotation = Eigen::Rotation2Dd(0.7).toRotationMatrix();
  } else {
    rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, 2.0).normalized()).toRotationMatrix();
  }
  const std::vector<Vec<dim>> x = affine_map<dim>(patch.mesh.nodes, rotation, Vec<dim>::Constant(0.3 * patch.spacing));
  const auto w = random_field<dim>(x.size(), 1.0, 72u);
  const auto u = random_field<dim>(x.size(), 1.0, 73u);
  const std::size_t n = x.size();
  const double weight = 1.0e-8;  // s: theta dt of the fast settings' steps
  std::vector<Vec<dim>> diagonal(n), k_w(n), k_u(n), shifted(n), all(n), shear(n);
  kernel.prepare_volumetric_operator(x, weight, diagonal);
  kernel.volumetric_forces_prepared(w, k_w);
  kernel.volumetric_forces_prepared(u, k_u);
  // Central difference of f_lambda along w, step 1e-4 of the patch spacing.
  const double epsilon = 1.0e-4 * patch.spacing;
  std::vector<Vec<dim>> derivative(n, Vec<dim>::Zero());
  for (const double sign : {1.0, -1.0}) {
    for (std::size_t i = 0; i < n; ++i) shifted[i] = x[i] + sign * epsilon * w[i];
    kernel.internal_forces(shifted, all);
    shear_only.internal_forces(shifted, shear);
    for (std::size_t i = 0; i < n; ++i) derivative[i] += sign * (all[i] - shear[i]) / (2.0 * epsilon);
  }
  double scale = 0.0;
  double tangent_error = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    scale = std::max(scale, derivative[i].cwiseAbs().maxCoeff());
    tangent_error = std::max(tangent_error, (k_w[i] / weight - derivative[i]).cwiseAbs().maxCoeff());
  }
  ASSERT_GT(scale, 0.0);
  // f_lambda is smooth in x (cubic for SVK): central differences err by (epsilon |w| / h)^2 ~ 1e-8 relative; the
  // difference of forces of size (lambda + 2 mu) h^(dim-1) over 2 epsilon loses 1e-16 / 1e-4 to round-off.
  EXPECT_LT(tangent_error, 1e-6 * scale);
  record_measurement("volumetric_tangent_error_" + std::string(law), tangent_error / scale);
  // Symmetric and positive semidefinite: u . K w = w . K u, w . K w >= 0 (f = -w_K K w).
  const fixtures::OperatorProducts products = fixtures::operator_products<dim>(u, w, k_u, k_w);
  EXPECT_NEAR(products.u_k_w, products.w_k_u, 1e-12 * products.magnitude);  // the same products summed in another order: round-off
  EXPECT_LT(products.w_k_w, 0.0);  // -w_K w . K w < 0 for a w that changes volumes
  // The nodal blocks of w_K K_lambda against the operator's columns; asking for the
  // off-diagonals leaves the diagonal bit for bit the same.
  std::vector<Vec<dim>> block_diagonal(n), off_diagonal(n);
  kernel.prepare_volumetric_operator(x, weight, block_diagonal, off_diagonal);
  EXPECT_EQ(block_diagonal, diagonal);
  const double block_error = relative_block_error<dim>(
      diagonal, off_diagonal, [&](const std::vector<Vec<dim>>& unit, std::vector<Vec<dim>>& column) {
        kernel.volumetric_forces_prepared(unit, column);
      });
  EXPECT_LT(block_error, 1e-12);  // closed form against the operator: round-off only
  record_measurement("volumetric_block_error_" + std::string(law), block_error);
  }
}

TEST(KernelInput, VolumetricOperatorNeedsPositiveLambda) {
  // The operator is the lambda part's tangent: lambda <= 0 (nu <= 0) is refused, either law is
  // taken, and applying it before it is prepared is a logic error.
  const auto patch = distorted_patch<3>(1, 0.0, 81u);
  std::vector<Vec<3>> diagonal(patch.mesh.nodes.size()), f(patch.mesh.nodes.size());
  SvkKernel<3> unprepared(patch.mesh, paper_substrate_material);
  EXPECT_THROW(unprepared.volumetric_forces_prepared(patch.mesh.nodes, f), std::logic_error);
  SvkMaterial neo_hookean = paper_substrate_material;
  neo_hookean.law = substrate_law_index("neo_hookean");
  SvkKernel<3> other_law(patch.mesh, neo_hookean);
  EXPECT_NO_THROW(other_law.prepare_volumetric_operator(patch.mesh.nodes, 1e-8, diagonal));
  SvkKernel<3> no_lambda(patch.mesh, svk_from_young_poisson(220e3, 0.0));
  EXPECT_THROW(no_lambda.prepare_volumetric_operator(patch.mesh.nodes, 1e-8, diagonal), std::invalid_argument);
  SvkKernel<3> kernel(patch.mesh, paper_substrate_material);
  EXPECT_THROW(kernel.prepare_volumetric_operator(patch.mesh.nodes, -1.0, diagonal), std::invalid_argument);
}

TEST(NodalBlock, InverseAndRestrictionOfASymmetricPositiveDefiniteBlock) {
  // The nodal-block preconditioner's algebra (fem/nodal_block.hpp): the closed-form inverse of a
  // random symmetric positive definite block times the block is the identity, and the block
  // restricted to a node's free components maps a residual that is zero on the fixed ones to a
  // correction that is zero there, and on the free ones solves the free rows.
  std::mt19937 random(91u);
  std::uniform_real_distribution<double> entry(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Matrix3d root;
    for (int i = 0; i < 9; ++i) root(i / 3, i % 3) = entry(random);
    const Eigen::Matrix3d product = root * root.transpose() + 0.1 * Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d spd = 0.5 * (product + product.transpose());  // symmetric to the bit
    const SymmetricBlock<3> block{spd.diagonal(), Vec<3>(spd(0, 1), spd(0, 2), spd(1, 2))};
    EXPECT_EQ(block.matrix(), spd);  // the layout, exactly
    const SymmetricBlock<3> inverse = block.inverse();
    // cond(spd) <= ~100 here: the identity to 1e-13, a few hundred ulps.
    EXPECT_LT((inverse.matrix() * spd - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-13);
    const Vec<3> r(entry(random), entry(random), entry(random));
    EXPECT_LT((inverse.apply(r) - inverse.matrix() * r).cwiseAbs().maxCoeff(), 1e-15);
    // Component 1 fixed (free mask 0b101): r_1 = 0 gives z_1 = 0, and z solves rows 0 and 2.
    const Vec<3> r_free(r[0], 0.0, r[2]);
    const Vec<3> z = block.restricted_to(0b101u).inverse().apply(r_free);
    EXPECT_EQ(z[1], 0.0);
    const Eigen::Vector2d free_rows(spd(0, 0) * z[0] + spd(0, 2) * z[2], spd(2, 0) * z[0] + spd(2, 2) * z[2]);
    EXPECT_LT((free_rows - Eigen::Vector2d(r[0], r[2])).cwiseAbs().maxCoeff(), 1e-13 * (1.0 + r.norm()));
    // All fixed: the identity, so the zero residual stays zero.
    EXPECT_EQ(block.restricted_to(0u).inverse().apply(Vec<3>::Zero()), Vec<3>::Zero());
  }
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Matrix2d root;
    for (int i = 0; i < 4; ++i) root(i / 2, i % 2) = entry(random);
    const Eigen::Matrix2d product = root * root.transpose() + 0.1 * Eigen::Matrix2d::Identity();
    const Eigen::Matrix2d spd = 0.5 * (product + product.transpose());  // symmetric to the bit
    const SymmetricBlock<2> block{spd.diagonal(), Vec<2>(spd(0, 1), 0.0)};
    const SymmetricBlock<2> inverse = block.inverse();
    EXPECT_LT((inverse.matrix() * spd - Eigen::Matrix2d::Identity()).cwiseAbs().maxCoeff(), 1e-13);
    EXPECT_EQ(inverse.off[1], 0.0);  // the unused slot stays 0
    const Vec<2> z = block.restricted_to(0b01u).inverse().apply(Vec<2>(1.0, 0.0));
    EXPECT_EQ(z[1], 0.0);
    EXPECT_NEAR(z[0], 1.0 / spd(0, 0), 1e-15 / spd(0, 0));
  }
}

// ------------------------------------------------------------------------------------------
// Kernel properties on the paper's meshes

template <typename T>
class KernelDeterminism : public ::testing::Test {};
TYPED_TEST_SUITE(KernelDeterminism, Dimensions, ElementName);

/// compute() on a team of one, two and three threads: its three results in that order.
template <typename Compute>
auto on_one_two_and_three_threads(Compute&& compute) {
  std::vector<decltype(compute())> results;
  for (const int threads : {1, 2, 3}) results.push_back(with_threads(threads, compute));
  return results;
}

template <int dim>
bool bitwise_equal(const std::vector<Vec<dim>>& a, const std::vector<Vec<dim>>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec<dim>)) == 0;
}

TYPED_TEST(KernelDeterminism, ForcesAreBitwiseEqualForOneAndTwoThreads) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> substrate = paper_substrate<dim>();
  SvkKernel<dim> svk(substrate, paper_substrate_material);
  const auto xs = jittered<dim>(substrate.nodes, 0.05e-6, 51u);
  const auto svk_one = with_threads(1, [&] { return forces_of(svk, xs); });
  const auto svk_two = with_threads(2, [&] { return forces_of(svk, xs); });
  EXPECT_TRUE(bitwise_equal<dim>(svk_one, svk_two));
  const double energy_one = with_threads(1, [&] { return svk.stored_energy(xs); });
  const double energy_two = with_threads(2, [&] { return svk.stored_energy(xs); });
  EXPECT_EQ(energy_one, energy_two);

  const Mesh<dim> cell = paper_ball<dim>();
  CellFluidKernel<dim> fluid(cell, paper_cell_fluid);
  const auto xc = jittered<dim>(cell.nodes, 0.02e-6, 52u);
  const auto vc = random_field<dim>(xc.size(), 1e-3, 53u);
  const auto fluid_one = with_threads(1, [&] { return forces_of(fluid, xc, vc); });
  const auto fluid_two = with_threads(2, [&] { return forces_of(fluid, xc, vc); });
  EXPECT_TRUE(bitwise_equal<dim>(fluid_one, fluid_two));
  const auto steps_one = with_threads(1, [&] { return fluid.critical_time_step(xc, vc, paper_density); });
  const auto steps_two = with_threads(2, [&] { return fluid.critical_time_step(xc, vc, paper_density); });
  EXPECT_EQ(steps_one.acoustic.time_step, steps_two.acoustic.time_step);
  EXPECT_EQ(steps_one.acoustic.element, steps_two.acoustic.element);
}

// The owner-computes partition (util/thread_partition.hpp) computes the elements on the border
// of two parts twice and gathers each node from its part's own slots: the implicit operator's
// diagonal, its apply and its bulk part, and the fused pass's energies, must be the same bits for
// any team (3 threads: a partition of three parts on this 2-core machine, still one per thread).
TYPED_TEST(KernelDeterminism, ImplicitOperatorIsBitwiseEqualForOneTwoAndThreeThreads) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> cell = paper_ball<dim>();
  CellFluidKernel<dim> fluid(cell, paper_cell_fluid);
  const auto x = jittered<dim>(cell.nodes, 0.02e-6, 54u);
  const auto w = random_field<dim>(x.size(), 1e-3, 55u);
  struct Results {
    std::vector<Vec<dim>> diagonal, apply, bulk, forces;
    double volumetric_energy, dissipation_rate;
  };
  const auto results = on_one_two_and_three_threads([&] {
    Results r{std::vector<Vec<dim>>(x.size()), std::vector<Vec<dim>>(x.size()), std::vector<Vec<dim>>(x.size()),
              std::vector<Vec<dim>>(x.size()), 0.0, 0.0};
    fluid.prepare_viscous_operator(x, r.diagonal, 1e-9);
    fluid.viscous_forces_prepared(w, r.apply);
    fluid.bulk_forces_prepared(w, r.bulk);
    const FluidEvaluation evaluation = fluid.internal_forces_and_energy(x, w, r.forces);
    r.volumetric_energy = evaluation.volumetric_energy;
    r.dissipation_rate = evaluation.dissipation_rate;
    return r;
  });
  for (std::size_t k = 1; k < results.size(); ++k) {
    EXPECT_TRUE(bitwise_equal<dim>(results[0].diagonal, results[k].diagonal)) << k + 1 << " threads";
    EXPECT_TRUE(bitwise_equal<dim>(results[0].apply, results[k].apply)) << k + 1 << " threads";
    EXPECT_TRUE(bitwise_equal<dim>(results[0].bulk, results[k].bulk)) << k + 1 << " threads";
    EXPECT_TRUE(bitwise_equal<dim>(results[0].forces, results[k].forces)) << k + 1 << " threads";
    EXPECT_EQ(results[0].volumetric_energy, results[k].volumetric_energy) << k + 1 << " threads";
    EXPECT_EQ(results[0].dissipation_rate, results[k].dissipation_rate) << k + 1 << " threads";
  }
  // A changed team rebuilds the partition (above 512 elements: the 3D ball) and discards the
  // prepared operator.
  const int prepared_parts = with_threads(3, [&] { return fluid.thread_partition().threads; });
  const int new_parts = with_threads(2, [&] { return fluid.thread_partition().threads; });
  std::vector<Vec<dim>> unused(x.size());
  const auto apply = [&] {
    fluid.viscous_forces_prepared(w, unused);
    return 0;
  };
  if (new_parts != prepared_parts) {
    EXPECT_THROW(with_threads(1, apply), std::logic_error);
  } else {
    EXPECT_NO_THROW(with_threads(1, apply));
  }
}

// The substrate's batched kernels (four elements side by side, util/simd.hpp) on a partition of
// one, two and three parts: the parts' element lists, and so their batches and unused lanes,
// differ, while every node's sum runs over the same elements in the same order. Forces, the
// stored energy, and the implicit bulk operator's diagonal and apply must be the same bits.
TYPED_TEST(KernelDeterminism, SubstrateBatchesAreBitwiseEqualForOneTwoAndThreeThreads) {
  constexpr int dim = TypeParam::value;
  const Mesh<dim> substrate = paper_substrate<dim>();
  SvkKernel<dim> svk(substrate, paper_substrate_material);
  const auto x = jittered<dim>(substrate.nodes, 0.05e-6, 56u);
  const auto w = random_field<dim>(x.size(), 1e-3, 57u);
  struct Results {
    std::vector<Vec<dim>> forces, diagonal, apply;
    double fused_energy, energy;
  };
  const auto results = on_one_two_and_three_threads([&] {
    Results r{std::vector<Vec<dim>>(x.size()), std::vector<Vec<dim>>(x.size()), std::vector<Vec<dim>>(x.size()),
              0.0, 0.0};
    r.fused_energy = svk.internal_forces_and_energy(x, r.forces);
    r.energy = svk.stored_energy(x);
    svk.prepare_volumetric_operator(x, 1e-8, r.diagonal);
    svk.volumetric_forces_prepared(w, r.apply);
    return r;
  });
  for (std::size_t k = 0; k < results.size(); ++k) {
    EXPECT_EQ(results[k].fused_energy, results[k].energy) << k + 1 << " threads";  // the same function
    EXPECT_TRUE(bitwise_equal<dim>(results[0].forces, results[k].forces)) << k + 1 << " threads";
    EXPECT_TRUE(bitwise_equal<dim>(results[0].diagonal, results[k].diagonal)) << k + 1 << " threads";
    EXPECT_TRUE(bitwise_equal<dim>(results[0].apply, results[k].apply)) << k + 1 << " threads";
    EXPECT_EQ(results[0].energy, results[k].energy) << k + 1 << " threads";
  }
}

template <typename T>
class KernelMass : public ::testing::Test {};
TYPED_TEST_SUITE(KernelMass, Dimensions, ElementName);

TYPED_TEST(KernelMass, LumpedMassesSumToDensityTimesVolume) {
  constexpr int dim = TypeParam::value;
  const double density = paper_density;
  for (const Mesh<dim>& mesh : {paper_ball<dim>(), paper_substrate<dim>(), distorted_patch<dim>(3, 0.25, 61u).mesh}) {
    const double volume = mesh_quality(mesh).total_volume;
    SvkKernel<dim> svk(mesh, paper_substrate_material);
    CellFluidKernel<dim> fluid(mesh, paper_cell_fluid);
    for (const auto& masses : {svk.lumped_masses(density), fluid.lumped_masses(density)}) {
      double total = 0.0;
      for (double mass : masses) {
        EXPECT_GT(mass, 0.0);
        total += mass;
      }
      EXPECT_NEAR(total, density * volume, 1e-12 * density * volume);
    }
  }
  EXPECT_THROW(SvkKernel<dim>(paper_ball<dim>(), paper_substrate_material).lumped_masses(0.0), std::invalid_argument);
}

template <typename T>
class KernelHourglass : public ::testing::Test {};
TYPED_TEST_SUITE(KernelHourglass, Dimensions, ElementName);

TYPED_TEST(KernelHourglass, XiEtaModeDissipationMatchesDocumentedScaling) {
  // v = U e_x xi eta on one square/cube of side h: q = 2^dim U e_x for that mode, so the
  // hourglass dissipation is c_hg mu l 4^dim U^2 with l = h (3D), 1 (2D); L_bar and d vanish.
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(1, 0.0, 1u);
  const double h = patch.spacing;
  const double c_hg = 0.1;
  CellFluidKernel<dim> kernel(patch.mesh, paper_cell_fluid, c_hg);
  const double U = 0.02;  // m/s
  std::vector<Vec<dim>> v(patch.mesh.nodes.size(), Vec<dim>::Zero());
  for (int a = 0; a < Q1<dim>::node_count; ++a) {
    v[patch.mesh.elements[0][a]] = U * Q1<dim>::monomial_sign(3, a) * Vec<dim>::Unit(0);
  }
  const double length = dim == 3 ? h : 1.0;
  const double expected = c_hg * paper_cell_fluid.viscosity * length * std::pow(4.0, dim) * U * U;
  EXPECT_NEAR(kernel.dissipation_rate(patch.mesh.nodes, v), expected, 1e-12 * expected);
  std::vector<Vec<dim>> hourglass(v.size());
  kernel.hourglass_forces(patch.mesh.nodes, v, hourglass);
  double power = 0.0;
  for (std::size_t n = 0; n < v.size(); ++n) power += hourglass[n].dot(v[n]);
  EXPECT_NEAR(-power, expected, 1e-12 * expected);  // the control resists the mode
  // And the full force is the hourglass force: no mean strain rate, J_bar = 1.
  const auto f = forces_of(kernel, patch.mesh.nodes, v);
  for (std::size_t n = 0; n < v.size(); ++n) EXPECT_LT((f[n] - hourglass[n]).norm(), 1e-9 * hourglass[n].norm());
}

TYPED_TEST(KernelHourglass, ForcesDoNoWorkOnLinearFields) {
  // For any velocity, the hourglass forces have no resultant (sum_a f_a = 0) and no first
  // moment (sum_a f_a (x) x_a = 0), i.e. they do no work on any linear field v = v0 + L x.
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(3, 0.25, 91u);
  CellFluidKernel<dim> kernel(patch.mesh, paper_cell_fluid);
  const auto x = jittered<dim>(patch.mesh.nodes, 0.1 * patch.spacing, 92u);
  const auto v = random_field<dim>(x.size(), 0.01, 93u);
  std::vector<Vec<dim>> hourglass(x.size());
  kernel.hourglass_forces(x, v, hourglass);
  Vec<dim> resultant = Vec<dim>::Zero();
  Tensor<dim> moment = Tensor<dim>::Zero();
  double scale = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    resultant += hourglass[n];
    moment += hourglass[n] * (x[n] - x[0]).transpose();
    scale += hourglass[n].norm() * (x[n] - x[0]).norm();
  }
  ASSERT_GT(max_norm<dim>(hourglass), 0.0);
  EXPECT_LT(resultant.norm() / max_norm<dim>(hourglass), 1e-13);
  EXPECT_LT(moment.norm() / scale, 1e-13);
  record_measurement("moment_over_scale", moment.norm() / scale);
}

template <typename T>
class KernelTimeStep : public ::testing::Test {};
TYPED_TEST_SUITE(KernelTimeStep, Dimensions, ElementName);

TYPED_TEST(KernelTimeStep, LimitsUseTheCurrentCharacteristicLength) {
  constexpr int dim = TypeParam::value;
  Mesh<dim> current = paper_ball<dim>();
  const Mesh<dim> reference = current;
  current.nodes = jittered<dim>(affine_map<dim>(reference.nodes, finite_deformation<dim>(), Vec<dim>::Zero()),
                                0.01e-6, 71u);
  const MeshQuality quality = mesh_quality(current);
  const double length = quality.min_characteristic_length;

  SvkKernel<dim> svk(reference, paper_substrate_material);
  const CriticalTimeStep substrate_step = svk.critical_time_step(current.nodes, paper_density);
  EXPECT_NEAR(substrate_step.time_step, length / svk_wave_speed(paper_substrate_material, paper_density),
              1e-12 * substrate_step.time_step);
  EXPECT_EQ(substrate_step.element, quality.smallest_element);

  CellFluidKernel<dim> fluid(reference, paper_cell_fluid);
  const std::vector<Vec<dim>> v(current.nodes.size(), Vec<dim>::Zero());
  const FluidTimeSteps steps = fluid.critical_time_step(current.nodes, v, paper_density);
  EXPECT_NEAR(steps.acoustic.time_step, length / std::sqrt(paper_cell_fluid.bulk_modulus / paper_density),
              1e-12 * steps.acoustic.time_step);
  EXPECT_NEAR(steps.viscous.time_step, length * length / (2.0 * dim * paper_cell_fluid.viscosity / paper_density),
              1e-12 * steps.viscous.time_step);
  EXPECT_EQ(steps.acoustic.element, quality.smallest_element);
  EXPECT_EQ(steps.viscous.element, quality.smallest_element);
}

TYPED_TEST(KernelTimeStep, MinJacobianFindsTheInvertedElement) {
  constexpr int dim = TypeParam::value;
  const auto patch = distorted_patch<dim>(3, 0.1, 81u);
  CellFluidKernel<dim> kernel(patch.mesh, paper_cell_fluid);
  const Tensor<dim> F = finite_deformation<dim>();
  auto x = affine_map<dim>(patch.mesh.nodes, F, Vec<dim>::Zero());
  const JacobianCheck homogeneous = kernel.min_jacobian(x);
  EXPECT_NEAR(homogeneous.min_mean_jacobian, F.determinant(), 1e-13);
  EXPECT_NEAR(homogeneous.min_corner_jacobian, F.determinant(), 1e-13);
  // J_bar = current over reference element_volume of mesh/quality.hpp.
  Mesh<dim> current = patch.mesh;
  current.nodes = jittered<dim>(patch.mesh.nodes, 0.1 * patch.spacing, 82u);
  const JacobianCheck random = kernel.min_jacobian(current.nodes);
  double smallest = 1e300;
  for (int e = 0; e < current.element_count(); ++e) {
    smallest = std::min(smallest, element_volume(current, e) / element_volume(patch.mesh, e));
  }
  EXPECT_NEAR(random.min_mean_jacobian, smallest, 1e-13);
  // Push the first interior node past its +x neighbour's far side: its elements fold.
  const auto interior = std::find(patch.on_boundary.begin(), patch.on_boundary.end(), false) - patch.on_boundary.begin();
  x = patch.mesh.nodes;
  x[interior][0] += 1.5 * patch.spacing;
  const JacobianCheck folded = kernel.min_jacobian(x);
  EXPECT_LE(folded.min_corner_jacobian, 0.0);
  const auto& element = patch.mesh.elements[folded.corner_element];
  EXPECT_NE(std::find(element.begin(), element.end(), static_cast<int>(interior)), element.end());
}

TEST(KernelInput, RejectsWrongSizesAndInvertedReference) {
  const auto patch = distorted_patch<2>(2, 0.0, 1u);
  SvkKernel<2> svk(patch.mesh, paper_substrate_material);
  std::vector<Vec<2>> too_short(patch.mesh.nodes.size() - 1);
  std::vector<Vec<2>> f(patch.mesh.nodes.size());
  EXPECT_THROW(svk.internal_forces(too_short, f), std::invalid_argument);
  CellFluidKernel<2> fluid(patch.mesh, paper_cell_fluid);
  EXPECT_THROW(fluid.internal_forces(patch.mesh.nodes, too_short, f), std::invalid_argument);
  Mesh<2> inverted = patch.mesh;
  std::swap(inverted.elements[0][1], inverted.elements[0][3]);
  EXPECT_THROW(SvkKernel<2>(inverted, paper_substrate_material), std::invalid_argument);
  EXPECT_THROW(CellFluidKernel<2>(inverted, paper_cell_fluid), std::invalid_argument);
}

}  // namespace
}  // namespace cellspread
