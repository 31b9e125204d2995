// The paper's presets: what the printed set implies (it cannot hold, and the report says so)
// and that the calibrated set is self-consistent. Numbers from the parameter audit.

#include "scene/derived_physics.hpp"
#include "params/study.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

namespace {

using cellspread::DerivedPhysics;
using cellspread::derive_physics;
using cellspread::load_study;

const std::string kPresets = std::string(CELLSPREAD_SOURCE_DIR) + "/studies/presets/";

bool any_warning_contains(const DerivedPhysics& d, const std::string& text) {
  return std::any_of(d.warnings.begin(), d.warnings.end(),
                     [&](const std::string& w) { return w.find(text) != std::string::npos; });
}

TEST(PresetAsPrinted, MeshesHaveThePaperCounts) {
  const DerivedPhysics d = derive_physics(load_study(kPresets + "paper-as-printed.toml").parameters);
  EXPECT_EQ(d.cell_mesh.elements, 4000);
  EXPECT_EQ(d.cell_mesh.nodes, 4341);
  ASSERT_TRUE(d.substrate_mesh.has_value());
  EXPECT_EQ(d.substrate_mesh->elements, 2916);
  EXPECT_EQ(d.substrate_mesh->nodes, 4036);
}

TEST(PresetAsPrinted, YoungsEquationHasNoAngle) {
  const DerivedPhysics d = derive_physics(load_study(kPresets + "paper-as-printed.toml").parameters);
  // (0.985 - 0.0135) / 0.0728 = 13.3448; 4 digits are what the audit quotes.
  EXPECT_NEAR(d.young.cosine, 13.3448, 5e-4);
  EXPECT_FALSE(d.young.degrees.has_value());
  EXPECT_FALSE(d.modified.degrees.has_value());
  EXPECT_FALSE(d.effective.degrees.has_value());
  EXPECT_TRUE(any_warning_contains(d, "Young's equation (Eq. 1) has no angle"));
}

TEST(PresetAsPrinted, AdhesionIsOrdersOfMagnitudeTooStrong) {
  const DerivedPhysics d = derive_physics(load_study(kPresets + "paper-as-printed.toml").parameters);
  // g* = 15^(-1/6) sigma0 = 0.63677 um, exact closed form; round-off only.
  EXPECT_NEAR(d.flat_gap_m, 6.3677e-7, 1e-11);
  // w = (pi/8) 15^(1/3) beta^2 eps sigma0^4 = 5.27e17 J/m^2; the audit quotes "about 5.3e17".
  EXPECT_NEAR(d.adhesion_work_J_per_m2 / 5.27e17, 1.0, 5e-3);
  EXPECT_TRUE(any_warning_contains(d, "swamps the surface tensions"));
  // The printed dt is far above the adhesion's explicit limit.
  const auto adhesion = std::find_if(d.critical_steps.begin(), d.critical_steps.end(),
                                     [](const auto& s) { return s.mechanism == "adhesion"; });
  ASSERT_NE(adhesion, d.critical_steps.end());
  EXPECT_LT(adhesion->dt, 1e-15);
  EXPECT_TRUE(any_warning_contains(d, "exceeds the critical step of adhesion"));
}

TEST(PresetCalibrated, EffectiveAngleIsSixtyAndLateStageAngleExists) {
  const DerivedPhysics d = derive_physics(load_study(kPresets + "paper-calibrated.toml").parameters);
  ASSERT_TRUE(d.effective.degrees.has_value());
  // beta is written to 9 digits, so w and the angle carry a relative error near 1e-9.
  EXPECT_NEAR(*d.effective.degrees, 60.0, 1e-5);
  ASSERT_TRUE(d.effective_modified.degrees.has_value());
  // gamma_actin is written to 5 digits: 0.019368 for 0.01936804, about 4e-5 deg.
  EXPECT_NEAR(*d.effective_modified.degrees, 40.0, 1e-3);
  // The work the model holds (pair cutoff 5 sigma0, 3D) is 0.2 gamma_cm by construction
  // (reference/calibration.md); beta to 9 digits: relative 1e-9.
  EXPECT_NEAR(d.adhesion_work_cutoff_J_per_m2, 0.2 * 7.28e-2, 1e-10);
  // The cutoff removes 7.0 percent of the closed-form work (4 digits: 0.9295, calibration.md).
  EXPECT_NEAR(d.adhesion_work_cutoff_J_per_m2 / d.adhesion_work_J_per_m2, 0.9295, 1e-4);
}

TEST(PresetCalibrated, HasNoWarnings) {
  const DerivedPhysics d = derive_physics(load_study(kPresets + "paper-calibrated.toml").parameters);
  for (const std::string& warning : d.warnings) ADD_FAILURE() << warning;
  EXPECT_TRUE(d.warnings.empty());
  EXPECT_EQ(d.cell_mesh.elements, 4000);
  EXPECT_EQ(d.substrate_mesh->nodes, 4036);
}

TEST(PresetCalibrated, PrintedTimeStepIsBelowEveryCriticalStep) {
  const auto study = load_study(kPresets + "paper-calibrated.toml");
  const DerivedPhysics d = derive_physics(study.parameters);
  for (const auto& step : d.critical_steps) {
    EXPECT_LT(study.parameters.time.dt, step.dt) << step.mechanism;
  }
}

TEST(PresetCalibrated, OverridesApplyOnTop) {
  const auto study = load_study(kPresets + "paper-calibrated.toml", {"interface.gamma_actin=0"});
  EXPECT_EQ(study.parameters.interface.gamma_actin, 0.0);
  EXPECT_EQ(study.origin.at("interface.gamma_actin"), "--set interface.gamma_actin=0");
  EXPECT_EQ(study.files.size(), 2u);  // the calibrated preset and the as-printed one it builds on
}

}  // namespace
