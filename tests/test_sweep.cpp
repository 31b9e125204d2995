// Sweeps (tools/cli/sweep.hpp): a study's [[sweep]] cases run as separate processes into
// OUT/<case>, a finished case is not rerun, a bad case is refused before anything runs.

#include "cli_runner.hpp"
#include "io/hdf5.hpp"
#include "params/study.hpp"
#include "cli/sweep.hpp"
#include "util/errors.hpp"

#include <gtest/gtest.h>
#include <sched.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <string>

namespace {

using cli_test::run_cli;
using cli_test::ScratchFolder;

/// Two free drops of 0.2 us (about 700 steps each on the 2D disk): quick, and their
/// results differ by their aspect ratio.
std::string sweep_study(const std::string& extra_case = "") {
  return std::string("# sweep test\npreset = \"") + CELLSPREAD_SOURCE_DIR +
         "/studies/free_drop2d.toml\"\n[time]\nt_end = 2e-7\n"
         "[[sweep]]\nname = \"round\"\nset = [\"cell.initial_aspect_ratio=1.0\"]\n"
         "[[sweep]]\nname = \"tall\"\nset = [\"cell.initial_aspect_ratio=1.5\", \"cell.viscosity = 0.02\"]\n" +
         extra_case;
}

TEST(Sweep, StudyDeclaresItsCases) {
  ScratchFolder scratch("sweep-parse");
  const auto study = cellspread::load_study(scratch.write("s.toml", sweep_study()).string());
  ASSERT_EQ(study.sweep.size(), 2u);
  EXPECT_EQ(study.sweep[1].name, "tall");
  ASSERT_EQ(study.sweep[1].overrides.size(), 2u);
  EXPECT_EQ(study.sweep[1].overrides[1], "cell.viscosity = 0.02");
  EXPECT_NE(study.sweep[1].where.find("s.toml:"), std::string::npos);
}

TEST(Sweep, RunsEveryCaseThenSkipsFinishedOnes) {
  ScratchFolder scratch("sweep-run");
  const auto study = scratch.write("s.toml", sweep_study());
  const auto out = scratch.path() / "out";
  const auto first = run_cli("run '" + study.string() + "' -j 2 --out '" + out.string() + "'", scratch.path());
  ASSERT_EQ(first.exit_code, 0) << first.out << first.err;
  for (const char* name : {"round", "tall"}) {
    EXPECT_EQ(cellspread::sweep_case_action((out / name).string()), cellspread::CaseAction::skip_complete) << name;
  }
  const auto again = run_cli("run '" + study.string() + "' -j 2 --out '" + out.string() + "'", scratch.path());
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("round: complete, skipped"), std::string::npos) << again.out;
  EXPECT_NE(again.out.find("tall: complete, skipped"), std::string::npos) << again.out;
  // One case on its own, as the sweep's processes run it.
  const auto single = run_cli("run '" + study.string() + "' --case tall --quiet --out '" + (scratch.path() / "one").string() + "'",
                              scratch.path());
  EXPECT_EQ(single.exit_code, 0) << single.err;
}

/// The OpenMP team of a finished case, as its provenance records it.
std::int64_t case_threads(const std::filesystem::path& case_folder) {
  return cellspread::io::H5File::open_read_only(case_folder / "results.h5")
      .read_attribute<std::int64_t>("/provenance", "threads");
}

// Cases side by side share the cores (a team of all of them each would oversubscribe them, and
// OpenMP teams on a shared core spin at every barrier): at -j 2 each case runs on half of this
// process's cores, at least one; a caller's OMP_NUM_THREADS wins.
TEST(Sweep, CasesRunningSideBySideShareTheCores) {
  ScratchFolder scratch("sweep-threads");
  const auto study = scratch.write("s.toml", sweep_study());
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  ASSERT_EQ(sched_getaffinity(0, sizeof(allowed), &allowed), 0);
  const std::int64_t half = std::max(1, CPU_COUNT(&allowed) / 2);
  unsetenv("OMP_NUM_THREADS");
  const auto shared = scratch.path() / "shared";
  const auto first = run_cli("run '" + study.string() + "' -j 2 --quiet --out '" + shared.string() + "'", scratch.path());
  ASSERT_EQ(first.exit_code, 0) << first.err;
  for (const char* name : {"round", "tall"}) EXPECT_EQ(case_threads(shared / name), half) << name;
  setenv("OMP_NUM_THREADS", "3", 1);
  const auto asked = scratch.path() / "asked";
  const auto second = run_cli("run '" + study.string() + "' -j 2 --quiet --out '" + asked.string() + "'", scratch.path());
  unsetenv("OMP_NUM_THREADS");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  for (const char* name : {"round", "tall"}) EXPECT_EQ(case_threads(asked / name), 3) << name;
}

