// `run --scheduler slurm` without a cluster: its refusals (one line, exit 2) and the sbatch
// command line it builds, with a stand-in sbatch on PATH that records its arguments; and
// `cellspread status` on a folder that holds a complete, a failed, a running and then a
// checkpointed run. The real cluster's tests are tests/test_slurm.sh (label `slurm`).

#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;
using cli_test::read_text;
using cli_test::run_cli;
using cli_test::ScratchFolder;
using cli_test::spawn_shell;
using cli_test::wait_exit;

const std::string kStudies = std::string(CELLSPREAD_SOURCE_DIR) + "/studies";
const std::string kSweepStudy = std::string(CELLSPREAD_SOURCE_DIR) + "/tests/data/slurm_sweep.toml";

/// PATH set to `folders` for the life of the object (the shell run_cli starts is /bin/sh by its
/// path, and the program by its absolute path, so neither needs PATH).
class PathOverride {
 public:
  explicit PathOverride(const std::string& folders) {
    const char* old = std::getenv("PATH");
    old_ = old ? old : "";
    ::setenv("PATH", folders.c_str(), 1);
  }
  ~PathOverride() { ::setenv("PATH", old_.c_str(), 1); }
  PathOverride(const PathOverride&) = delete;
  PathOverride& operator=(const PathOverride&) = delete;

 private:
  std::string old_;
};

/// A stand-in sbatch in `folder`/bin: writes its arguments, one a line, to `folder`/sbatch.args
/// and answers `answer` with exit `code`.
fs::path fake_sbatch(const ScratchFolder& scratch, const std::string& answer, int code) {
  const fs::path bin = scratch.path() / "bin";
  fs::create_directories(bin);
  scratch.write("bin/sbatch", "#!/bin/sh\nfor a in \"$@\"; do echo \"$a\"; done > '" +
                                  (scratch.path() / "sbatch.args").string() + "'\necho '" + answer + "'\nexit " +
                                  std::to_string(code) + "\n");
  fs::permissions(bin / "sbatch", fs::perms::owner_all);
  return bin;
}

void expect_one_line_refusal(const cli_test::CliResult& result, const std::string& names) {
  EXPECT_EQ(result.exit_code, 2) << result.err;
  EXPECT_NE(result.err.find(names), std::string::npos) << result.err;
  ASSERT_FALSE(result.err.empty());
  EXPECT_EQ(result.err.find('\n'), result.err.size() - 1) << result.err;
}

TEST(SlurmCli, BadSchedulerOptionsAreRefusedInOneLine) {
  ScratchFolder scratch("slurm-cli");
  const std::string out = " --out '" + (scratch.path() / "out").string() + "'";
  expect_one_line_refusal(run_cli("run '" + kSweepStudy + "' --scheduler pbs" + out, scratch.path()), "--scheduler");
  expect_one_line_refusal(run_cli("run '" + kSweepStudy + "' --partition debug" + out, scratch.path()),
                          "--partition: only with --scheduler slurm");
  expect_one_line_refusal(run_cli("run '" + kSweepStudy + "' --sbatch-arg=--qos=long" + out, scratch.path()),
                          "--sbatch-arg: only with --scheduler slurm");
  {
    const PathOverride no_slurm((scratch.path() / "empty").string());
    expect_one_line_refusal(run_cli("run '" + kSweepStudy + "' --scheduler slurm" + out, scratch.path()),
                            "--scheduler slurm: sbatch not found on PATH");
    expect_one_line_refusal(run_cli("figures --scheduler slurm" + out, scratch.path()),
                            "--scheduler slurm: sbatch not found on PATH");
  }
  expect_one_line_refusal(run_cli("run '" + kSweepStudy + "' --slurm-task" + out, scratch.path()),
                          "SLURM_ARRAY_TASK_ID");
  const PathOverride with_sbatch(fake_sbatch(scratch, "42", 0).string() + ":/usr/bin:/bin");
  expect_one_line_refusal(run_cli("run '" + kSweepStudy + "' --scheduler slurm --case theta50" + out, scratch.path()),
                          "drop --case");
  expect_one_line_refusal(run_cli("run '" + kStudies + "/droplet2d.toml' --scheduler slurm" + out, scratch.path()),
                          "declares none");
  expect_one_line_refusal(run_cli("figures --scheduler slurm --draw-only" + out, scratch.path()), "--draw-only");
  // A bad case is refused before anything is submitted.
  expect_one_line_refusal(run_cli("run '" + kSweepStudy + "' --scheduler slurm --set interface.theta_young_deg=90" + out,
                                  scratch.path()),
                          "theta_young_deg");
  EXPECT_FALSE(fs::exists(scratch.path() / "sbatch.args"));
}

