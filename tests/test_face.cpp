// Face quadrature: areas, outward normals, and area derivatives against finite differences.

#include "fem/face.hpp"
#include "mesh/box.hpp"

#include <gsl/gsl_integration.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using namespace cellspread;

template <int dim>
FaceCorners<dim> random_face(std::mt19937& rng) {
  std::uniform_real_distribution<double> jitter(-0.2, 0.2);
  FaceCorners<dim> corners;
  if constexpr (dim == 2) {
    corners = {Vec<2>(0, 0), Vec<2>(1, 0)};
  } else {
    corners = {Vec<3>(0, 0, 0), Vec<3>(1, 0, 0), Vec<3>(1, 1, 0), Vec<3>(0, 1, 0)};
  }
  for (auto& x : corners) {
    for (int d = 0; d < dim; ++d) x[d] += jitter(rng);
  }
  return corners;
}

template <int dim>
void check_gradients(int order) {
  std::mt19937 rng(7 + order);
  for (int trial = 0; trial < 5; ++trial) {
    FaceCorners<dim> corners = random_face<dim>(rng);
    Vec<dim> c = Vec<dim>::Random();
    for (int q = 0; q < face_point_count<dim>(order); ++q) {
      const auto flux = area_flux_gradient<dim>(corners, order, q, c);
      const auto length = area_length_gradient<dim>(corners, order, q);
      for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) {
        for (int d = 0; d < dim; ++d) {
          // Central differences with h = 1e-6 on unit-sized faces: truncation ~h^2, round-off
          // ~1e-16/h, so 1e-8 absolute is safely above both.
          const double h = 1e-6;
          FaceCorners<dim> plus = corners, minus = corners;
          plus[a][d] += h;
          minus[a][d] -= h;
          const double flux_fd =
              (face_point<dim>(plus, order, q).area.dot(c) - face_point<dim>(minus, order, q).area.dot(c)) / (2 * h);
          const double length_fd =
              (face_point<dim>(plus, order, q).area.norm() - face_point<dim>(minus, order, q).area.norm()) / (2 * h);
          EXPECT_NEAR(flux[a][d], flux_fd, 1e-8);
          EXPECT_NEAR(length[a][d], length_fd, 1e-8);
        }
      }
    }
  }
}

// Every rule against GSL's Gauss-Legendre table (gsl_integration_glfixed), and against the exact
// integrals of the monomials it must integrate exactly. A 2D face's points are the rule's nodes on
// [-1, 1]; its weight is the rule's.
TEST(FemFace, GaussRulesAreGslsAndExactToDegreeTwoNMinusOne) {
  for (int order = 1; order <= kMaxFaceQuadratureOrder; ++order) {
    gsl_integration_glfixed_table* table = gsl_integration_glfixed_table_alloc(order);
    for (int q = 0; q < order; ++q) {
      double node = 0.0, weight = 0.0;
      gsl_integration_glfixed_point(-1.0, 1.0, q, &node, &weight, table);
      const FaceReferencePoint<2> p = face_reference_point<2>(order, q);
      const double xi = p.shape[1] - p.shape[0];  // N_1 - N_0 = xi on the segment
      // 2 ulp of numbers of order 1: the tables are both 19-digit decimals rounded to double.
      EXPECT_NEAR(xi, node, 4e-16) << "order " << order << ", point " << q;
      EXPECT_NEAR(p.weight, weight, 4e-16) << "order " << order << ", point " << q;
    }
    gsl_integration_glfixed_table_free(table);
    for (int degree = 0; degree <= 2 * order - 1; ++degree) {
      double sum = 0.0;
      for (int q = 0; q < order; ++q) {
        const FaceReferencePoint<2> p = face_reference_point<2>(order, q);
        sum += p.weight * std::pow(p.shape[1] - p.shape[0], degree);
      }
      const double exact = degree % 2 == 1 ? 0.0 : 2.0 / (degree + 1);
      // A sum of `order` terms of order 1: round-off of a few ulp.
      EXPECT_NEAR(sum, exact, 1e-14) << "order " << order << ", degree " << degree;
    }
  }
  EXPECT_THROW(face_reference_point<2>(0, 0), std::invalid_argument);
  EXPECT_THROW(face_reference_point<3>(kMaxFaceQuadratureOrder + 1, 0), std::invalid_argument);
}

TEST(FemFace, AreaDerivativesMatchFiniteDifferences) {
  for (int order = 1; order <= kMaxFaceQuadratureOrder; ++order) {
    check_gradients<2>(order);
    check_gradients<3>(order);
  }
}

TEST(FemFace, BoxSurfaceAreaAndClosure) {
  // A closed outward surface: the area vectors sum to zero and their lengths to the area.
  const auto box = make_box<3>(Vec<3>(0, 0, 0), Vec<3>(2, 1, 3), {2, 3, 4});
  Vec<3> total = Vec<3>::Zero();
  double area = 0.0;
  for (const auto& [name, faces] : box.face_sets) {
    for (const auto& face : faces) {
      FaceCorners<3> corners{box.nodes[face[0]], box.nodes[face[1]], box.nodes[face[2]], box.nodes[face[3]]};
      for (int q = 0; q < face_point_count<3>(2); ++q) {
        const auto point = face_point<3>(corners, 2, q);
        total += point.area;
        area += point.area.norm();
      }
    }
  }
  EXPECT_NEAR(total.norm(), 0.0, 1e-12);               // round-off on unit-sized numbers
  EXPECT_NEAR(area, 2 * (2 * 1 + 1 * 3 + 2 * 3), 1e-12);
  // The top face's normal points up (outward).
  const auto& top = box.face_sets.at("z+").front();
  FaceCorners<3> corners{box.nodes[top[0]], box.nodes[top[1]], box.nodes[top[2]], box.nodes[top[3]]};
  EXPECT_GT(face_point<3>(corners, 1, 0).area[2], 0.0);
}

}  // namespace
