// Nothing a user computed is lost (CTest label `reliability`). Each test reproduces one way a
// hostile or unlucky user can lose or corrupt results (two processes in one folder, a refused
// rerun, a killed rerun, a full disk, a foreign or damaged checkpoint, runs that cannot end,
// a sweep case that cannot start, a signal during start-up, odd folder names) in a scratch
// folder, and asserts the exit code, the one-line message, and that every file that was
// complete before is byte for byte the same after.

#include "cli_runner.hpp"
#include "cli/process_pool.hpp"
#include "io/checkpoint.hpp"
#include "io/hdf5.hpp"
#include "io/results.hpp"
#include "params/study.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cmath>
#include <fstream>
#include <functional>
#include <algorithm>
#include <limits>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;
using cli_test::spawn_shell;
using cli_test::wait_exit;
using cellspread::io::H5File;
using cli_test::run_cli;
using cli_test::ScratchFolder;

const std::string kStudies = std::string(CELLSPREAD_SOURCE_DIR) + "/studies";

/// A 2D droplet of about 1,500 steps (~1 s) with a checkpoint every 50 steps: long enough to
/// race against, short enough to run many times.
std::string long_run(const fs::path& out, const std::string& extra = "") {
  return "run '" + kStudies + "/droplet2d.toml' -q --set time.t_end=1.2e-6 --set mesh.cell_core_cells=6 "
         "--set mesh.cell_shell_layers=3 --set mesh.substrate_core_cells=6 --set mesh.substrate_ring_layers=3 "
         "--set mesh.substrate_layers=2 --set output.checkpoint_every_steps=50 --set output.snapshot_interval=1e-7 " +
         extra + " --out '" + out.string() + "'";
}

/// A 2D drop of a few dozen steps (~0.1 s) with a checkpoint every 5 steps.
std::string short_run(const fs::path& out, const std::string& extra = "") {
  return "run '" + kStudies + "/demo_shear_drop2d.toml' -q --set time.t_end=2e-8 "
         "--set output.checkpoint_every_steps=5 " + extra + " --out '" + out.string() + "'";
}