TEST(SlurmCli, SubmitsTheCasesNotCompleteAsOneRequeueableArray) {
  ScratchFolder scratch("slurm-submit");
  const fs::path out = scratch.path() / "out";
  // Case theta60 complete beforehand (a much shorter run, complete all the same): not submitted.
  const auto done = run_cli("run '" + kSweepStudy + "' --case theta60 --set time.t_end=2e-8 -q --out '" +
                                (out / "theta60").string() + "'",
                            scratch.path());
  ASSERT_EQ(done.exit_code, 0) << done.err;
  const PathOverride with_sbatch(fake_sbatch(scratch, "4711", 0).string() + ":/usr/bin:/bin");
  const auto submitted = run_cli("run '" + kSweepStudy + "' --scheduler slurm --partition short --time 1:00:00 -j 1 "
                                 "--sbatch-arg=--qos=test --threads-per-task 2 --out '" + out.string() + "'",
                                 scratch.path());
  ASSERT_EQ(submitted.exit_code, 0) << submitted.err;
  EXPECT_NE(submitted.out.find("submitted 2 of 3 cases as SLURM job array 4711"), std::string::npos) << submitted.out;
  const std::string arguments = read_text(scratch.path() / "sbatch.args");
  for (const std::string& expected : std::vector<std::string>{
           "--array=0,2%1\n", "--requeue\n", "--signal=B:TERM@60\n", "--partition=short\n", "--time=1:00:00\n",
        "--qos=test\n", "--cpus-per-task=2\n", "--open-mode=append\n", (out / ".slurm/sweep.sbatch\n").string()}) {
    EXPECT_NE(arguments.find(expected), std::string::npos) << expected << " not in\n" << arguments;
  }
  const std::string script = read_text(out / ".slurm" / "sweep.sbatch");
  EXPECT_NE(script.find("--slurm-task --out '" + out.string() + "'"), std::string::npos) << script;
  EXPECT_NE(script.find("scontrol requeue"), std::string::npos) << script;
  const std::string jobs = read_text(out / ".slurm" / "jobs");
  EXPECT_EQ(jobs, "4711_0\ttheta50\n4711_2\ttheta70\n");

  // sbatch's refusal is the command's, in one line.
  const PathOverride refusing(fake_sbatch(scratch, "sbatch: error: invalid partition specified: nope", 1).string() +
                              ":/usr/bin:/bin");
  expect_one_line_refusal(run_cli("run '" + kSweepStudy + "' --scheduler slurm --partition nope --out '" +
                                      (scratch.path() / "other").string() + "'",
                                  scratch.path()),
                          "invalid partition specified: nope");
}

/// The line of `status` output that lists `name`.
std::string line_of(const std::string& status, const std::string& name) {
  const std::size_t at = status.find("\n  " + name + " ");
  if (at == std::string::npos) return "";
  return status.substr(at + 1, status.find('\n', at + 1) - at - 1);
}

TEST(Status, TellsCompleteFailedRunningAndCheckpointedRunsApart) {
  ScratchFolder scratch("status");
  const fs::path sweep = scratch.path() / "sweep";
  const std::string drop = "run '" + kStudies + "/demo_shear_drop2d.toml' -q --set time.t_end=2e-8 ";
  ASSERT_EQ(run_cli(drop + "--out '" + (sweep / "complete").string() + "'", scratch.path()).exit_code, 0);
  // A fixed step 50x the critical one, allowed to blow up: the run fails, its reason recorded.
  const auto failed = run_cli(drop + "--set time.dt=1.5e-8 --set time.allow_unstable=true --out '" +
                                  (sweep / "failed").string() + "'",
                              scratch.path());
  ASSERT_EQ(failed.exit_code, 4) << failed.err;
  // A droplet that would take minutes: running while we look, then stopped with its checkpoint.
  const fs::path running = sweep / "running";
  const pid_t child = spawn_shell("run '" + kStudies + "/droplet2d.toml' -q --set time.t_end=1e-4 "
                                "--set mesh.cell_core_cells=6 --set mesh.cell_shell_layers=3 --set mesh.substrate_core_cells=6 "
                                "--set mesh.substrate_ring_layers=3 --set mesh.substrate_layers=2 --out '" +
                                    running.string() + "'",
                                scratch.path(), "running");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(running / "results.h5") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(fs::exists(running / "results.h5")) << read_text(scratch.path() / "running.err");

  const auto status = run_cli("status '" + sweep.string() + "'", scratch.path());
  EXPECT_EQ(status.exit_code, 0) << status.err;
  EXPECT_NE(status.out.find("3 runs"), std::string::npos) << status.out;
  EXPECT_NE(line_of(status.out, "complete").find("complete      t = 2e-08 / 2e-08 s (100 %)"), std::string::npos)
      << status.out;
  EXPECT_NE(line_of(status.out, "failed").find("failed        step "), std::string::npos) << status.out;
  EXPECT_NE(line_of(status.out, "failed").find("unstable"), std::string::npos) << status.out;
  const std::string running_line = line_of(status.out, "running");
  EXPECT_NE(running_line.find("running       t = "), std::string::npos) << status.out;
  EXPECT_NE(running_line.find("/ 0.0001 s"), std::string::npos) << status.out;
  EXPECT_NE(running_line.find("steps/s"), std::string::npos) << status.out;
  EXPECT_NE(running_line.find("pid " + std::to_string(child)), std::string::npos) << status.out;

  ::kill(child, SIGTERM);
  ASSERT_EQ(wait_exit(child), 143) << read_text(scratch.path() / "running.err");
  const auto stopped = run_cli("status '" + sweep.string() + "'", scratch.path());
  const std::string checkpointed_line = line_of(stopped.out, "running");
  EXPECT_NE(checkpointed_line.find("checkpointed  t = "), std::string::npos) << stopped.out;
  EXPECT_NE(checkpointed_line.find("cellspread run --resume"), std::string::npos) << stopped.out;

  // One run folder alone is listed as itself.
  const auto single = run_cli("status '" + (sweep / "complete").string() + "'", scratch.path());
  EXPECT_NE(single.out.find("1 run (1 complete)"), std::string::npos) << single.out;
  expect_one_line_refusal(run_cli("status '" + (scratch.path() / "nothing").string() + "'", scratch.path()),
                          "no such folder");
}

}  // namespace
