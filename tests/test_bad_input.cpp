// Bad input: each case must exit with code 2 and one line on stderr that names the problem
// (file, line and key where known), and leave no output behind.

#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <string>
#include <vector>

namespace {

using cli_test::run_cli;
using cli_test::ScratchFolder;

struct BadInput {
  std::string name;
  std::string study_text;  // written to <scratch>/study.toml unless empty
  std::string arguments;   // after `cellspread`; {study}, {scratch} and {studies} are substituted
  std::vector<std::string> expected;  // substrings the one-line message must contain
  std::string setup = "";  // run first (must exit 0), e.g. to leave a checkpoint to resume
};

// A short 2D run that leaves a checkpoint in {scratch}/run (for the resume cases).
const std::string kCheckpointedRun =
    "run '{studies}/demo_shear_drop2d.toml' -q --set time.t_end=2e-8 --set output.checkpoint_every_steps=5 "
    "--out {scratch}/run";

std::string substitute(std::string text, const std::string& key, const std::string& value) {
  for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + value.size())) {
    text.replace(at, key.size(), value);
  }
  return text;
}

const std::vector<BadInput>& bad_inputs() {
  static const std::vector<BadInput> cases = {
      {"misspelt_key", "[cell]\ndensty = 1000\n", "params {study}",
       {"study.toml:2", "cell.densty", "unknown parameter", "did you mean cell.density?"}},
      {"unknown_section", "[cel]\ndensity = 1000\n", "params {study}",
       {"study.toml:1", "[cel]", "unknown section", "did you mean [cell]?"}},
      {"wrong_type", "[cell]\ndensity = \"heavy\"\n", "params {study}",
       {"study.toml:2", "cell.density", "expected a real number, got a string"}},
      {"negative_density", "[cell]\ndensity = -1.0\n", "params {study}",
       {"study.toml:2", "cell.density", "outside the allowed range (0, inf)"}},
      {"zero_modulus", "[substrate]\nyoungs_modulus = 0\n", "params {study}",
       {"study.toml:2", "substrate.youngs_modulus", "outside the allowed range (0, inf) Pa"}},
      {"poisson_half", "[substrate]\npoisson_ratio = 0.5\n", "params {study}",
       {"study.toml:2", "substrate.poisson_ratio", "outside the allowed range (-1, 0.5)"}},
      {"poisson_below_minus_one", "[substrate]\npoisson_ratio = -1.2\n", "params {study}",
       {"substrate.poisson_ratio", "(-1, 0.5)"}},
      {"nan_viscosity", "[cell]\nviscosity = nan\n", "params {study}",
       {"study.toml:2", "cell.viscosity", "not a finite number"}},
      {"infinite_tension", "\n[interface]\ngamma_cm = inf\n", "params {study}",
       {"study.toml:3", "interface.gamma_cm", "not a finite number"}},
      {"negative_time", "[time]\nt_end = -1e-6\n", "params {study}",
       {"time.t_end", "outside the allowed range [0, inf) s"}},
      {"dim_out_of_range", "[mesh]\ndim = 4\n", "params {study}",
       {"mesh.dim", "outside the allowed range [2, 3]"}},
      {"integer_expected", "[mesh]\ncell_core_cells = 2.5\n", "params {study}",
       {"mesh.cell_core_cells", "expected an integer"}},
      {"boolean_expected", "[nematic]\nenabled = 1\n", "params {study}",
       {"nematic.enabled", "expected true or false, got an integer"}},
      {"key_outside_section", "density = 1000\n", "params {study}",
       {"study.toml:1", "keys belong in a section", "did you mean cell.density?"}},
      {"malformed_toml", "[cell\ndensity = 1000\n", "params {study}",
       {"study.toml:1", "malformed TOML"}},
      {"truncated_study", "[cell]\ndensity = 1.0e\n", "params {study}",
       {"study.toml:2", "malformed TOML"}},
      {"missing_study", "", "params {scratch}/nowhere.toml", {"nowhere.toml", "study file not found"}},
      {"empty_study", "\n  \n", "params {study}", {"study.toml", "study file is empty"}},
      {"binary_study", std::string("[cell]\n\0\x01\x02garbage", 17), "params {study}",
       {"study.toml", "not a text file"}},
      {"missing_preset", "preset = \"nope.toml\"\n", "params {study}",
       {"study.toml:1", "preset", "nope.toml not found"}},
      {"set_without_equals", "", "params --set cell.density", {"--set cell.density", "expected section.key=value"}},
      {"set_unknown_key", "", "params --set cell.radus=1e-6",
       {"--set cell.radus=1e-6", "unknown parameter", "did you mean cell.radius?"}},
      {"set_unreadable_value", "", "params --set mesh.dim=two", {"--set mesh.dim=two", "cannot read 'two' as an integer"}},
      {"set_out_of_range", "", "params --set substrate.poisson_ratio=0.7",
       {"--set substrate.poisson_ratio=0.7", "outside the allowed range (-1, 0.5)"}},
      {"set_without_section", "", "params --set density=1", {"--set density=1", "expected section.key"}},
      {"output_under_a_file", "", "run --set time.t_end=0 --out {scratch}/a_file/out",
       {"a_file/out", "cannot create output folder", "is not a folder"}},
      {"unknown_option", "", "params --frobnicate", {"frobnicate"}},
      // Contradictions, non-finite numbers, files, folders, time steps and resumes.
      {"untested_combination_of_replaced_time_switches", "[time]\nimplicit_bulk = true\n", "params {study}",
       {"study.toml:2: time.implicit_bulk = true on time.scheme = \"explicit\"", "time.scheme default",
        "no scheme has been tested with", "set time.scheme to one of {explicit, imex,"}},
      {"unknown_time_scheme", "[time]\nscheme = \"implicit\"\n", "params {study}",
       {"study.toml:2", "time.scheme", "not one of {explicit, imex,"}},
      {"rezones_in_time_and_in_steps", "[mesh]\ncell_smoothing_every_steps = 25\ncell_smoothing_interval = 2e-7\n",
       "params {study}", {"study.toml:3", "study.toml:2", "counted in time or in steps, not both"}},
      {"replaced_time_switch_not_a_boolean", "[time]\nimplicit_viscosity = 1\n", "params {study}",
       {"study.toml:2", "time.implicit_viscosity", "expected true or false, got an integer"}},
      {"implicit_substrate_bulk_without_lambda",
       "[time]\nscheme = \"imex_substrate_bulk\"\n[substrate]\npoisson_ratio = -0.2\n",
       "params {study}", {"study.toml:2", "time.scheme = \"imex_substrate_bulk\" needs", "poisson_ratio > 0", "study.toml:4"}},
      {"replaced_time_switch_by_set_untested", "", "params embedded:droplet2d.toml --set time.implicit_extrapolation=true",
       {"--set time.implicit_extrapolation=true: time.implicit_extrapolation = true on time.scheme", "no scheme has been tested with"}},
      {"nodal_block_preconditioner_without_implicit_viscosity", "[time]\nimplicit_preconditioner = \"nodal_block\"\n",
       "params {study}",
       {"study.toml:2", "time.implicit_preconditioner = \"nodal_block\" needs an imex time.scheme",
        "preconditions the implicit kick"}},
      {"unknown_preconditioner", "[time]\nscheme = \"imex\"\nimplicit_preconditioner = \"multigrid\"\n",
       "params {study}", {"study.toml:3", "time.implicit_preconditioner", "diagonal, nodal_block"}},
      {"implicit_diffusion_with_substeps", "[nematic]\nmax_substeps = 16\nimplicit_diffusion = true\n", "params {study}",
       {"study.toml:3", "nematic.implicit_diffusion = true and nematic.max_substeps = 16", "study.toml:2",
        "set nematic.max_substeps = 1"}},
      {"negative_infinite_density", "[cell]\ndensity = -inf\n", "params {study}",
       {"study.toml:2", "cell.density", "not a finite number"}},
      {"nan_by_set", "", "params --set cell.radius=nan", {"--set cell.radius=nan", "not a finite number"}},
      {"zero_tension", "[interface]\ngamma_cm = 0.0\n", "params {study}",
       {"study.toml:2", "interface.gamma_cm", "outside the allowed range (0, inf) N/m"}},
      {"truncated_mid_table", "[cell]\ndensity = 1000\n[subst", "params {study}", {"study.toml:3", "malformed TOML"}},
      {"truncated_mid_string", "[output]\nsnapshot_interval = 1e-6\n[cell]\nradius = \"5e-6", "params {study}",
       {"study.toml:4", "malformed TOML"}},
      {"misspelt_checkpoint_key", "[output]\ncheckpoint_every_step = 5\n", "params {study}",
       {"study.toml:2", "output.checkpoint_every_step", "did you mean output.checkpoint_every_steps?"}},
      {"negative_checkpoint_interval", "[output]\ncheckpoint_interval_s = -1\n", "params {study}",
       {"study.toml:2", "output.checkpoint_interval_s", "outside the allowed range [0, inf) s"}},
      {"set_with_empty_value", "", "params --set cell.density=", {"--set cell.density=", "expected section.key=value"}},
      {"hdf5_not_cellspread", std::string("\x89HDF\r\n\x1a\n not really HDF5", 25), "params {study}",
       {"study.toml", "not a cellspread results or checkpoint file"}},
      // root may write anywhere but cannot create folders in /proc; others may not write there.
      {"unwritable_output_folder", "", "run --set time.t_end=0 --out /proc/cellspread-test-out/run",
       {"/proc/cellspread-test-out/run", "output folder"}},
      {"fixed_dt_above_critical", "", "run '{studies}/demo_shear_drop2d.toml' -q --set time.dt=1e-6 --out {scratch}/out",
       {"demo_shear_drop2d.toml", "time.dt = 1e-06 s exceeds the critical step of", "time.allow_unstable"}},
      {"resume_without_checkpoint", "", "run --resume {scratch}",
       {"checkpoint.h5", "no checkpoint to resume from"}},
      {"resume_missing_folder", "", "run --resume {scratch}/nowhere", {"nowhere", "no such run folder"}},
      {"resume_different_study", "", "run --resume {scratch}/run '{studies}/demo_shear_drop2d.toml' --set time.t_end=3e-8",
       {"run/checkpoint.h5", "checkpoint from a different study", "time.t_end = 2e-08 in the checkpoint, 3e-08 in"},
       kCheckpointedRun},
      {"resume_with_out", "", "run --resume {scratch}/run --out {scratch}/elsewhere", {"--out", "drop --out"},
       kCheckpointedRun},
  };
  return cases;
}

