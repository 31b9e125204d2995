// The substrate's modulus as a field (substrate/modulus_profile.hpp): the profiles' values per
// element, the kernel's per-element scale against a kernel of the scaled Lame constants, its
// forces against central differences of its energy on a graded block (both laws, quad4 and
// hex8), the critical step from the stiffest element, and the refusals of profiles that cannot
// hold (one-line errors naming the key, exit 2).

#include "cli_runner.hpp"
#include "helpers/jitter.hpp"
#include "mesh/box.hpp"
#include "params/study.hpp"
#include "scene/scene.hpp"
#include "substrate/elastic_kernel.hpp"
#include "substrate/modulus_profile.hpp"
#include "substrate/substrate_laws.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace cellspread {
namespace {

const SvkMaterial kPaperSubstrate = svk_from_young_poisson(220e3, 0.493);  // Pa (Sec. 3.1)

template <int dim>
Mesh<dim> graded_block() {
  if constexpr (dim == 2) {
    return make_box<2>(Vec<2>(-4e-6, -2e-6), Vec<2>(4e-6, 0.0), {8, 2});
  } else {
    return make_box<3>(Vec<3>(-4e-6, -2e-6, -2e-6), Vec<3>(4e-6, 2e-6, 0.0), {8, 2, 2});
  }
}

ModulusProfile linear_profile() {
  ModulusProfile profile;
  profile.kind = ModulusProfile::Kind::linear;
  profile.youngs_modulus = 40e3;
  profile.gradient = 4e9;  // Pa/m: 40 kPa at x = 0, 24 ... 56 kPa over -4 ... 4 um
  return profile;
}

TEST(ModulusProfile, ElementsTakeTheModulusAtTheirCentroid) {
  const Mesh<2> mesh = graded_block<2>();
  const std::vector<double> linear = element_stiffness_scales<2>(mesh, linear_profile());
  ASSERT_EQ(linear.size(), 16u);
  // Element 0 spans x = -4 ... -3 um: centroid -3.5 um, E = 40 kPa - 14 kPa.
  EXPECT_NEAR(linear[0], 26e3 / 40e3, 1e-14);
  EXPECT_NEAR(linear[7], 54e3 / 40e3, 1e-14);  // x = 3.5 um
  ModulusProfile step;
  step.kind = ModulusProfile::Kind::step;
  step.youngs_modulus = 40e3;
  step.step_youngs = 200e3;
  step.origin = 1e-6;
  const std::vector<double> stepped = element_stiffness_scales<2>(mesh, step);
  EXPECT_EQ(stepped[4], 1.0);  // centroid 0.5 um < 1 um
  EXPECT_EQ(stepped[5], 5.0);  // 1.5 um
  ModulusProfile too_steep = linear_profile();
  too_steep.gradient = 2e10;  // E < 0 below x = -2 um
  EXPECT_THROW(element_stiffness_scales<2>(mesh, too_steep), std::invalid_argument);
  ModulusProfile vertical = linear_profile();
  vertical.axis = 1;  // y is vertical in 2D
  EXPECT_THROW(element_stiffness_scales<2>(mesh, vertical), std::invalid_argument);
}

/// Forces of a kernel with scale s everywhere against a kernel of s lambda, s mu: the same up to
/// the rounding of s w (lambda ...) against w (s lambda ...).
template <int dim>
void expect_uniform_scale_is_scaled_constants() {
  const Mesh<dim> mesh = graded_block<dim>();
  const std::vector<Vec<dim>> x = fixtures::jittered<dim>(mesh.nodes, 2e-7, 7u);
  const double s = 2.5;
  const std::vector<double> scales(mesh.elements.size(), s);
  SvkKernel<dim> scaled(mesh, kPaperSubstrate, scales);
  SvkKernel<dim> stiffer(mesh, SvkMaterial{s * kPaperSubstrate.lambda, s * kPaperSubstrate.mu});
  std::vector<Vec<dim>> f_scaled(x.size()), f_stiffer(x.size());
  const double e_scaled = scaled.internal_forces_and_energy(x, f_scaled);
  const double e_stiffer = stiffer.internal_forces_and_energy(x, f_stiffer);
  EXPECT_NEAR(e_scaled, e_stiffer, 1e-13 * e_stiffer);
  double largest = 0.0;
  for (const Vec<dim>& f : f_stiffer) largest = std::max(largest, f.norm());
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR((f_scaled[i] - f_stiffer[i]).norm(), 0.0, 1e-13 * largest) << i;
  // The stress the kernel reports is the element's own.
  EXPECT_NEAR((scaled.second_piola_kirchhoff_stress(x, 3, 1) - stiffer.second_piola_kirchhoff_stress(x, 3, 1)).norm(),
              0.0, 1e-13 * stiffer.second_piola_kirchhoff_stress(x, 3, 1).norm());
  // Masses are the body's, not its stiffness'.
  EXPECT_EQ(scaled.lumped_masses(1000.0), stiffer.lumped_masses(1000.0));
}

TEST(ModulusProfile, AUniformScaleIsTheKernelOfScaledLameConstants2D) { expect_uniform_scale_is_scaled_constants<2>(); }
TEST(ModulusProfile, AUniformScaleIsTheKernelOfScaledLameConstants3D) { expect_uniform_scale_is_scaled_constants<3>(); }

template <int dim>
void expect_graded_forces_are_minus_energy_gradient(const char* law) {
  SCOPED_TRACE(std::string(law) + ", dim " + std::to_string(dim));
  const Mesh<dim> mesh = graded_block<dim>();
  SvkMaterial material = kPaperSubstrate;
  material.law = substrate_law_index(law);
  SvkKernel<dim> kernel(mesh, material, element_stiffness_scales<dim>(mesh, linear_profile()));
  std::vector<Vec<dim>> x = fixtures::jittered<dim>(mesh.nodes, 3e-7, 11u);  // strains ~0.3
  std::vector<Vec<dim>> f(x.size());
  kernel.internal_forces(x, f);
  // Central differences: truncation O(step^2) ~ 1e-10 of the force at step 1e-11 m on 1 um
  // elements; round-off ~ 1e-16 Pi / step.
  const double step = 1e-11;
  double largest = 0.0;
  for (const Vec<dim>& value : f) largest = std::max(largest, value.norm());
  for (std::size_t node = 0; node < x.size(); node += 3) {
    for (int d = 0; d < dim; ++d) {
      const double saved = x[node][d];
      x[node][d] = saved + step;
      const double up = kernel.stored_energy(x);
      x[node][d] = saved - step;
      const double down = kernel.stored_energy(x);
      x[node][d] = saved;
      EXPECT_NEAR(f[node][d], -(up - down) / (2.0 * step), 1e-6 * largest) << node << " " << d;
    }
  }
}

TEST(ModulusProfile, ForcesAreMinusEnergyGradientOnAGradedBlock) {
  for (const char* law : {"st_venant_kirchhoff", "neo_hookean"}) {
    expect_graded_forces_are_minus_energy_gradient<2>(law);
    expect_graded_forces_are_minus_energy_gradient<3>(law);
  }
}

TEST(ModulusProfile, TheStiffestElementSetsTheCriticalStep) {
  const Mesh<2> mesh = graded_block<2>();
  const std::vector<double> scales = element_stiffness_scales<2>(mesh, linear_profile());
  SvkKernel<2> graded(mesh, kPaperSubstrate, scales);
  SvkKernel<2> uniform(mesh, kPaperSubstrate);
  const CriticalTimeStep step = graded.critical_time_step(mesh.nodes, 1000.0);
  const CriticalTimeStep base = uniform.critical_time_step(mesh.nodes, 1000.0);
  // Equal square elements: the uniform step is l / c_p everywhere; the graded one is that over
  // sqrt(s) of the stiffest column (x = 3.5 um, s = 54 / 40), the first of its two elements.
  EXPECT_NEAR(step.time_step, base.time_step / std::sqrt(54.0 / 40.0), 1e-14 * base.time_step);
  EXPECT_EQ(step.element, 7);
}

const std::string kStudies = std::string(CELLSPREAD_SOURCE_DIR) + "/studies/";

// substrate.modulus_profile_stiffness = false, the adhesion-alone factor: on the same deformed
// state, the substrate bulk's forces are those of the uniform substrate and the adhesion's those of
// the fully graded one, bitwise (the same code with the same scales).
TEST(ModulusProfile, StiffnessOffLeavesTheBulkUniformAndTheAdhesionGraded) {
  const auto scene_of = [](const std::vector<std::string>& overrides) {
    return build_scene<2>(load_study(kStudies + "durotaxis2d.toml", overrides).parameters);
  };
  Scene<2> both = scene_of({});
  Scene<2> adhesion_alone = scene_of({"substrate.modulus_profile_stiffness=false"});
  Scene<2> uniform = scene_of({"substrate.modulus_profile=uniform"});
  // A state with the cell on the substrate and the substrate's top moved, the same in all three.
  SystemState<2> state = both.state;
  const double lowest = [&] {
    double z = std::numeric_limits<double>::infinity();
    for (const Vec<2>& x : state.bodies[0].x) z = std::min(z, x[1]);
    return z;
  }();
  for (Vec<2>& x : state.bodies[0].x) x[1] -= lowest - 0.1e-6;  // the cell's bottom 0.1 um above z = 0
  for (Vec<2>& x : state.bodies[1].x) x += Vec<2>(1e-9 * std::sin(1e6 * x[0]), 2e-9 * std::cos(7e5 * x[0]) * (x[1] + 4.75e-6) / 4.75e-6);
  const auto forces_of = [&](Scene<2>& scene, const std::string& name) {
    BodyForces<2> forces;
    for (const BodyState<2>& body : state.bodies) forces.emplace_back(body.x.size(), Vec<2>::Zero());
    for (const auto& term : scene.terms) {
      if (term->name() == name) term->add_forces(state, forces);
    }
    return forces;
  };
  std::vector<std::string> names;
  for (const auto& term : both.terms) names.push_back(term->name());
  for (const std::string name : {"substrate_elastic", "adhesion"}) {
    ASSERT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
  }
  const BodyForces<2> bulk_alone = forces_of(adhesion_alone, "substrate_elastic");
  const BodyForces<2> bulk_uniform = forces_of(uniform, "substrate_elastic");
  const BodyForces<2> bulk_graded = forces_of(both, "substrate_elastic");
  EXPECT_EQ(bulk_alone, bulk_uniform);
  EXPECT_NE(bulk_alone, bulk_graded);
  const BodyForces<2> adhesion_alone_forces = forces_of(adhesion_alone, "adhesion");
  EXPECT_EQ(adhesion_alone_forces, forces_of(both, "adhesion"));
  EXPECT_NE(adhesion_alone_forces, forces_of(uniform, "adhesion"));
}

TEST(ModulusProfile, ProfilesThatCannotHoldAreRefusedNamingTheKey) {
  const cli_test::ScratchFolder scratch("modulus-refusals");
  struct Case {
    std::string study, overrides, key;
  };
  const std::vector<Case> cases = {
      // E = 220 kPa - 2e10 Pa/m x 20 um < 0 at the edge x = -20 um.
      {"droplet2d.toml", "--set substrate.modulus_profile=linear --set substrate.modulus_gradient=2e10",
       "substrate.modulus_gradient"},
      {"droplet2d.toml", "--set substrate.modulus_profile=step", "substrate.modulus_step_youngs"},
      {"droplet2d.toml", "--set substrate.modulus_profile=linear --set substrate.modulus_axis=y", "substrate.modulus_axis"},
      {"fig7_9_twin.toml", "--set substrate.modulus_profile=linear --set substrate.modulus_gradient=1e9",
       "substrate.modulus_profile"},
      // The stiffness off and eps not following: the profile would change nothing.
      {"durotaxis2d.toml", "--set substrate.modulus_profile_stiffness=false --set adhesion.epsilon_follows_modulus=false",
       "substrate.modulus_profile_stiffness"},
      // A turn of an unpolarised actin tension changes nothing.
      {"droplet2d.toml", "--set interface.actin_turn_time=1e-6", "interface.actin_turn_time"},
  };
  for (const Case& c : cases) {
    const auto result = cli_test::run_cli("run '" + kStudies + c.study + "' -q " + c.overrides + " --out '" +
                                              (scratch.path() / "out").string() + "'",
                                          scratch.path());
    EXPECT_EQ(result.exit_code, 2) << c.overrides << "\n" << result.err;
    EXPECT_NE(result.err.find(c.key), std::string::npos) << result.err;
    // One line, no output folder left behind.
    EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 1) << result.err;
    EXPECT_FALSE(std::filesystem::exists(scratch.path() / "out")) << c.overrides;
  }
}

}  // namespace
}  // namespace cellspread
