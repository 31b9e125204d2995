// Every law of the substrate's table (substrate/substrate_laws.hpp) against what any law must
// satisfy: its stress is the derivative of its energy, it linearises to Eq. 30 at small strain
// with the same Lame constants, it is free of stress and energy at rest, and its name is a
// choice of substrate.material. A law added to the table is checked here without a new test.

#include "params/schema.hpp"
#include "substrate/substrate_laws.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace {

using namespace cellspread;

template <int dim>
using Tensor = Eigen::Matrix<double, dim, dim>;

const SvkMaterial kPaperSubstrate = svk_from_young_poisson(220e3, 0.493);  // Pa (Sec. 3.1)

template <int dim>
Tensor<dim> sample_gradient(double scale) {
  Tensor<dim> H;
  for (int i = 0; i < dim; ++i) {
    for (int j = 0; j < dim; ++j) H(i, j) = scale * std::sin(1.0 + 2.3 * i + 0.7 * j);
  }
  return H;
}

template <class Law, int dim>
void check_law() {
  SCOPED_TRACE(std::string(Law::name) + ", dim " + std::to_string(dim));
  SvkMaterial material = kPaperSubstrate;
  material.law = substrate_law_index(Law::name);
  double energy = 1.0;
  // At rest: no stress, no energy (exact: every law's W and P vanish at H = 0).
  const Tensor<dim> at_rest = Law::template point<dim, true>(material, Tensor<dim>::Zero(), energy);
  EXPECT_EQ(energy, 0.0);
  EXPECT_EQ(at_rest.norm(), 0.0);
  // P = dW/dF by central differences at a finite strain (|H| ~ 0.1): the differences' truncation
  // error is O(step^2) ~ 1e-12 of P, round-off ~ 1e-16 W / step ~ 1e-10 of P.
  const Tensor<dim> H = sample_gradient<dim>(0.1);
  const Tensor<dim> P = Law::template point<dim, true>(material, H, energy);
  const double step = 1e-6;
  for (int i = 0; i < dim; ++i) {
    for (int j = 0; j < dim; ++j) {
      Tensor<dim> bump = Tensor<dim>::Zero();
      bump(i, j) = step;
      double up = 0.0, down = 0.0;
      (void)Law::template point<dim, true>(material, Tensor<dim>(H + bump), up);
      (void)Law::template point<dim, true>(material, Tensor<dim>(H - bump), down);
      EXPECT_NEAR(P(i, j), (up - down) / (2 * step), 1e-7 * P.norm()) << i << j;
    }
  }
  // Small strain: P = lambda tr(eps) 1 + 2 mu eps (Eq. 30-31 linearised) up to terms first order
  // in |H| relative to it (F S - S = H S for SVK), which nu = 0.493 amplifies by up to
  // lambda / 2 mu = 35: at |H| ~ 1e-8 the relative difference stays below 35e-8 < 1e-6.
  const Tensor<dim> h = sample_gradient<dim>(1e-8);
  const Tensor<dim> eps = 0.5 * (h + h.transpose());
  const Tensor<dim> linear = material.lambda * eps.trace() * Tensor<dim>::Identity() + 2.0 * material.mu * eps;
  EXPECT_LT((Law::template point<dim, false>(material, h, energy) - linear).norm(), 1e-6 * linear.norm());
}

template <std::size_t... i>
void check_every_law(std::index_sequence<i...>) {
  (check_law<std::tuple_element_t<i, SubstrateLawList>, 2>(), ...);
  (check_law<std::tuple_element_t<i, SubstrateLawList>, 3>(), ...);
}

TEST(SubstrateLaws, EveryLawIsAnEnergyGradientThatLinearisesToEquation30) {
  check_every_law(std::make_index_sequence<kSubstrateLawCount>{});
}

TEST(SubstrateLaws, TheTableIsTheChoiceOfSubstrateMaterial) {
  const auto& schema = parameter_schema();
  const auto material = std::find_if(schema.begin(), schema.end(),
                                     [](const ParameterInfo& info) { return info.name == "substrate.material"; });
  ASSERT_NE(material, schema.end());
  ASSERT_EQ(material->choices.size(), kSubstrateLawCount);
  for (std::size_t i = 0; i < kSubstrateLawCount; ++i) {
    EXPECT_EQ(material->choices[i], substrate_law_names()[i]);
    EXPECT_EQ(substrate_law_index(substrate_law_names()[i]), i);
  }
  EXPECT_EQ(substrate_law_index_of<StVenantKirchhoff>(), 0u);  // the default, the paper's
  EXPECT_THROW(substrate_law_index("mooney_rivlin"), std::invalid_argument);
}

}  // namespace