TEST(Sweep, AFailedCaseIsRerunUnlessKeptAsAMeasurement) {
  ScratchFolder scratch("sweep-failed");
  // A fixed step 10x the drop's critical step: the run blows up within a few steps.
  const auto study = scratch.write(
      "s.toml", sweep_study("[[sweep]]\nname = \"unstable\"\nset = [\"time.dt=1e-8\", \"time.allow_unstable=true\"]\n"));
  const auto out = scratch.path() / "out";
  const auto first = run_cli("run '" + study.string() + "' -j 2 --out '" + out.string() + "'", scratch.path());
  EXPECT_EQ(first.exit_code, 4) << first.out << first.err;
  const std::string folder = (out / "unstable").string();
  EXPECT_EQ(cellspread::sweep_case_action(folder), cellspread::CaseAction::start);
  // The speed studies' failures are their results (studies/speed/stability*.toml): kept.
  EXPECT_EQ(cellspread::sweep_case_action(folder, true), cellspread::CaseAction::skip_failed);
  EXPECT_EQ(cellspread::sweep_case_action((out / "round").string(), true), cellspread::CaseAction::skip_complete);
}

TEST(Sweep, ParamsShowsOneCase) {
  ScratchFolder scratch("sweep-params");
  const auto study = scratch.write("s.toml", sweep_study());
  const auto tall = run_cli("params '" + study.string() + "' --case tall", scratch.path());
  ASSERT_EQ(tall.exit_code, 0) << tall.err;
  EXPECT_NE(tall.out.find("--set cell.viscosity = 0.02"), std::string::npos) << tall.out;
  const auto missing = run_cli("params '" + study.string() + "' --case nosuch", scratch.path());
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("no such sweep case"), std::string::npos) << missing.err;
}

TEST(Sweep, BadCasesAreRefusedBeforeAnythingRuns) {
  ScratchFolder scratch("sweep-bad");
  struct Case {
    std::string extra;
    std::string message;
  };
  const Case cases[] = {
      {"[[sweep]]\nname = \"round\"\nset = []\n", "'round' is already a case"},
      {"[[sweep]]\nname = \"a/b\"\nset = []\n", "sweep.name: 'a/b': expected letters"},
      {"[[sweep]]\nname = \"typo\"\nset = [\"cell.viscosty=1\"]\n", "did you mean cell.viscosity"},
      {"[[sweep]]\nname = \"range\"\nset = [\"cell.viscosity=-1\"]\n", "sweep case 'range'"},
      {"[[sweep]]\nname = \"extra\"\nsets = []\n", "sweep.sets: unknown key"},
  };
  for (const Case& c : cases) {
    const auto study = scratch.write("s.toml", sweep_study(c.extra));
    const auto out = scratch.path() / "out";
    const auto result = run_cli("run '" + study.string() + "' --out '" + out.string() + "'", scratch.path());
    EXPECT_EQ(result.exit_code, 2) << c.extra;
    EXPECT_NE(result.err.find(c.message), std::string::npos) << result.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.extra;
  }
  const auto plain = scratch.write("p.toml", "# no sweep\npreset = \"" + std::string(CELLSPREAD_SOURCE_DIR) +
                                                 "/studies/free_drop2d.toml\"\n");
  const auto result = run_cli("run '" + plain.string() + "' --case x", scratch.path());
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(result.err.find("no such sweep case (the study declares no [[sweep]])"), std::string::npos) << result.err;
}

}  // namespace