class BadInputTest : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadInputTest, ExitsWithTwoAndNamesTheProblem) {
  const BadInput& bad = GetParam();
  const ScratchFolder scratch("bad-" + bad.name);
  scratch.write("a_file", "not a folder\n");
  const auto study = scratch.path() / "study.toml";
  if (!bad.study_text.empty()) scratch.write("study.toml", bad.study_text);
  std::string quoted_study(1, '\'');
  quoted_study.append(study.string()).push_back('\'');
  std::string arguments = substitute(bad.arguments, "{study}", quoted_study);
  arguments = substitute(arguments, "{scratch}", scratch.path().string());
  const std::string studies = std::string(CELLSPREAD_SOURCE_DIR) + "/studies";
  arguments = substitute(arguments, "{studies}", studies);
  if (!bad.setup.empty()) {
    const std::string setup = substitute(substitute(bad.setup, "{scratch}", scratch.path().string()), "{studies}", studies);
    const cli_test::CliResult prepared = run_cli(setup, scratch.path());
    ASSERT_EQ(prepared.exit_code, 0) << "setup failed: " << prepared.err;
    std::filesystem::remove(scratch.path() / "cli.stdout");
    std::filesystem::remove(scratch.path() / "cli.stderr");
  }

  const auto before = std::distance(std::filesystem::directory_iterator(scratch.path()),
                                    std::filesystem::directory_iterator());
  const cli_test::CliResult result = run_cli(arguments, scratch.path());
  EXPECT_EQ(result.exit_code, 2) << "stderr: " << result.err;
  // One line: the message, its newline, nothing else (no stack trace, no usage dump).
  EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 1) << result.err;
  for (const std::string& expected : bad.expected) {
    EXPECT_NE(result.err.find(expected), std::string::npos)
        << "message lacks '" << expected << "': " << result.err;
  }
  EXPECT_TRUE(result.out.empty()) << "stdout: " << result.out;
  // Nothing left behind: only the inputs and the two captured streams.
  const auto after = std::distance(std::filesystem::directory_iterator(scratch.path()),
                                   std::filesystem::directory_iterator());
  EXPECT_EQ(after, before + 2);
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInputTest, ::testing::ValuesIn(bad_inputs()),
                         [](const ::testing::TestParamInfo<BadInput>& case_info) { return case_info.param.name; });

TEST(BadInputCorpus, HoldsAtLeastThirtyCases) { EXPECT_GE(bad_inputs().size(), 30u); }

}  // namespace
