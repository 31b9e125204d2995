// Study files and overrides: values land in the right field, presets chain, origins are kept.

#include "params/schema.hpp"
#include "params/study.hpp"
#include "util/errors.hpp"

#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

namespace {

using cellspread::InputError;
using cellspread::load_study;
using cli_test::ScratchFolder;

TEST(Study, ValuesLandInTheirFields) {
  const ScratchFolder scratch("study-values");
  const auto file = scratch.write("s.toml",
                                  "# A test study\n[cell]\ndensity = 1200\nradius = 4e-6\n"
                                  "[mesh]\ndim = 2\n[nematic]\nenabled = false\n"
                                  "[output]\nsnapshot_times = [1e-6, 2e-6]\n");
  const auto study = load_study(file.string());
  EXPECT_EQ(study.parameters.cell.density, 1200.0);
  EXPECT_EQ(study.parameters.cell.radius, 4e-6);
  EXPECT_EQ(study.parameters.mesh.dim, 2);
  EXPECT_FALSE(study.parameters.nematic.enabled);
  EXPECT_EQ(study.parameters.output.snapshot_times, (std::vector<double>{1e-6, 2e-6}));
  EXPECT_EQ(study.title, "A test study");
  EXPECT_EQ(study.origin.at("cell.density"), file.string() + ":3");
  EXPECT_EQ(study.origin.at("cell.viscosity"), "default");
}

TEST(Study, PresetThenStudyThenOverride) {
  const ScratchFolder scratch("study-chain");
  scratch.write("presets/base.toml", "[cell]\ndensity = 900\nviscosity = 0.5\n");
  const auto file = scratch.write("s.toml", "preset = \"presets/base.toml\"\n[cell]\ndensity = 950\n");
  const auto study = load_study(file.string(), {"cell.viscosity=0.25"});
  EXPECT_EQ(study.parameters.cell.density, 950.0);
  EXPECT_EQ(study.parameters.cell.viscosity, 0.25);
  EXPECT_EQ(study.files.size(), 2u);
}

TEST(Study, HashChangesWithContentAndOverrides) {
  const ScratchFolder scratch("study-hash");
  const auto a = scratch.write("a.toml", "[cell]\ndensity = 900\n");
  const auto b = scratch.write("b.toml", "[cell]\ndensity = 901\n");
  EXPECT_NE(load_study(a.string()).content_hash, load_study(b.string()).content_hash);
  EXPECT_NE(load_study(a.string()).content_hash, load_study(a.string(), {"cell.radius=1e-6"}).content_hash);
  EXPECT_EQ(load_study(a.string()).content_hash, load_study(a.string()).content_hash);
}

TEST(Study, EmbeddedDefaultLoadsWithItsPreset) {
  // The default is a real job: the fast Figs. 7-9 scene (default.toml -> fig7_9_fast.toml ->
  // fig7_9_reference.toml -> fig7_9_spreading.toml -> the calibrated preset -> the printed set).
  const auto study = load_study(cellspread::default_study_name());
  EXPECT_EQ(study.files.size(), 6u);
  EXPECT_EQ(study.parameters.time.t_end, 1.6e-5);  // 0.8 t0, t0 = 20 us: exact, read from the file
  EXPECT_EQ(study.parameters.time.scheme, "fast");
}

TEST(Study, EveryTimeSchemeHasItsOwnSwitchesAndNeedsTheImplicitViscosityForTheRest) {
  // The table of params/time_scheme.hpp: names and switch combinations each once, "explicit"
  // first with nothing implicit, and every other part only with the implicit viscosity (its
  // conjugate gradients solve them all).
  for (std::size_t i = 0; i < cellspread::kTimeSchemes.size(); ++i) {
    const cellspread::TimeScheme& scheme = cellspread::kTimeSchemes[i];
    EXPECT_EQ(cellspread::find_time_scheme(scheme.name), &scheme);
    EXPECT_EQ(cellspread::find_time_scheme(scheme.switches), &scheme) << scheme.name;
    const cellspread::TimeSchemeSwitches& s = scheme.switches;
    const bool any_other = s.implicit_bulk || s.implicit_substrate_bulk || s.implicit_extrapolation || s.damped_capillary_limit;
    EXPECT_TRUE(s.implicit_viscosity || !any_other) << scheme.name;
  }
  EXPECT_EQ(cellspread::kTimeSchemes[0].name, "explicit");
  EXPECT_EQ(cellspread::kTimeSchemes[0].switches, cellspread::TimeSchemeSwitches{});
  EXPECT_EQ(load_study("embedded:presets/paper-calibrated.toml").parameters.time.scheme, "explicit");
}

TEST(Study, ReplacedTimeSwitchesAreReadAsTheirSchemeWithANote) {
  // A study written before time.scheme: its switches, in any order, name the scheme of their
  // combination; one note names the new key and the line of the last switch read.
  const ScratchFolder scratch("study-legacy-scheme");
  const auto file = scratch.write("old.toml", "[time]\nimplicit_bulk = true\nimplicit_viscosity = true\n");
  const auto study = load_study(file.string());
  EXPECT_EQ(study.parameters.time.scheme, "imex_bulk");
  ASSERT_EQ(study.notes.size(), 1u);
  EXPECT_NE(study.notes[0].find("old.toml:3"), std::string::npos) << study.notes[0];
  EXPECT_NE(study.notes[0].find("replaced by time.scheme; read as time.scheme = \"imex_bulk\""), std::string::npos)
      << study.notes[0];
  EXPECT_TRUE(study.legacy_settings.empty());
  // A switch given later (a sweep case's --set) acts on the scheme already read: imex_bulk plus
  // the substrate's bulk is imex_both_bulks, and turning the bulk off again leaves imex.
  const auto both = cellspread::with_overrides(study, {"time.implicit_substrate_bulk=true"});
  EXPECT_EQ(both.parameters.time.scheme, "imex_both_bulks");
  EXPECT_EQ(cellspread::with_overrides(study, {"time.implicit_bulk=false"}).parameters.time.scheme, "imex");
  // time.scheme from the command line over a file with old keys: they still act on it (fast
  // already has both), and the note says what was read.
  const auto over = load_study(file.string(), {"time.scheme=fast"});
  EXPECT_EQ(over.parameters.time.scheme, "fast");
  EXPECT_EQ(over.notes.size(), 1u);
  // The new key alone: no note.
  const auto modern = scratch.write("new.toml", "[time]\nscheme = \"imex_bulk\"\n");
  EXPECT_TRUE(load_study(modern.string()).notes.empty());
}

TEST(Study, PresetThatIncludesItselfIsRefused) {
  const ScratchFolder scratch("study-loop");
  const auto file = scratch.write("loop.toml", "preset = \"loop.toml\"\n");
  EXPECT_THROW(load_study(file.string()), InputError);
}

TEST(Schema, EveryParameterHasUnitHelpAndAValidDefault) {
  const cellspread::Parameters defaults;
  for (const auto& info : cellspread::parameter_schema()) {
    EXPECT_FALSE(info.unit.empty()) << info.name;
    EXPECT_FALSE(info.help.empty()) << info.name;
    const auto value = info.get(defaults);
    if (const double* real = std::get_if<double>(&value)) {
      EXPECT_TRUE(info.range.contains(*real)) << info.name;
    }
    if (const long long* integer = std::get_if<long long>(&value)) {
      EXPECT_TRUE(info.range.contains(static_cast<double>(*integer))) << info.name;
    }
    if (const std::string* word = std::get_if<std::string>(&value)) {
      EXPECT_NE(std::find(info.choices.begin(), info.choices.end(), *word), info.choices.end()) << info.name;
    }
  }
}

// A text parameter takes one of its choices, from a study file or --set, and nothing else.
TEST(Study, TextParameterTakesOnlyItsChoices) {
  const ScratchFolder scratch("study-choice");
  const auto plain = scratch.write("plain.toml", "[mesh]\ndim = 2\n");
  EXPECT_EQ(load_study(plain.string()).parameters.mesh.cell_smoothing_target, "neighbour_mean");
  const auto file = scratch.write("s.toml", "[mesh]\ncell_smoothing_target = \"reference_shape\"\n");
  EXPECT_EQ(load_study(file.string()).parameters.mesh.cell_smoothing_target, "reference_shape");
  EXPECT_EQ(load_study(plain.string(), {"mesh.cell_smoothing_target=reference_shape"}).parameters.mesh.cell_smoothing_target,
            "reference_shape");
  try {
    load_study(plain.string(), {"mesh.cell_smoothing_target=laplacian"});
    ADD_FAILURE() << "an unknown choice was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("not one of {neighbour_mean, reference_shape, reference_shape_repair}"), std::string::npos)
        << error.what();
  }
  const auto wrong_type = scratch.write("n.toml", "[mesh]\ncell_smoothing_target = 3\n");
  EXPECT_THROW(load_study(wrong_type.string()), InputError);
}

TEST(Schema, KeepsThePapersNames) {
  for (const char* name :
       {"cell.density", "cell.viscosity", "cell.bulk_modulus", "cell.radius", "nematic.eta", "nematic.nu1",
        "nematic.nu2", "nematic.epsilon", "nematic.gamma", "nematic.xi", "nematic.lambda", "substrate.density",
        "substrate.youngs_modulus", "substrate.poisson_ratio", "substrate.radius", "substrate.thickness",
        "interface.gamma_cm", "interface.gamma_cs", "interface.gamma_ms", "interface.gamma_actin",
        "interface.actin_on_time", "adhesion.beta_cell", "adhesion.beta_substrate", "adhesion.epsilon",
        "adhesion.sigma0", "time.dt", "time.t_end"}) {
    EXPECT_NE(cellspread::find_parameter(name), nullptr) << name;
  }
}

TEST(Schema, NearestNameCatchesTyposOnly) {
  const std::vector<std::string> names{"cell.density", "cell.radius", "cell.viscosity"};
  EXPECT_EQ(cellspread::nearest_name("cell.densty", names), "cell.density");
  EXPECT_EQ(cellspread::nearest_name("cell.raduis", names), "cell.radius");
  EXPECT_FALSE(cellspread::nearest_name("substrate.youngs_modulus", names).has_value());
}

}  // namespace