/// Looks at least once, so a limit of 0 asks "is it there now?".
bool wait_for(const fs::path& path, std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (true) {
    if (fs::exists(path)) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

/// Every regular file below `folder` with its bytes: a folder's state, to compare before and after.
std::map<std::string, std::string> snapshot_of(const fs::path& folder) {
  std::map<std::string, std::string> files;
  std::error_code error;
  if (!fs::exists(folder, error)) return files;
  for (const auto& entry : fs::recursive_directory_iterator(folder, error)) {
    if (entry.is_regular_file()) files[fs::relative(entry.path(), folder).string()] = cli_test::read_text(entry.path());
  }
  return files;
}


/// Exactly one line on stderr (the refusal's message).
void expect_one_line(const std::string& err) {
  ASSERT_FALSE(err.empty());
  EXPECT_EQ(err.find('\n'), err.size() - 1) << err;
}

/// The files that differ between two states of a folder (added, removed or changed), by name.
std::vector<std::string> changed_files(const std::map<std::string, std::string>& before,
                                       const std::map<std::string, std::string>& after) {
  std::vector<std::string> changed;
  for (const auto& [name, bytes] : before) {
    const auto found = after.find(name);
    if (found == after.end()) changed.push_back("removed " + name);
    else if (found->second != bytes) changed.push_back("changed " + name);
  }
  for (const auto& [name, bytes] : after) {
    if (!before.count(name)) changed.push_back("added " + name);
  }
  return changed;
}

std::string status_of(const fs::path& results) {
  const H5File file = H5File::open_read_only(results);
  return file.read_attribute<std::string>("/provenance", "status");
}

/// A folder holding an interrupted run: the long run stopped by SIGTERM after its first checkpoint.
void make_interrupted_run(const fs::path& out, const fs::path& scratch, const std::string& extra = "") {
  const pid_t child = spawn_shell(long_run(out, extra), scratch, "interrupted");
  ASSERT_TRUE(wait_for(out / "checkpoint.h5", std::chrono::seconds(30)));
  ASSERT_EQ(::kill(child, SIGTERM), 0);
  ASSERT_EQ(wait_exit(child), 143) << cli_test::read_text(scratch / "interrupted.err");
  ASSERT_EQ(status_of(out / "results.h5").rfind("interrupted at step", 0), 0u);
}

/// The file offset of a byte in the middle of a contiguous dataset's data.
haddr_t middle_of_dataset(const fs::path& file, const std::string& dataset) {
  const H5File opened = H5File::open_read_only(file);
  const hid_t id = H5Dopen2(opened.id(), dataset.c_str(), H5P_DEFAULT);
  const haddr_t offset = H5Dget_offset(id);
  const hsize_t size = H5Dget_storage_size(id);
  H5Dclose(id);
  return offset == HADDR_UNDEF || size == 0 ? HADDR_UNDEF : offset + size / 2;
}

void flip_bit(const fs::path& file, std::uint64_t offset, int bit) {
  std::fstream stream(file, std::ios::in | std::ios::out | std::ios::binary);
  stream.seekg(static_cast<std::streamoff>(offset));
  char byte = 0;
  stream.read(&byte, 1);
  byte = static_cast<char>(byte ^ (1 << bit));
  stream.seekp(static_cast<std::streamoff>(offset));
  stream.write(&byte, 1);
}

}  // namespace

// --- one owner per folder ---------------------------------------------------------------------

// A second run, or a resume, into a folder a run is writing is refused with the owner's pid and
// touches nothing; the first run ends complete. Raced at several moments of the first run.
TEST(ReliabilityOwner, ASecondProcessInALiveRunsFolderIsRefusedAndTheFirstEndsComplete) {
  const ScratchFolder scratch("reliability-owner");
  for (const int delay_ms : {0, 20, 150, 400}) {
    const fs::path out = scratch.path() / ("run" + std::to_string(delay_ms));
    const pid_t first = spawn_shell(long_run(out), scratch.path(), "first");
    ASSERT_TRUE(wait_for(out / ".cellspread.lock", std::chrono::seconds(30)));
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    for (const std::string& second : {long_run(out), "run --resume '" + out.string() + "'",
                                      long_run(out, "--overwrite")}) {
      const auto refused = run_cli(second, scratch.path());
      if (wait_for(out / "results.xdmf", std::chrono::milliseconds(0)) && status_of(out / "results.h5") == "complete") break;
      EXPECT_EQ(refused.exit_code, 2) << second << "\n" << refused.err;
      EXPECT_NE(refused.err.find("in use by another cellspread process (pid " + std::to_string(first) + ")"),
                std::string::npos)
          << refused.err;
      expect_one_line(refused.err);
    }
    EXPECT_EQ(wait_exit(first), 0) << cli_test::read_text(scratch.path() / "first.err");
    EXPECT_EQ(status_of(out / "results.h5"), "complete");
    EXPECT_FALSE(fs::exists(out / ".cellspread.lock"));  // released and removed with the run
  }
}

// Several runs started into one new folder at the same moment: exactly one owns it.
TEST(ReliabilityOwner, RunsStartedTogetherIntoOneFolderHaveExactlyOneOwner) {
  const ScratchFolder scratch("reliability-together");
  for (int round = 0; round < 8; ++round) {
    const fs::path out = scratch.path() / ("run" + std::to_string(round));
    std::vector<pid_t> children;
    const std::vector<std::string> tags = {"c0", "c1", "c2"};
    for (const std::string& tag : tags) children.push_back(spawn_shell(short_run(out), scratch.path(), tag));
    int completed = 0, refused = 0;
    for (std::size_t i = 0; i < children.size(); ++i) {
      const int code = wait_exit(children[i]);
      if (code == 0) ++completed;
      if (code == 2) {
        ++refused;
        const std::string err = cli_test::read_text(scratch.path() / (tags[i] + ".err"));
        // Refused either as the folder's second owner or, once the first has finished, by its complete run.
        EXPECT_TRUE(err.find("in use by another cellspread process") != std::string::npos ||
                    err.find("holds a complete run") != std::string::npos)
            << err;
      }
    }
    EXPECT_EQ(completed, 1) << "round " << round;
    EXPECT_EQ(refused, 2) << "round " << round;
    EXPECT_EQ(status_of(out / "results.h5"), "complete");
  }
}

// --- refusals change nothing --------------------------------------------------------------------

// A rerun into a folder that holds a run is refused without --overwrite; with it, a run refused
// after its set-up (a fixed dt above the critical step) leaves the interrupted run's folder,
// checkpoint included, byte for byte as it was, and the run can still be resumed.
TEST(ReliabilityRefusal, ARefusedRunLeavesAnInterruptedRunsFolderAsItWas) {
  const ScratchFolder scratch("reliability-refusal");
  const fs::path out = scratch.path() / "run";
  make_interrupted_run(out, scratch.path());
  const auto before = snapshot_of(out);

  const auto reuse = run_cli(long_run(out), scratch.path());
  EXPECT_EQ(reuse.exit_code, 2);
  EXPECT_NE(reuse.err.find("holds an interrupted run (checkpoint.h5)"), std::string::npos) << reuse.err;
  expect_one_line(reuse.err);
  EXPECT_EQ(changed_files(before, snapshot_of(out)), std::vector<std::string>{});

  const auto unstable = run_cli(long_run(out, "--overwrite --set time.dt=1e-6"), scratch.path());
  EXPECT_EQ(unstable.exit_code, 2);
  EXPECT_NE(unstable.err.find("time.dt"), std::string::npos) << unstable.err;
  expect_one_line(unstable.err);
  EXPECT_EQ(changed_files(before, snapshot_of(out)), std::vector<std::string>{});

  const auto resumed = run_cli("run -q --resume '" + out.string() + "'", scratch.path());
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(status_of(out / "results.h5"), "complete");
}

// A complete run is not replaced by a partial one: a rerun is refused without --overwrite, and a
// rerun with it that is killed before its first checkpoint leaves the complete files as they were.
TEST(ReliabilityRefusal, AKilledRerunDoesNotReplaceACompleteResult) {
  const ScratchFolder scratch("reliability-rerun");
  const fs::path out = scratch.path() / "run";
  ASSERT_EQ(run_cli(long_run(out), scratch.path()).exit_code, 0);
  const auto before = snapshot_of(out);

  const auto again = run_cli(long_run(out), scratch.path());
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_NE(again.err.find("holds a complete run"), std::string::npos) << again.err;
  EXPECT_EQ(changed_files(before, snapshot_of(out)), std::vector<std::string>{});

  // The rerun's first checkpoint is 50 steps in: killed as soon as it owns the folder.
  const pid_t rerun = spawn_shell(long_run(out, "--overwrite --set output.checkpoint_every_steps=100000"),
                                  scratch.path(), "rerun");
  ASSERT_TRUE(wait_for(out / ".cellspread.lock", std::chrono::seconds(30)));
  ::kill(rerun, SIGKILL);
  wait_exit(rerun);
  std::map<std::string, std::string> after = snapshot_of(out);
  // What the killed process leaves besides: its lock file and working file (removed by the next owner).
  for (auto it = after.begin(); it != after.end();) {
    it = it->first.rfind(".", 0) == 0 ? after.erase(it) : std::next(it);
  }
  EXPECT_EQ(changed_files(before, after), std::vector<std::string>{});
  EXPECT_EQ(status_of(out / "results.h5"), "complete");

  // Stopped by SIGTERM well into the run (past several of its checkpoint steps): a run that
  // replaces a complete one writes neither results nor checkpoints until it ends.
  const pid_t stopped = spawn_shell(short_run(out, "--overwrite --set time.t_end=4e-6"), scratch.path(), "stopped");
  ASSERT_TRUE(wait_for(out / ".cellspread.lock", std::chrono::seconds(30)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(stopped, SIGTERM);
  const int code = wait_exit(stopped);
  const std::string err = cli_test::read_text(scratch.path() / "stopped.err");
  if (code == 0) GTEST_SKIP() << "the replacing run ended before the signal";
  EXPECT_EQ(code, 143) << err;
  // Stopped in its loop, or (a slow machine) still in its set-up: either way nothing replaced.
  EXPECT_TRUE(err.find("still holds the complete run this one was to replace") != std::string::npos ||
              err.find("before the run started; nothing was written") != std::string::npos)
      << err;
  expect_one_line(err);
  EXPECT_EQ(changed_files(before, snapshot_of(out)), std::vector<std::string>{});

  // A replacing run that fails (a fixed step 50x its critical one, allowed to blow up) writes
  // its last good state beside the complete run, not over it.
  const auto failed = run_cli(short_run(out, "--overwrite --set time.t_end=4e-6 --set time.dt=1.5e-8 --set time.allow_unstable=true"),
                              scratch.path());
  EXPECT_EQ(failed.exit_code, 4) << failed.err;
  EXPECT_NE(failed.err.find("results.failed.h5"), std::string::npos) << failed.err;
  std::map<std::string, std::string> with_failed = snapshot_of(out);
  ASSERT_EQ(with_failed.erase("results.failed.h5"), 1u);
  EXPECT_EQ(changed_files(before, with_failed), std::vector<std::string>{});
  EXPECT_EQ(status_of(out / "results.failed.h5").rfind("failed: ", 0), 0u);
}

// --- a full disk ----------------------------------------------------------------------------------

// A file-size limit stops the run mid-way (writes fail with EFBIG, as on a full disk): one line,
// exit 5, the last checkpoint intact; resumed without the limit, the run ends bitwise as an
// uninterrupted one.
TEST(ReliabilityDiskFull, AFileSizeLimitEndsWithOneLineAndAnIntactCheckpointThatResumes) {
  const ScratchFolder scratch("reliability-disk");
  const std::string dense = "--set output.snapshot_interval=2e-8";  // 60 snapshots: the file grows as the run goes
  const fs::path reference = scratch.path() / "reference";
  ASSERT_EQ(run_cli(long_run(reference, dense), scratch.path()).exit_code, 0);
  const auto full_size = fs::file_size(reference / "results.h5");

  const fs::path out = scratch.path() / "run";
  // The limit falls inside the run, at 3/4 of the complete file. /bin/sh's `ulimit -f` counts
  // 512-byte blocks (POSIX; bash alone counts KiB outside its POSIX mode).
  const std::uintmax_t limit_blocks = full_size * 3 / 4 / 512;
  const pid_t child = spawn_shell(long_run(out, dense), scratch.path(), "limited",
                                  "ulimit -f " + std::to_string(limit_blocks) + "; ");
  EXPECT_EQ(wait_exit(child), 5);
  const std::string err = cli_test::read_text(scratch.path() / "limited.err");
  expect_one_line(err);
  EXPECT_NE(err.find("File too large"), std::string::npos) << err;
  EXPECT_NE(err.find("is intact: resume with cellspread run --resume"), std::string::npos) << err;
  {
    const H5File checkpoint = H5File::open_read_only(out / "checkpoint.h5");
    EXPECT_GT(checkpoint.read_attribute<std::int64_t>("/checkpoint", "step"), 0);
    const std::string status = status_of(out / "results.h5");
    EXPECT_TRUE(status.rfind("failed: output: ", 0) == 0 || status == "running") << status;
  }
  const auto resumed = run_cli("run -q --resume '" + out.string() + "'", scratch.path());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  const H5File a = H5File::open_read_only(reference / "results.h5");
  const H5File b = H5File::open_read_only(out / "results.h5");
  for (const char* series : {"/series/time", "/series/spreading_area_m2", "/series/energy_kinetic_J"}) {
    EXPECT_EQ(a.read_dataset<double>(series).data, b.read_dataset<double>(series).data) << series;
  }
  EXPECT_EQ(a.children("/snapshots"), b.children("/snapshots"));
  EXPECT_EQ(a.read_dataset<double>("/snapshots/000030/cell/coordinates").data,
            b.read_dataset<double>("/snapshots/000030/cell/coordinates").data);
}

// --- checkpoints that prove themselves -------------------------------------------------------------

// Another run's checkpoint copied into a folder is refused on resume, the folder as it was.
TEST(ReliabilityCheckpoint, AForeignCheckpointIsRefused) {
  const ScratchFolder scratch("reliability-foreign");
  const fs::path a = scratch.path() / "a", b = scratch.path() / "b";
  make_interrupted_run(a, scratch.path());
  make_interrupted_run(b, scratch.path(), "--set cell.viscosity=0.02");
  fs::copy_file(b / "checkpoint.h5", a / "checkpoint.h5", fs::copy_options::overwrite_existing);
  const auto before = snapshot_of(a);
  const auto refused = run_cli("run --resume '" + a.string() + "'", scratch.path());
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("checkpoint of another run than results.h5"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("cell.viscosity"), std::string::npos) << refused.err;
  expect_one_line(refused.err);
  EXPECT_EQ(changed_files(before, snapshot_of(a)), std::vector<std::string>{});
}

// One flipped bit in any of the state's datasets is refused (the digest), the folder as it was.
TEST(ReliabilityCheckpoint, OneFlippedBitInTheStateIsRefused) {
  const ScratchFolder scratch("reliability-bitflip");
  const fs::path pristine = scratch.path() / "pristine";
  make_interrupted_run(pristine, scratch.path());
  for (const char* dataset : {"/checkpoint/bodies/cell/x", "/checkpoint/bodies/substrate/v", "/checkpoint/bodies/cell/mass",
                              "/checkpoint/output/snapshot_times"}) {
    for (const int bit : {0, 7}) {
      const fs::path out = scratch.path() / "flipped";
      fs::remove_all(out);
      fs::copy(pristine, out);
      const haddr_t offset = middle_of_dataset(out / "checkpoint.h5", dataset);
      ASSERT_NE(offset, HADDR_UNDEF) << dataset;
      flip_bit(out / "checkpoint.h5", offset, bit);
      const auto before = snapshot_of(out);
      const auto refused = run_cli("run --resume '" + out.string() + "'", scratch.path());
      EXPECT_EQ(refused.exit_code, 2) << dataset << " bit " << bit << ": " << refused.err;
      EXPECT_NE(refused.err.find("damaged: its digest"), std::string::npos) << refused.err;
      expect_one_line(refused.err);
      EXPECT_EQ(changed_files(before, snapshot_of(out)), std::vector<std::string>{});
    }
  }
}

// Restored values are checked even where the digest matches (a checkpoint rewritten with its
// digest recomputed): a time NaN or past t_end, dt = 0, a negative step, a negative viscosity.
TEST(ReliabilityCheckpoint, RestoredValuesOutOfRangeAreRefusedEvenWithAMatchingDigest) {
  const ScratchFolder scratch("reliability-scalars");
  const fs::path pristine = scratch.path() / "pristine";
  make_interrupted_run(pristine, scratch.path());
  struct Tamper {
    const char* name;
    std::function<void(H5File&)> change;
    const char* expected;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Tamper> tampers = {
      {"time_nan", [&](H5File& f) { f.write_attribute("/checkpoint", "time", nan); }, "restored time"},
      {"time_past_end", [](H5File& f) { f.write_attribute("/checkpoint", "time", 1.0); }, "restored time"},
      {"dt_zero", [](H5File& f) { f.write_attribute("/checkpoint", "dt", 0.0); }, "restored step dt"},
      {"step_negative", [](H5File& f) { f.write_attribute("/checkpoint", "step", std::int64_t{-5}); }, "is negative"},
      {"viscosity_negative", [](H5File& f) { f.write_attribute("/parameters/cell", "viscosity", -0.01); },
       "stored parameter cell.viscosity"},
  };
  for (const Tamper& tamper : tampers) {
    const fs::path out = scratch.path() / tamper.name;
    fs::copy(pristine, out);
    const fs::path checkpoint = out / "checkpoint.h5";
    {
      // Tampered, then the digest recomputed over the tampered contents, as a forgery would: read
      // as a checkpoint without one (format 1), then the digest and the format stored again.
      H5File file = H5File::open_read_write(checkpoint);
      tamper.change(file);
      ASSERT_GE(H5Adelete_by_name(file.id(), "/checkpoint", "format_version", H5P_DEFAULT), 0);
      file.close();
    }
    std::string digest;
    {
      const H5File read = H5File::open_read_only(checkpoint);
      const cellspread::io::Checkpoint c = cellspread::io::read_checkpoint(read);
      digest = cellspread::hash_hex(cellspread::io::checkpoint_digest(c, cellspread::io::read_study_metadata(read).parameters));
    }
    {
      H5File file = H5File::open_read_write(checkpoint);
      file.write_attribute("/checkpoint", "format_version", std::int64_t{cellspread::io::kCheckpointFormatVersion});
      file.write_attribute("/checkpoint", "digest", std::string_view(digest));
      file.close();
    }
    const auto before = snapshot_of(out);
    const auto refused = run_cli("run --resume '" + out.string() + "'", scratch.path());
    EXPECT_EQ(refused.exit_code, 2) << tamper.name << ": " << refused.err;
    EXPECT_NE(refused.err.find(tamper.expected), std::string::npos) << tamper.name << ": " << refused.err;
    expect_one_line(refused.err);
    EXPECT_EQ(changed_files(before, snapshot_of(out)), std::vector<std::string>{}) << tamper.name;
  }
}

// A checkpoint written by another code version is refused unless asked; asked, the run resumes
// and its results name both versions.
TEST(ReliabilityCheckpoint, AnotherCodeVersionResumesOnlyWhenAsked) {
  const ScratchFolder scratch("reliability-version");
  const fs::path out = scratch.path() / "run";
  make_interrupted_run(out, scratch.path());
  for (const char* file : {"checkpoint.h5", "results.h5"}) {
    H5File opened = H5File::open_read_write(out / file);
    opened.write_attribute("/provenance", "git_hash", "0123456789ab");
    opened.close();
  }
  const auto before = snapshot_of(out);
  const auto refused = run_cli("run --resume '" + out.string() + "'", scratch.path());
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("written by cellspread 0.1.0 (git 0123456789ab)"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("--allow-version-change"), std::string::npos) << refused.err;
  expect_one_line(refused.err);
  EXPECT_EQ(changed_files(before, snapshot_of(out)), std::vector<std::string>{});

  const auto allowed = run_cli("run -q --allow-version-change --resume '" + out.string() + "'", scratch.path());
  ASSERT_EQ(allowed.exit_code, 0) << allowed.err;
  const H5File results = H5File::open_read_only(out / "results.h5");
  EXPECT_EQ(results.read_attribute<std::string>("/provenance", "status"), "complete");
  const std::string versions = results.read_attribute<std::string>("/provenance", "code_versions");
  EXPECT_EQ(versions.find("0.1.0 (git 0123456789ab)\n"), 0u) << versions;
  EXPECT_EQ(std::count(versions.begin(), versions.end(), '\n'), 1) << versions;
}

// A 3D checkpoint of a format before 4 numbered its bodies' nodes layer by layer (now along x,
// scene/initial_geometry.cpp): resumed, its node arrays would land on other nodes. Refused, also
// when a version change is allowed; format 1 (no digest) is the case the format check alone
// would let through.
TEST(ReliabilityCheckpoint, A3DCheckpointOfAnEarlierNodeNumberingIsRefused) {
  const ScratchFolder scratch("reliability-numbering");
  const fs::path out = scratch.path() / "run";
  make_interrupted_run(out, scratch.path(), "--set mesh.dim=3");
  {
    H5File file = H5File::open_read_write(out / "checkpoint.h5");
    ASSERT_GE(H5Adelete_by_name(file.id(), "/checkpoint", "format_version", H5P_DEFAULT), 0);
    ASSERT_GE(H5Adelete_by_name(file.id(), "/checkpoint", "digest", H5P_DEFAULT), 0);
    file.close();
  }
  const auto before = snapshot_of(out);
  const auto refused = run_cli("run -q --allow-version-change --resume '" + out.string() + "'", scratch.path());
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_NE(refused.err.find("checkpoint format 1 numbers the 3D bodies' nodes differently"), std::string::npos)
      << refused.err;
  expect_one_line(refused.err);
  EXPECT_EQ(changed_files(before, snapshot_of(out)), std::vector<std::string>{});
}

// --- runs that cannot end or fit -----------------------------------------------------------------------

TEST(ReliabilityResources, RunsThatCannotEndOrFitAreRefusedBeforeAnythingIsBuilt) {
  const ScratchFolder scratch("reliability-resources");
  struct Case {
    std::string arguments;
    std::string expected;
  };
  const fs::path out = scratch.path() / "never";
  const std::vector<Case> cases = {
      // The critical step underflows: no step, or more than 1e8 of them.
      {short_run(out, "--set cell.density=1e-300"), "the run cannot end"},
      {short_run(out, "--set time.dt=5e-324"), "cannot advance time"},
      {short_run(out, "--set output.snapshot_interval=2e-20"), "snapshots"},
      {short_run(out, "--set mesh.dim=3 --set mesh.cell_core_cells=200 --set mesh.cell_shell_layers=100"),
       "this machine can give a run"},
      {"params '" + kStudies + "/fig7_9_spreading.toml' --set mesh.cell_core_cells=200 --set mesh.cell_shell_layers=100",
       "this machine can give a run"},
  };
  for (const Case& c : cases) {
    const auto start = std::chrono::steady_clock::now();
    const auto refused = run_cli(c.arguments, scratch.path());
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_EQ(refused.exit_code, 2) << c.arguments << "\n" << refused.err;
    EXPECT_NE(refused.err.find(c.expected), std::string::npos) << refused.err;
    expect_one_line(refused.err);
    EXPECT_FALSE(fs::exists(out)) << c.arguments;
    // Refused from estimates, not after building: well under the time a build of such meshes takes.
    EXPECT_LT(seconds, 20.0) << c.arguments;
  }
}

// --- a signal during start-up, empty names ------------------------------------------------------------

// SIGTERM at any moment of start-up leaves either nothing (exit 143, said so) or a resumable run.
TEST(ReliabilitySignals, SigtermDuringStartUpLeavesNothingOrAResumableRun) {
  const ScratchFolder scratch("reliability-startup");
  for (const int delay_ms : {1, 10, 40, 120}) {
    const fs::path out = scratch.path() / ("run" + std::to_string(delay_ms));
    // The paper-mesh scene: its set-up (meshes, pair lists) takes a noticeable moment.
    const pid_t child =
        spawn_shell("run '" + kStudies + "/fig7_9_spreading_quick.toml' -q --out '" + out.string() + "'",
                    scratch.path(), "startup");
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    ::kill(child, SIGTERM);
    const int code = wait_exit(child);
    const std::string err = cli_test::read_text(scratch.path() / "startup.err");
    EXPECT_EQ(code, 143) << err;
    if (fs::exists(out / "checkpoint.h5")) {
      EXPECT_NE(err.find("resume with: cellspread run --resume"), std::string::npos) << err;
    } else {
      EXPECT_FALSE(fs::exists(out)) << delay_ms << " ms: " << err;
      if (!err.empty()) {
        // Stopped by the shell before cellspread ran (no message), or by cellspread before its first output.
        EXPECT_NE(err.find("before the run started; nothing was written"), std::string::npos) << err;
      }
    }
  }
}

TEST(ReliabilityMessages, EmptyFolderNamesAreRefused) {
  const ScratchFolder scratch("reliability-empty");
  for (const std::string& arguments : {std::string("run --out ''"), std::string("run --resume ''")}) {
    const auto refused = run_cli(arguments, scratch.path());
    EXPECT_EQ(refused.exit_code, 2) << arguments;
    EXPECT_NE(refused.err.find("an empty"), std::string::npos) << refused.err;
    expect_one_line(refused.err);
  }
}

// --- sweeps ---------------------------------------------------------------------------------------------

namespace {

std::string sweep_text(const std::string& cases) {
  return std::string("preset = \"") + kStudies + "/droplet2d.toml\"\n[time]\nt_end = 1.2e-6\n[mesh]\n"
         "cell_core_cells = 6\ncell_shell_layers = 3\nsubstrate_core_cells = 6\nsubstrate_ring_layers = 3\n"
         "substrate_layers = 2\n[output]\ncheckpoint_every_steps = 50\n" + cases;
}

}  // namespace

// A case that cannot start (its folder holds a checkpoint of another run) stops the sweep: its
// sibling gets SIGTERM and checkpoints, no further case starts, the message names the case and its log.
TEST(ReliabilitySweep, ACaseThatCannotStartStopsTheSweepAndItsSiblings) {
  const ScratchFolder scratch("reliability-sweep-stop");
  const fs::path out = scratch.path() / "out";
  const auto study = scratch.write(
      "s.toml", sweep_text("[[sweep]]\nname = \"slow\"\nset = [\"time.t_end=1.2e-5\"]\n"
                           "[[sweep]]\nname = \"bad\"\nset = []\n[[sweep]]\nname = \"later\"\nset = []\n"));
  // "bad": a folder whose checkpoint is another run's: the case resumes it, and its resume is refused.
  make_interrupted_run(out / "bad", scratch.path());
  make_interrupted_run(scratch.path() / "other", scratch.path(), "--set cell.viscosity=0.02");
  fs::copy_file(scratch.path() / "other" / "checkpoint.h5", out / "bad" / "checkpoint.h5",
                fs::copy_options::overwrite_existing);
  const auto start = std::chrono::steady_clock::now();
  const auto result = run_cli("run '" + study.string() + "' -j 2 --out '" + out.string() + "'", scratch.path());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(result.exit_code, 2) << result.out << result.err;
  EXPECT_NE(result.err.find("case 'bad' could not run (exit 2; " + (out / "bad.log").string()), std::string::npos)
      << result.err;
  EXPECT_NE(result.err.find("cell.viscosity = 0.02"), std::string::npos) << result.err;  // the case's own refusal
  expect_one_line(result.err);
  EXPECT_FALSE(fs::exists(out / "later")) << "a case started after the sweep stopped";
  // The sibling stopped by SIGTERM: with a checkpoint, or (stopped before its first output) with
  // nothing; never results without a checkpoint.
  if (fs::exists(out / "slow" / "results.h5")) {
    EXPECT_TRUE(fs::exists(out / "slow" / "checkpoint.h5")) << "the sibling was not stopped with a checkpoint";
  }
  EXPECT_NE(cli_test::read_text(out / "slow.log").find("interrupted"), std::string::npos) << cli_test::read_text(out / "slow.log");
  EXPECT_LT(seconds, 30.0);
  // No case process outlives the sweep: the sibling's folder is free.
  EXPECT_FALSE(fs::exists(out / "slow" / ".cellspread.lock"));
}

// A stop that reaches a case while its process is still starting (SIGTERM right after the spawn,
// before the program can have installed its handlers) is recorded, not fatal: the case starts
// with SIGINT and SIGTERM held (cli/process_pool.hpp) and releases them once its handlers are in,
// so it says it was interrupted before it started, writes nothing and exits 143 itself. Without
// the hold the signal's default action killed it silently (a sweep's stopped sibling left an
// empty log).
TEST(ReliabilitySweep, AStopWhileACaseStartsIsRecordedNotFatal) {
  const ScratchFolder scratch("reliability-stop-at-start");
  const auto study = scratch.write("s.toml", sweep_text(""));
  for (int attempt = 0; attempt < 3; ++attempt) {
    const fs::path out = scratch.path() / ("out" + std::to_string(attempt));
    const fs::path log = scratch.path() / ("run" + std::to_string(attempt) + ".log");
    const pid_t child =
        cellspread::spawn_logged({CELLSPREAD_EXE, "run", study.string(), "--out", out.string(), "--quiet"}, log, true);
    ASSERT_EQ(::kill(child, SIGTERM), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    EXPECT_EQ(WEXITSTATUS(status), 143);
    EXPECT_NE(cli_test::read_text(log).find("interrupted by signal 15 before the run started"), std::string::npos)
        << cli_test::read_text(log);
    EXPECT_FALSE(fs::exists(out / "results.h5"));
  }
}

// Every case is checked before any starts: a fixed step above the critical one in the last case,
// a name that is another case's log, a name too long for a file, a read-only output folder.
TEST(ReliabilitySweep, EveryCaseIsCheckedBeforeAnyStarts) {
  const ScratchFolder scratch("reliability-sweep-check");
  struct Case {
    std::string cases;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"[[sweep]]\nname = \"fine\"\nset = []\n[[sweep]]\nname = \"unstable\"\nset = [\"time.dt=1e-6\"]\n", "time.dt"},
      {"[[sweep]]\nname = \"a\"\nset = []\n[[sweep]]\nname = \"a.log\"\nset = []\n", "one's folder would be the other's log"},
      {"[[sweep]]\nname = \"fine\"\nset = []\n[[sweep]]\nname = \"" + std::string(300, 'x') + "\"\nset = []\n",
       "at most 251"},
  };
  for (const Case& c : cases) {
    const fs::path out = scratch.path() / "out";
    const auto study = scratch.write("s.toml", sweep_text(c.cases));
    const auto refused = run_cli("run '" + study.string() + "' -j 2 --out '" + out.string() + "'", scratch.path());
    EXPECT_EQ(refused.exit_code, 2) << refused.err;
    EXPECT_NE(refused.err.find(c.expected), std::string::npos) << refused.err;
    expect_one_line(refused.err);
    EXPECT_FALSE(fs::exists(out)) << "a case ran before the refusal";
  }
  if (::geteuid() != 0) {  // root writes anywhere
    const fs::path locked = scratch.path() / "locked";
    fs::create_directories(locked);
    ::chmod(locked.c_str(), 0555);
    const auto study = scratch.write("s.toml", sweep_text("[[sweep]]\nname = \"fine\"\nset = []\n"));
    const auto refused = run_cli("run '" + study.string() + "' --out '" + (locked / "out").string() + "'", scratch.path());
    EXPECT_EQ(refused.exit_code, 2);
    EXPECT_NE(refused.err.find("not writable"), std::string::npos) << refused.err;
    ::chmod(locked.c_str(), 0755);
  }
}

// A study path that is a device or a pipe is refused at once, not read without end.
TEST(ReliabilityMessages, AStudyThatIsADeviceOrAPipeIsRefused) {
  const ScratchFolder scratch("reliability-device");
  const fs::path pipe = scratch.path() / "pipe.toml";
  ASSERT_EQ(::mkfifo(pipe.c_str(), 0644), 0);
  for (const std::string& study : {std::string("/dev/zero"), pipe.string()}) {
    for (const std::string& command : {std::string("params"), "run --out '" + (scratch.path() / "out").string() + "'"}) {
      const auto refused = run_cli(command + " '" + study + "'", scratch.path());
      EXPECT_EQ(refused.exit_code, 2) << command << " " << study;
      EXPECT_NE(refused.err.find("not a regular file"), std::string::npos) << refused.err;
      expect_one_line(refused.err);
    }
  }
}

// Degenerate geometry is bad input, refused before a folder exists (it was an internal error that
// left an empty folder).
TEST(ReliabilityMessages, DegenerateGeometryIsRefusedWithoutLeavingAFolder) {
  const ScratchFolder scratch("reliability-degenerate");
  const fs::path out = scratch.path() / "new";
  for (const char* assignment : {"cell.radius=1e-300", "cell.radius=1e300", "adhesion.sigma0=1e-300",
                                 "adhesion.sigma0=1e300", "cell.initial_gap=1e300", "substrate.radius=1e-300",
                                 "substrate.thickness=1e300"}) {
    const auto refused = run_cli(long_run(out, std::string("--set ") + assignment), scratch.path());
    EXPECT_EQ(refused.exit_code, 2) << assignment << ": " << refused.err;
    EXPECT_NE(refused.err.find("outside the allowed range"), std::string::npos) << refused.err;
    expect_one_line(refused.err);
    EXPECT_FALSE(fs::exists(out)) << assignment;
  }
}

// Every refusal is one line that names the real cause: control characters in echoed keys and
// values escaped, and the causes that were named wrongly before.
TEST(ReliabilityMessages, RefusalsAreOneLineAndNameTheRealCause) {
  const ScratchFolder scratch("reliability-messages");
  scratch.write("presets/keep.txt", "");
  const auto folder_preset = scratch.write("folder_preset.toml", "preset = \"presets\"\n");
  const auto array_section = scratch.write("array_section.toml", "[[cell]]\ndensity = 1000\n");
  const auto text_results = scratch.write("run/results.h5", "not HDF5 at all\n");
  fs::create_symlink(scratch.path() / "nowhere" / "target", scratch.path() / "dangling");
  struct Case {
    std::string arguments;
    std::string expected;
  };
  const std::vector<Case> cases = {
      // printf in the shell puts the control characters into the argument.
      {"params --set \"$(printf 'cell.den\\nsity=1')\"", "cell.den\\nsity"},
      {"params --set \"$(printf 'cell.density=\\0331')\"", "\\x1b"},
      {"params '" + folder_preset.string() + "'", "is a folder, not a study file"},
      {"params '" + array_section.string() + "'", "[[cell]]: a section is a single table; write [cell]"},
      {"params '" + text_results.string() + "'", "not an HDF5 file"},
      {short_run(scratch.path() / "dangling"), "is a dangling symbolic link"},
  };
  for (const Case& c : cases) {
    const auto refused = run_cli(c.arguments, scratch.path());
    EXPECT_EQ(refused.exit_code, 2) << c.arguments << ": " << refused.err;
    EXPECT_NE(refused.err.find(c.expected), std::string::npos) << c.arguments << ": " << refused.err;
    expect_one_line(refused.err);
    for (const char ch : refused.err.substr(0, refused.err.size() - 1)) {
      EXPECT_GE(static_cast<unsigned char>(ch), 0x20) << c.arguments << ": a raw control character in " << refused.err;
    }
  }
}

// `figures --draw-only` with no runs to draw from says so and writes nothing (it exited 4 and
// wrote a REPORT.md of blank figures).
TEST(ReliabilityMessages, DrawingFromNoRunsIsRefusedAndWritesNothing) {
  const ScratchFolder scratch("reliability-draw-only");
  const fs::path out = scratch.path() / "empty";
  fs::create_directories(out);
  const auto refused = run_cli("figures --draw-only --out '" + out.string() + "'", scratch.path());
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_NE(refused.err.find("no runs to draw from"), std::string::npos) << refused.err;
  expect_one_line(refused.err);
  EXPECT_TRUE(fs::is_empty(out));
}

// While a run goes, its published results.h5 is a whole file no process holds open for writing:
// read with HDF5's file locking on (no environment variable) and by `params`, at any moment.
TEST(ReliabilityOwner, ThePublishedResultsAreReadableWhileTheRunGoesOn) {
  const ScratchFolder scratch("reliability-readable");
  ASSERT_EQ(std::getenv("HDF5_USE_FILE_LOCKING"), nullptr) << "the test must read with HDF5's locks on";
  const fs::path out = scratch.path() / "run";
  // Ten times the long run's length: a checkpoint (and so a publish) every 50 steps meanwhile.
  const pid_t child = spawn_shell(long_run(out, "--set time.t_end=1.2e-5 --set interface.actin_on_time=1e-5"),
                                  scratch.path(), "running");
  ASSERT_TRUE(wait_for(out / "results.h5", std::chrono::seconds(30)));
  int reads = 0;
  for (int i = 0; i < 20; ++i) {
    {
      const H5File file = H5File::open_read_only(out / "results.h5");
      EXPECT_FALSE(file.read_dataset<double>("/series/time").data.empty());
    }
    const auto params = run_cli("params '" + (out / "results.h5").string() + "'", scratch.path());
    EXPECT_EQ(params.exit_code, 0) << params.err;
    ++reads;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(child, SIGTERM);
  const int code = wait_exit(child);
  EXPECT_TRUE(code == 143 || code == 0 || code == 4) << code;  // stopped, or ended first
  EXPECT_EQ(reads, 20);
}
