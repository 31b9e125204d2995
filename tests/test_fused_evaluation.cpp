// ForceTerm::add_forces_and_evaluate, the integrator's per-step entry, against the three calls it
// stands for (add_forces, energy, inverted_element) on the paper scene with every term on: the
// same forces bit for bit, the same energies (bit for bit except the cell fluid's volumetric
// energy, whose volume comes from the force pass: round-off), the same inversion verdict.
#include "params/study.hpp"
#include "scene/dynamics.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

namespace cellspread {
namespace {

bool bitwise_equal(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

bool bitwise_equal(const BodyForces<3>& a, const BodyForces<3>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t body = 0; body < a.size(); ++body) {
    if (a[body].size() != b[body].size()) return false;
    if (std::memcmp(a[body].data(), b[body].data(), a[body].size() * sizeof(Vec<3>)) != 0) return false;
  }
  return true;
}

TEST(FusedEvaluation, MatchesSeparateCallsOnThePaperScene) {
  const auto study = load_study(std::string(CELLSPREAD_SOURCE_DIR) + "/studies/presets/paper-calibrated.toml",
                                {"time.t_end=1e-9", "interface.actin_on_time=0"});
  Scene<3> scene = build_scene<3>(study.parameters);
  IntegratorOptions options;
  options.fixed_dt = study.parameters.time.dt;
  LeapfrogIntegrator<3> integrator(scene.state, scene.terms, options);
  integrator.initialize();
  for (int n = 0; n < 4; ++n) integrator.step();  // a moving state, contact formed

  const BodyForces<3> zero = integrator.forces();
  for (const auto& term : scene.terms) {
    SCOPED_TRACE(term->name());
    BodyForces<3> separate = zero;
    BodyForces<3> fused = zero;
    for (auto& body : separate) std::fill(body.begin(), body.end(), Vec<3>::Zero());
    for (auto& body : fused) std::fill(body.begin(), body.end(), Vec<3>::Zero());
    term->add_forces(scene.state, separate);
    const TermEnergy energy = term->energy(scene.state);
    const auto inverted = term->inverted_element(scene.state);
    const TermEvaluation evaluation = term->add_forces_and_evaluate(scene.state, fused);
    EXPECT_TRUE(bitwise_equal(separate, fused));
    if (term->name() == "cell_fluid") {
      // V from the force pass's padded SIMD lanes against the energy pass's 3-vectors.
      EXPECT_NEAR(evaluation.energy.stored, energy.stored, 1e-12 * std::fabs(energy.stored));
    } else {
      EXPECT_TRUE(bitwise_equal(evaluation.energy.stored, energy.stored));
    }
    EXPECT_TRUE(bitwise_equal(evaluation.energy.dissipation_rate, energy.dissipation_rate));
    EXPECT_TRUE(bitwise_equal(evaluation.energy.external_work, energy.external_work));
    EXPECT_EQ(evaluation.inverted.has_value(), inverted.has_value());
  }
}

TEST(FusedEvaluation, FluidKernelReportsTheInvertedElement) {
  // One hex8 with a corner pushed through the opposite face: the fused pass must name it as
  // min_jacobian does.
  Mesh<3> mesh;
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 2; ++i) mesh.nodes.push_back(Vec<3>(i, j, k));
    }
  }
  mesh.elements.push_back({0, 1, 3, 2, 4, 5, 7, 6});
  CellFluidKernel<3> kernel(mesh, CellFluid{1.0e4, 1.0}, 0.1);
  std::vector<Vec<3>> x = mesh.nodes;
  x[6] = Vec<3>(0.2, 0.8, -0.5);  // node 6, top corner (0, 1, 1), pushed below the bottom face
  const std::vector<Vec<3>> v(x.size(), Vec<3>::Zero());
  std::vector<Vec<3>> f(x.size());
  const JacobianCheck separate = kernel.min_jacobian(x);
  const FluidEvaluation fused = kernel.internal_forces_and_energy(x, v, f);
  EXPECT_LE(separate.min_corner_jacobian, 0.0);
  EXPECT_TRUE(bitwise_equal(fused.jacobian.min_corner_jacobian, separate.min_corner_jacobian));
  EXPECT_EQ(fused.jacobian.corner_element, separate.corner_element);
  EXPECT_NEAR(fused.jacobian.min_mean_jacobian, separate.min_mean_jacobian, 1e-12);
  EXPECT_TRUE(bitwise_equal(fused.dissipation_rate, kernel.dissipation_rate(x, v)));
}

}  // namespace
}  // namespace cellspread
