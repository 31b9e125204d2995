// Checkpoint and resume: a run stopped by SIGTERM or killed by SIGKILL and resumed
// with `cellspread run --resume DIR` writes a results.h5 whose every dataset is bitwise the
// one of an uninterrupted run (same build, same thread count). The scene is the 2D droplet
// with every mutable state on: interface tensions with the actin switch crossed after the
// checkpoint, adhesion (its pair list), and the ALE rezone of the cell (reference volumes and
// masses). Compared besides the datasets: every attribute except /provenance created_utc (the
// wall-clock time of each process's start; nothing else depends on when or how often a
// process ran).

#include "cli_runner.hpp"
#include "io/hdf5.hpp"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <algorithm>
#include <cstring>
#include <fcntl.h>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;
using cellspread::io::H5File;
using cellspread::io::ObjectKind;
using cli_test::run_cli;
using cli_test::ScratchFolder;

const std::string kStudy = std::string(CELLSPREAD_SOURCE_DIR) + "/studies/droplet2d.toml";

/// A small, fast droplet (about 1500 steps, ~1 s) with everything a checkpoint must carry:
/// the actin tension switches on at 0.6 us, well after the first checkpoints (step 50, 100, ...).
const std::vector<std::string>& study_overrides() {
  static const std::vector<std::string> overrides = {
      "time.t_end=1.2e-6",          "mesh.cell_core_cells=6",        "mesh.cell_shell_layers=3",
      "mesh.substrate_core_cells=6", "mesh.substrate_ring_layers=3",  "mesh.substrate_layers=2",
      "interface.gamma_actin=0.019368", "interface.actin_on_time=6e-7", "output.snapshot_interval=2e-7",
      "output.series_every_steps=10", "output.checkpoint_every_steps=50", "mesh.cell_smoothing_every_steps=10"};
  return overrides;
}

std::vector<std::string> run_arguments(const fs::path& out) {
  std::vector<std::string> arguments = {"run", kStudy, "--quiet", "--out", out.string()};
  for (const std::string& assignment : study_overrides()) {
    arguments.push_back("--set");
    arguments.push_back(assignment);
  }
  return arguments;
}

std::string shell_arguments(const std::vector<std::string>& arguments) {
  std::string text;
  for (const std::string& argument : arguments) text += " '" + argument + "'";
  return text;
}

/// The CLI as a child process (stdout and stderr into files in `scratch`); returns its pid.
pid_t spawn_cli(const std::vector<std::string>& arguments, const fs::path& scratch) {
  const std::string out = (scratch / "child.stdout").string();
  const std::string err = (scratch / "child.stderr").string();
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), STDOUT_FILENO);
    ::dup2(::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), STDERR_FILENO);
    std::vector<char*> argv;
    std::string exe = CELLSPREAD_EXE;
    argv.push_back(exe.data());
    std::vector<std::string> copies = arguments;
    for (std::string& argument : copies) argv.push_back(argument.data());
    argv.push_back(nullptr);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

