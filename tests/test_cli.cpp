// The command line as a user meets it: --version, params (text and JSON), --describe, run.

#include "cli_runner.hpp"
#include "io/hdf5.hpp"

#include <hdf5.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>

namespace {

using cli_test::run_cli;
using cli_test::ScratchFolder;

const std::string kPresets = std::string(CELLSPREAD_SOURCE_DIR) + "/studies/presets/";

TEST(Cli, VersionNamesTheGitHash) {
  const ScratchFolder scratch("cli-version");
  const auto result = run_cli("--version", scratch.path());
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.out.find("git "), std::string::npos) << result.out;
}

TEST(Cli, ParamsJsonOfThePrintedSetHasTheAuditsNumbers) {
  const ScratchFolder scratch("cli-json");
  const auto result = run_cli("params '" + kPresets + "paper-as-printed.toml' --json", scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const std::string& json = result.out;
  for (const char* expected :
       {"\"cos_theta_young\": 13.3447802", "\"theta_young_deg\": null", "\"flat_gap_m\": 6.3677",
        "\"adhesion_work_J_per_m2\": 5.27", "\"dt_critical_s\": {", "\"adhesion\": ", "\"elements\": 4000",
        "\"nodes\": 4341", "\"elements\": 2916", "\"nodes\": 4036", "\"warnings\": [",
        "exceeds the critical step of adhesion"}) {
    EXPECT_NE(json.find(expected), std::string::npos) << "missing " << expected;
  }
}

// A results file written before time.scheme stores the five switches it replaced: `params` on it
// reads them as the scheme they name (here imex_bulk), and says where that came from.
TEST(Cli, ParamsOfAFileStoringTheReplacedTimeSwitchesReadsTheirScheme) {
  const ScratchFolder scratch("cli-legacy-scheme");
  const auto out = scratch.path() / "run";
  ASSERT_EQ(run_cli("run embedded:droplet2d.toml --set time.t_end=0 --set time.scheme=imex_bulk -q --out '" +
                        out.string() + "'",
                    scratch.path())
                .exit_code,
            0);
  const auto results = out / "results.h5";
  {
    cellspread::io::H5File file = cellspread::io::H5File::open_read_write(results);
    ASSERT_GE(H5Adelete_by_name(file.id(), "/parameters/time", "scheme", H5P_DEFAULT), 0);
    ASSERT_GE(H5Adelete_by_name(file.id(), "/origins/time", "scheme", H5P_DEFAULT), 0);
    file.write_attribute("/parameters/time", "implicit_viscosity", true);
    file.write_attribute("/parameters/time", "implicit_bulk", true);
    file.write_attribute("/parameters/time", "implicit_substrate_bulk", false);
    file.close();
  }
  const auto result = run_cli("params '" + results.string() + "' --json", scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.out.find("\"scheme\": \"imex_bulk\""), std::string::npos) << result.out;
  const auto text = run_cli("params '" + results.string() + "'", scratch.path());
  EXPECT_NE(text.out.find("read from the time switches it stores"), std::string::npos) << text.out;
}

TEST(Cli, ParamsJsonOfTheCalibratedSetHasNoWarnings) {
  const ScratchFolder scratch("cli-json-calibrated");
  const auto result = run_cli("params '" + kPresets + "paper-calibrated.toml' --json", scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const std::string key = "\"theta_effective_deg\": ";
  const std::size_t at = result.out.find(key);
  ASSERT_NE(at, std::string::npos);
  // beta is written to 9 digits in the preset: the angle carries a relative error near 1e-9.
  EXPECT_NEAR(std::strtod(result.out.c_str() + at + key.size(), nullptr), 60.0, 1e-5);
  EXPECT_EQ(result.out.find("\"theta_effective_modified_deg\": null"), std::string::npos);
  EXPECT_NE(result.out.find("\"warnings\": []"), std::string::npos);
}

TEST(Cli, DescribeListsEveryParameterWithUnitAndEquation) {
  const ScratchFolder scratch("cli-describe");
  const auto result = run_cli("params --describe", scratch.path());
  ASSERT_EQ(result.exit_code, 0);
  EXPECT_NE(result.out.find("cell.bulk_modulus"), std::string::npos);
  EXPECT_NE(result.out.find("Eq. 25"), std::string::npos);
  EXPECT_NE(result.out.find("(-1, 0.5)"), std::string::npos);
}

// reference/parameters.md is generated from the schema: it must be what this program prints.
TEST(Cli, ParametersPageIsTheSchemasMarkdown) {
  const ScratchFolder scratch("cli-parameters-page");
  const auto result = run_cli("params --describe --markdown", scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_EQ(result.out, cli_test::read_text(std::string(CELLSPREAD_SOURCE_DIR) + "/reference/parameters.md"))
      << "regenerate: build/release/cellspread params --describe --markdown > reference/parameters.md";
  EXPECT_NE(result.out.find("| `cell.viscosity` | Pa s |"), std::string::npos);
}

// Shortening a run before the actin tension switches on is a note, not a refusal.
TEST(Cli, ShorteningARunPastTheActinSwitchIsANote) {
  const ScratchFolder scratch("cli-actin-note");
  const auto params = run_cli("params embedded:fig7_9_fast.toml --set time.t_end=1e-6", scratch.path());
  ASSERT_EQ(params.exit_code, 0) << params.err;
  EXPECT_NE(params.out.find("note: the run ends at time.t_end = 1e-06 s, before the actin tension switches on at "
                            "interface.actin_on_time = 8e-06 s"),
            std::string::npos)
      << params.out;
  EXPECT_NE(params.out.find("no warnings"), std::string::npos) << params.out;
  const auto out = scratch.path() / "run";
  const auto run = run_cli("run embedded:fig7_9_fast.toml --set time.t_end=2e-7 --out '" + out.string() + "'",
                           scratch.path());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("cellspread: note: the run ends at time.t_end = 2e-07 s"), std::string::npos) << run.out;
}

// The fast settings on a 40 kPa substrate: a substrate element inverts under the cell at
// 2.8 us. St. Venant-Kirchhoff has no inversion check of its own; its critical step turns
// negative, which must end the run as a failure (exit 4, one line, the element named), not as
// an internal error from the implicit kick's operator (exit 1, as it did).
TEST(Cli, AnInvertedSubstrateElementEndsTheRunWithExitFour) {
  const ScratchFolder scratch("cli-soft-substrate");
  const auto out = scratch.path() / "run";
  const auto run = run_cli("run embedded:fig7_9_fast.toml -q --set substrate.youngs_modulus=4e4 --set time.t_end=4e-6 "
                           "--out '" + out.string() + "'",
                           scratch.path());
  EXPECT_EQ(run.exit_code, 4) << run.err;
  EXPECT_NE(run.err.find("body substrate, element 2096: inverted element"), std::string::npos) << run.err;
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
}

TEST(Cli, RunWithZeroEndTimeWritesTheInitialMeshes) {
  const ScratchFolder scratch("cli-run");
  const auto out = scratch.path() / "out";
  const auto result = run_cli("run --quiet --set time.t_end=0 --out '" + out.string() + "'", scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  ASSERT_TRUE(std::filesystem::exists(out / "results.h5"));
  ASSERT_TRUE(std::filesystem::exists(out / "results.xdmf"));
  const auto file = cellspread::io::H5File::open_read_only(out / "results.h5");
  EXPECT_EQ(file.dataset_dims("/mesh/cell/coordinates"), (cellspread::io::Dims{4341, 3}));
  EXPECT_EQ(file.dataset_dims("/mesh/substrate/topology"), (cellspread::io::Dims{2916, 8}));
  EXPECT_DOUBLE_EQ(file.read_attribute<double>("/parameters/cell", "density"), 1.0e3);
  EXPECT_EQ(file.read_attribute<std::string>("/units/cell", "density"), "kg/m^3");
  EXPECT_TRUE(file.has_attribute("/provenance", "git_hash"));
  // Only the finished files: no temporary left at any name.
  int entries = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(out)) ++entries;
  EXPECT_EQ(entries, 2);
}

TEST(Cli, RunOfATwoDimensionalSceneWritesQuadMeshes) {
  const ScratchFolder scratch("cli-run-2d");
  const auto out = scratch.path() / "out2d";
  const auto result = run_cli("run --quiet --set time.t_end=0 --set mesh.dim=2 --out '" + out.string() + "'",
                              scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto file = cellspread::io::H5File::open_read_only(out / "results.h5");
  EXPECT_EQ(file.dataset_dims("/mesh/cell/topology"), (cellspread::io::Dims{100 + 4 * 10 * 5, 4}));
  EXPECT_FALSE(file.exists("/mesh/cell/coordinates_xyz"));  // a plane is no meridian
}

TEST(Cli, InitialStateOfAnAxisymmetricSceneIsIndexedInSpace) {
  const ScratchFolder scratch("cli-run-twin");
  const auto out = scratch.path() / "twin";
  const auto result = run_cli("run --quiet --set time.t_end=0 --set mesh.dim=2 --set mesh.geometry=axisymmetric "
                              "--out '" + out.string() + "'",
                              scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto file = cellspread::io::H5File::open_read_only(out / "results.h5");
  for (const std::string body : {"cell", "substrate"}) {
    const auto rz = file.read_dataset<double>("/mesh/" + body + "/coordinates").data;
    const auto xyz = file.read_dataset<double>("/mesh/" + body + "/coordinates_xyz");
    ASSERT_EQ(xyz.dims, (cellspread::io::Dims{rz.size() / 2, 3})) << body;
    for (std::size_t n = 0; n < rz.size() / 2; ++n) {  // (r, 0, z) exactly: copies, no arithmetic
      EXPECT_EQ(xyz.data[3 * n], rz[2 * n]);
      EXPECT_EQ(xyz.data[3 * n + 1], 0.0);
      EXPECT_EQ(xyz.data[3 * n + 2], rz[2 * n + 1]);
    }
  }
  const std::string index = cli_test::read_text(out / "results.xdmf");
  EXPECT_EQ(index.find("GeometryType=\"XY\""), std::string::npos);
  EXPECT_NE(index.find("results.h5:/mesh/cell/coordinates_xyz"), std::string::npos);
  EXPECT_NE(index.find("results.h5:/mesh/substrate/coordinates_xyz"), std::string::npos);
}

}  // namespace