/// Waits (polling, at most `limit`) until `path` exists; false on timeout.
bool wait_for_file(const fs::path& path, std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(path)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

// --- comparing two result files, object by object ------------------------------------------

std::vector<std::string> all_objects(const H5File& file, const std::string& group = "/") {
  std::vector<std::string> objects;
  for (const std::string& name : file.children(group)) {
    const std::string path = (group == "/" ? "/" : group + "/") + name;
    objects.push_back(path);
    if (file.kind(path) == ObjectKind::group) {
      for (std::string& inner : all_objects(file, path)) objects.push_back(std::move(inner));
    }
  }
  return objects;
}

/// A dataset's dims and raw bytes (integers as int64, others as double: exact either way).
std::string dataset_bytes(const H5File& file, const std::string& path) {
  std::string bytes;
  for (const std::uint64_t d : file.dataset_dims(path)) bytes += std::to_string(d) + "x";
  try {
    const auto data = file.read_dataset<std::int64_t>(path).data;
    return bytes + "i:" + std::string(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(std::int64_t));
  } catch (const std::runtime_error&) {
    const auto data = file.read_dataset<double>(path).data;
    return bytes + "d:" + std::string(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(double));
  }
}

std::string attribute_text(const H5File& file, const std::string& object, const std::string& name) {
  try {
    return "s:" + file.read_attribute<std::string>(object, name);
  } catch (const std::runtime_error&) {
    const auto values = file.read_attribute<std::vector<double>>(object, name);
    return "d:" + std::string(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(double));
  }
}

/// Every difference between two results files, one line each (empty: identical).
std::vector<std::string> differences(const fs::path& a_path, const fs::path& b_path) {
  const H5File a = H5File::open_read_only(a_path);
  const H5File b = H5File::open_read_only(b_path);
  std::vector<std::string> found;
  const std::vector<std::string> objects = all_objects(a);
  if (objects != all_objects(b)) found.push_back("the files hold different objects");
  int datasets = 0;
  for (const std::string& object : objects) {
    if (!b.exists(object)) continue;
    if (a.kind(object) == ObjectKind::dataset) {
      ++datasets;
      if (dataset_bytes(a, object) != dataset_bytes(b, object)) found.push_back("dataset " + object);
    }
    const auto names = a.attribute_names(object);
    if (names != b.attribute_names(object)) found.push_back("attribute names of " + object);
    for (const std::string& name : names) {
      // Wall clock and memory of the process, not of the run's numbers (the RunCost test checks them).
      if (object == "/provenance" && (name == "created_utc" || name == "wall_seconds" || name == "peak_rss_MiB")) continue;
      if (!b.has_attribute(object, name)) continue;
      if (attribute_text(a, object, name) != attribute_text(b, object, name)) {
        found.push_back("attribute " + object + " " + name);
      }
    }
  }
  if (datasets < 50) found.push_back("only " + std::to_string(datasets) + " datasets compared");
  return found;
}

std::int64_t checkpoint_step(const fs::path& checkpoint) {
  return H5File::open_read_only(checkpoint).read_attribute<std::int64_t>("/checkpoint", "step");
}

// --- the tests -----------------------------------------------------------------------------------

class CheckpointResume : public ::testing::Test {
 protected:
  /// One uninterrupted run shared by the tests of this suite.
  static void SetUpTestSuite() {
    reference_ = std::make_unique<ScratchFolder>("checkpoint-reference");
    const auto result = run_cli(shell_arguments(run_arguments(reference_->path() / "run")), reference_->path());
    ASSERT_EQ(result.exit_code, 0) << result.err;
  }
  static void TearDownTestSuite() { reference_.reset(); }
  static fs::path reference_results() { return reference_->path() / "run" / "results.h5"; }

  static std::unique_ptr<ScratchFolder> reference_;
};

std::unique_ptr<ScratchFolder> CheckpointResume::reference_;

/// Starts the study's run in `run`, sends it SIGTERM once its first checkpoint is on disk and
/// returns its exit status (-1 when it did not exit normally or no checkpoint came in 20 s).
int run_until_a_checkpoint_then_sigterm(const fs::path& run, const fs::path& scratch) {
  const pid_t child = spawn_cli(run_arguments(run), scratch);
  const bool checkpointed = wait_for_file(run / "checkpoint.h5", std::chrono::seconds(20));
  ::kill(child, SIGTERM);
  int status = 0;
  if (::waitpid(child, &status, 0) != child || !checkpointed || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

TEST_F(CheckpointResume, SigtermWritesACheckpointAndTheResumedRunIsBitwiseTheUninterruptedOne) {
  const ScratchFolder scratch("checkpoint-sigterm");
  const fs::path run = scratch.path() / "run";
  EXPECT_EQ(run_until_a_checkpoint_then_sigterm(run, scratch.path()), 143);
  const std::string err = cli_test::read_text(scratch.path() / "child.stderr");
  EXPECT_NE(err.find("interrupted at step"), std::string::npos) << err;
  EXPECT_NE(err.find("resume with: cellspread run --resume " + run.string()), std::string::npos) << err;
  // Stopped well before the actin switch (0.6 us, ~step 700): the resumed run crosses it.
  EXPECT_LT(checkpoint_step(run / "checkpoint.h5"), 500);

  // What the interrupted segment cost, as its results.h5 and checkpoint say.
  double interrupted_wall = 0.0, checkpoint_wall = 0.0;
  {
    const H5File interrupted = H5File::open_read_only(run / "results.h5");
    interrupted_wall = interrupted.read_attribute<double>("/provenance", "wall_seconds");
    checkpoint_wall = H5File::open_read_only(run / "checkpoint.h5").read_attribute<double>("/checkpoint", "wall_seconds");
    EXPECT_EQ(interrupted.read_attribute<std::int64_t>("/provenance", "steps"), checkpoint_step(run / "checkpoint.h5"));
  }
  EXPECT_GT(checkpoint_wall, 0.0);
  EXPECT_GE(interrupted_wall, checkpoint_wall);  // the checkpoint was written on the way out

  const auto resumed = run_cli("run --quiet --resume '" + run.string() + "'", scratch.path());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(differences(reference_results(), run / "results.h5"), std::vector<std::string>{});
  {
    // The resumed run's wall time counts the interrupted segment (cumulative through the
    // checkpoint); its step count is the uninterrupted run's (compared exactly by differences()).
    const H5File resumed_file = H5File::open_read_only(run / "results.h5");
    EXPECT_GT(resumed_file.read_attribute<double>("/provenance", "wall_seconds"), checkpoint_wall);
  }

  // Resuming the finished run says so and changes nothing.
  const auto again = run_cli("run --resume '" + run.string() + "'", scratch.path());
  EXPECT_EQ(again.exit_code, 0);
  EXPECT_NE(again.out.find("the run is complete"), std::string::npos) << again.out;
}

TEST_F(CheckpointResume, SigkillLeavesReadableResultsAndTheResumedRunIsBitwiseTheUninterruptedOne) {
  const ScratchFolder scratch("checkpoint-sigkill");
  const fs::path run = scratch.path() / "run";
  const pid_t child = spawn_cli(run_arguments(run), scratch.path());
  ASSERT_TRUE(wait_for_file(run / "checkpoint.h5", std::chrono::seconds(20)));
  // Let the run go on past the checkpoint, so results.h5 holds rows the resume must drop.
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  ASSERT_EQ(::kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before it was killed";

  {  // readable up to the last flushed row
    const H5File killed = H5File::open_read_only(run / "results.h5");
    const auto time = killed.read_dataset<double>("/series/time").data;
    ASSERT_FALSE(time.empty());
    EXPECT_EQ(killed.read_attribute<std::string>("/provenance", "status"), "running");
    const std::int64_t saved = checkpoint_step(run / "checkpoint.h5");
    const auto steps = killed.read_dataset<double>("/series/step").data;
    EXPECT_GE(steps.back(), static_cast<double>(saved));
  }

  const auto resumed = run_cli("run --quiet --resume '" + run.string() + "'", scratch.path());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(differences(reference_results(), run / "results.h5"), std::vector<std::string>{});
}

TEST_F(CheckpointResume, RefusesResultsBegunWithoutASnapshotFieldThisRunWrites) {
  // Results begun by a version without the substrate's traction fields: continuing them would
  // index snapshots whose fields are not there. Refused with the dataset named, exit 2, and the
  // results left as they were.
  const ScratchFolder scratch("checkpoint-missing-field");
  const fs::path run = scratch.path() / "run";
  ASSERT_EQ(run_until_a_checkpoint_then_sigterm(run, scratch.path()), 143);
  {
    H5File results = H5File::open_read_write(run / "results.h5");
    results.remove("/snapshots/000000/substrate/traction");
  }
  const std::string before = cli_test::read_text(run / "results.h5");
  const auto resumed = run_cli("run --quiet --resume '" + run.string() + "'", scratch.path());
  EXPECT_EQ(resumed.exit_code, 2) << resumed.err;
  EXPECT_NE(resumed.err.find("/snapshots/000000/substrate/traction is missing"), std::string::npos) << resumed.err;
  EXPECT_EQ(cli_test::read_text(run / "results.h5"), before);
}

TEST_F(CheckpointResume, RefusesACheckpointFromADifferentStudyAndAFolderWithoutOne) {
  const ScratchFolder scratch("checkpoint-refusals");
  const fs::path reference_run = reference_results().parent_path();
  // The same study and overrides: accepted (the run is complete, so nothing to do).
  std::string same = "run --resume '" + reference_run.string() + "' '" + kStudy + "'";
  for (const std::string& assignment : study_overrides()) same += " --set " + assignment;
  const auto accepted = run_cli(same, scratch.path());
  EXPECT_EQ(accepted.exit_code, 0) << accepted.err;

  const auto different = run_cli(same + " --set cell.viscosity=0.02", scratch.path());
  EXPECT_EQ(different.exit_code, 2);
  EXPECT_NE(different.err.find("checkpoint from a different study"), std::string::npos) << different.err;
  EXPECT_NE(different.err.find("cell.viscosity"), std::string::npos) << different.err;

  const auto missing = run_cli("run --resume '" + scratch.path().string() + "'", scratch.path());
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("no checkpoint to resume from"), std::string::npos) << missing.err;
}

TEST_F(CheckpointResume, ParamsOfAResultsOrCheckpointFilePrintsWhatProducedIt) {
  const ScratchFolder scratch("checkpoint-params");
  for (const char* file : {"results.h5", "checkpoint.h5"}) {
    const auto result = run_cli("params '" + (reference_results().parent_path() / file).string() + "'", scratch.path());
    ASSERT_EQ(result.exit_code, 0) << result.err;
    for (const char* expected : {"git hash:", "compiler:", "compiler flags:", "threads:", "study hash:",
                                 "actin_on_time", "--set   interface.actin_on_time=6e-7"}) {
      EXPECT_NE(result.out.find(expected), std::string::npos) << file << " lacks " << expected;
    }
  }
}

}  // namespace

namespace {

/// Runs `arguments` (whose --out is RUN), stops it by SIGTERM after its first checkpoint, resumes
/// it and expects results.h5 bitwise that of the uninterrupted run in `reference`.
void interrupt_resume_and_compare(const std::vector<std::string>& arguments, const fs::path& scratch,
                                  const fs::path& reference) {
  const auto out = std::find(arguments.begin(), arguments.end(), "--out");
  ASSERT_NE(out, arguments.end());
  const fs::path run = *(out + 1);
  const pid_t child = spawn_cli(arguments, scratch);
  ASSERT_TRUE(wait_for_file(run / "checkpoint.h5", std::chrono::seconds(20)));
  ASSERT_EQ(::kill(child, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) GTEST_SKIP() << "the run finished before the signal";
  const auto resumed = run_cli("run --quiet --resume '" + run.string() + "'", scratch);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(differences(reference / "results.h5", run / "results.h5"), std::vector<std::string>{});
}

// The director's snapshot fields (director, dipole, dipole_change, order_parameter) and the
// remap of h under the rezone must survive an interruption bitwise too: the same droplet with
// the nematic term on, stopped by SIGTERM after its first checkpoint and resumed.
TEST(CheckpointResumeNematic, DirectorFieldsAndTheirRemapUnderTheRezoneResumeBitwise) {
  const ScratchFolder scratch("checkpoint-nematic");
  const auto arguments = [&](const fs::path& out) {
    std::vector<std::string> list = run_arguments(out);
    list.push_back("--set");
    list.push_back("nematic.enabled=true");
    return list;
  };
  const fs::path reference = scratch.path() / "reference";
  const auto uninterrupted = run_cli(shell_arguments(arguments(reference)), scratch.path());
  ASSERT_EQ(uninterrupted.exit_code, 0) << uninterrupted.err;
  {
    const H5File file = H5File::open_read_only(reference / "results.h5");
    for (const char* field : {"director", "dipole", "dipole_change", "order_parameter"}) {
      EXPECT_EQ(file.kind(std::string("/snapshots/000001/cell/") + field), ObjectKind::dataset) << field;
    }
    const std::string index = cli_test::read_text(reference / "results.xdmf");
    EXPECT_NE(index.find("<Attribute Name=\"director\" AttributeType=\"Vector\" Center=\"Node\">"), std::string::npos);
    EXPECT_NE(index.find("<Attribute Name=\"order_parameter\" AttributeType=\"Scalar\" Center=\"Cell\">"),
              std::string::npos);
  }

  interrupt_resume_and_compare(arguments(scratch.path() / "run"), scratch.path(), reference);
}

}  // namespace

namespace {

// The implicit kick's extrapolated start (time.scheme = "imex_bulk_extrapolated") reads the previous
// half-step velocity, which the checkpoint must carry for a resumed run to take bitwise the
// same iterations: the same droplet, IMEX with the Newmark-corrected bulk and the extrapolated
// start, stopped by SIGTERM after its first checkpoint and resumed.
TEST(CheckpointResumeImplicit, ExtrapolatedImplicitKicksResumeBitwise) {
  const ScratchFolder scratch("checkpoint-implicit");
  const auto arguments = [&](const fs::path& out) {
    std::vector<std::string> list = run_arguments(out);
    for (const char* assignment : {"time.scheme=imex_bulk_extrapolated", "cell.bulk_modulus=1.375e7"}) {
      list.push_back("--set");
      list.push_back(assignment);
    }
    return list;
  };
  const fs::path reference = scratch.path() / "reference";
  const auto uninterrupted = run_cli(shell_arguments(arguments(reference)), scratch.path());
  ASSERT_EQ(uninterrupted.exit_code, 0) << uninterrupted.err;
  {
    const H5File file = H5File::open_read_only(reference / "checkpoint.h5");
    EXPECT_GT(file.read_attribute<double>("/checkpoint/integrator", "previous_kick"), 0.0);
    EXPECT_EQ(file.kind("/checkpoint/integrator/previous_velocity/0"), ObjectKind::dataset);
    EXPECT_EQ(file.kind("/checkpoint/integrator/implicit_iterations_by_body"), ObjectKind::dataset);
  }
  {
    // Only the cell has implicit kicks here: its own mean is the run's. The comparison below
    // covers it (every /provenance attribute but the timings), so a resume must carry the
    // per-body counts on.
    const H5File file = H5File::open_read_only(reference / "results.h5");
    EXPECT_EQ(file.read_attribute<double>("/provenance", "implicit_iterations_per_kick_cell"),
              file.read_attribute<double>("/provenance", "implicit_iterations_per_kick"));
    EXPECT_FALSE(file.has_attribute("/provenance", "implicit_iterations_per_kick_substrate"));
  }
  interrupt_resume_and_compare(arguments(scratch.path() / "run"), scratch.path(), reference);
}

}  // namespace

namespace {

// An axisymmetric run stores its (r, z) rows again as (r, 0, z) (coordinates_xyz, velocity_xyz,
// director_xyz) and indexes those, so ParaView revolves the meridian without a Transform. The
// twin of Figs. 7-9 with the director on (its small steps keep the run going long enough to be
// stopped after a checkpoint: ~1,300 steps, about a second), 0.1 t0, a snapshot every 0.2 us.
std::vector<std::string> twin_arguments(const fs::path& out) {
  std::vector<std::string> arguments = {"run", std::string(CELLSPREAD_SOURCE_DIR) + "/studies/fig7_9_twin.toml",
                                        "--quiet", "--out", out.string()};
  for (const char* assignment : {"nematic.enabled=true", "time.t_end=2e-6", "output.snapshot_interval=2e-7",
                                 "output.checkpoint_every_steps=100"}) {
    arguments.push_back("--set");
    arguments.push_back(assignment);
  }
  return arguments;
}

/// The rows of `xyz_path` are (r, 0, z) of the (r, z) rows of `rz_path`: exactly (a copy of the
/// same doubles), with `unit`. Returns the number of rows.
std::size_t expect_placed_in_space(const H5File& file, const std::string& rz_path, const std::string& xyz_path,
                                   const std::string& unit) {
  const auto rz = file.read_dataset<double>(rz_path);
  const auto xyz = file.read_dataset<double>(xyz_path);
  EXPECT_EQ(rz.dims.size(), 2u) << rz_path;
  EXPECT_EQ(rz.dims.back(), 2u) << rz_path;  // the readers' (r, z) rows stay as they were
  EXPECT_EQ(xyz.dims, (cellspread::io::Dims{rz.dims.front(), 3})) << xyz_path;
  if (xyz.data.size() != rz.data.size() / 2 * 3) return 0;
  std::size_t mismatches = 0;
  for (std::size_t row = 0; row < rz.dims.front(); ++row) {
    if (xyz.data[3 * row] != rz.data[2 * row] || xyz.data[3 * row + 1] != 0.0 ||
        xyz.data[3 * row + 2] != rz.data[2 * row + 1]) {
      ++mismatches;
    }
  }
  EXPECT_EQ(mismatches, 0u) << xyz_path;
  EXPECT_EQ(file.read_attribute<std::string>(xyz_path, "units"), unit) << xyz_path;
  return rz.dims.front();
}

std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t count = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++count;
  return count;
}

TEST(CheckpointResumeAxisymmetric, TheMeridianIsStoredAndIndexedIn3DSpaceAndResumesBitwise) {
  const ScratchFolder scratch("checkpoint-axisymmetric");
  const fs::path reference = scratch.path() / "reference";
  const auto uninterrupted = run_cli(shell_arguments(twin_arguments(reference)), scratch.path());
  ASSERT_EQ(uninterrupted.exit_code, 0) << uninterrupted.err;
  const std::string index = cli_test::read_text(reference / "results.xdmf");
  {
    const H5File file = H5File::open_read_only(reference / "results.h5");
    const std::vector<std::string> snapshots = file.children("/snapshots");
    ASSERT_GE(snapshots.size(), 11u);  // t = 0 and every 0.2 us to 2 us
    for (const std::string& snapshot : snapshots) {
      const std::string group = "/snapshots/" + snapshot;
      for (const char* body : {"cell", "substrate"}) {
        const std::string at = group + "/" + body;
        const std::size_t nodes = expect_placed_in_space(file, at + "/coordinates", at + "/coordinates_xyz", "m");
        EXPECT_EQ(expect_placed_in_space(file, at + "/velocity", at + "/velocity_xyz", "m/s"), nodes);
        EXPECT_EQ(occurrences(index, "Dimensions=\"" + std::to_string(nodes) + " 3\" NumberType=\"Float\" "
                                     "Precision=\"8\" Format=\"HDF\">results.h5:" + at + "/coordinates_xyz<"),
                  1u) << at;
        EXPECT_EQ(occurrences(index, ">results.h5:" + at + "/velocity_xyz<"), 1u) << at;
      }
      expect_placed_in_space(file, group + "/cell/director", group + "/cell/director_xyz", "-");
      // The dipole fields have one component (the hoop-plane one): no 3D copy, indexed as they are.
      EXPECT_EQ(file.kind(group + "/cell/dipole_xyz"), ObjectKind::missing);
      EXPECT_EQ(occurrences(index, ">results.h5:" + group + "/cell/dipole<"), 1u);
      EXPECT_EQ(file.kind(group + "/substrate/director_xyz"), ObjectKind::missing);
    }
    // Every body of every snapshot in 3D space, every vector with three components; no (r, z)
    // coordinates or vectors indexed.
    EXPECT_EQ(occurrences(index, "GeometryType=\"XYZ\""), 2 * snapshots.size());
    EXPECT_EQ(occurrences(index, "GeometryType=\"XY\""), 0u);
    EXPECT_EQ(occurrences(index, "/coordinates<"), 0u);
    EXPECT_EQ(occurrences(index, "/velocity<"), 0u);
    EXPECT_EQ(occurrences(index, "/director<"), 0u);
    EXPECT_EQ(occurrences(index, "TopologyType=\"Quadrilateral\""), 2 * snapshots.size());
    for (std::size_t at = index.find("results.h5:"); at != std::string::npos; at = index.find("results.h5:", at + 1)) {
      const std::size_t start = at + std::string("results.h5:").size();
      const std::string dataset = index.substr(start, index.find('<', start) - start);
      EXPECT_EQ(file.kind(dataset), ObjectKind::dataset) << dataset;
    }
  }

  // Stopped after a checkpoint, its published results stripped of the 3D copies (what a version
  // that wrote the (r, z) rows alone leaves), and resumed: the kept snapshots get their copies
  // back from their own rows, so the file is bitwise the uninterrupted run's and so is its index.
  const fs::path run = scratch.path() / "run";
  const pid_t child = spawn_cli(twin_arguments(run), scratch.path());
  ASSERT_TRUE(wait_for_file(run / "checkpoint.h5", std::chrono::seconds(20)));
  ASSERT_EQ(::kill(child, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) GTEST_SKIP() << "the run finished before the signal";
  int stripped = 0;
  {
    H5File file = H5File::open_read_write(run / "results.h5");
    for (const std::string& snapshot : file.children("/snapshots")) {
      for (const char* dataset : {"cell/coordinates_xyz", "cell/velocity_xyz", "cell/director_xyz",
                                  "substrate/coordinates_xyz", "substrate/velocity_xyz"}) {
        const std::string path = "/snapshots/" + snapshot + "/" + dataset;
        if (file.kind(path) == ObjectKind::dataset) {
          file.remove(path);
          ++stripped;
        }
      }
    }
    file.close();
  }
  EXPECT_GE(stripped, 5);  // at least the t = 0 snapshot's, kept by every checkpoint
  const auto resumed = run_cli("run --quiet --resume '" + run.string() + "'", scratch.path());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(differences(reference / "results.h5", run / "results.h5"), std::vector<std::string>{});
  EXPECT_EQ(cli_test::read_text(run / "results.xdmf"), index);
}

}  // namespace
