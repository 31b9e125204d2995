// The time loop through `cellspread run`: series and snapshots written, a fixed dt above a
// critical step refused before any output, a failing run caught with its last good state
// written, and results bitwise equal for 1 and 2 threads.

#include "cli_runner.hpp"
#include "io/hdf5.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

namespace {

using cellspread::io::H5File;
using cli_test::run_cli;
using cli_test::ScratchFolder;

const std::string kStudies = std::string(CELLSPREAD_SOURCE_DIR) + "/studies/";

TEST(Dynamics, ShearDropRunWritesSeriesAndSnapshots) {
  const ScratchFolder scratch("dyn-shear");
  const auto out = scratch.path() / "out";
  const auto result = run_cli("run '" + kStudies + "demo_shear_drop2d.toml' -q --set time.t_end=2e-7 --out '" +
                                  out.string() + "'",
                              scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto file = H5File::open_read_only(out / "results.h5");
  EXPECT_EQ(file.read_attribute<std::string>("/provenance", "status"), "complete");
  const auto time = file.read_dataset<double>("/series/time");
  ASSERT_GE(time.data.size(), 2u);
  // The loop lands on t_end exactly (its last step is shortened): round-off only.
  EXPECT_NEAR(time.data.back(), 2e-7, 1e-18);
  const auto kinetic = file.read_dataset<double>("/series/energy_kinetic_J");
  // Viscosity only takes energy out: kinetic energy decays.
  EXPECT_LT(kinetic.data.back(), kinetic.data.front());
  EXPECT_TRUE(file.exists("/snapshots/000000/cell/coordinates"));
  EXPECT_TRUE(file.exists("/snapshots/000001/cell/velocity"));
}

TEST(Dynamics, FixedStepAboveTheCriticalStepIsRefusedBeforeOutput) {
  const ScratchFolder scratch("dyn-refused");
  const auto out = scratch.path() / "out";
  const auto result = run_cli("run '" + kStudies + "demo_shear_drop2d.toml' -q --set time.dt=1e-8 --out '" +
                                  out.string() + "'",
                              scratch.path());
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(result.err.find("exceeds the critical step of cell_acoustic"), std::string::npos) << result.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(Dynamics, UnstableRunIsCaughtAndItsLastGoodStateWritten) {
  const ScratchFolder scratch("dyn-unstable");
  const auto out = scratch.path() / "out";
  const auto result = run_cli("run '" + kStudies + "demo_shear_drop2d.toml' -q --set time.dt=1e-9"
                                  " --set time.allow_unstable=true --out '" + out.string() + "'",
                              scratch.path());
  EXPECT_EQ(result.exit_code, 4) << result.err;
  EXPECT_NE(result.err.find("run failed at step"), std::string::npos) << result.err;
  const auto file = H5File::open_read_only(out / "results.h5");
  const std::string status = file.read_attribute<std::string>("/provenance", "status");
  EXPECT_EQ(status.rfind("failed: step", 0), 0u) << status;
  // The last snapshot holds finite positions: the last good state.
  const auto snapshots = file.children("/snapshots");
  ASSERT_GE(snapshots.size(), 2u);
  const auto last = file.read_dataset<double>("/snapshots/" + snapshots.back() + "/cell/coordinates");
  for (const double value : last.data) ASSERT_TRUE(std::isfinite(value));
}

TEST(Dynamics, ImplicitViscosityIsBitwiseEqualOnOneAndTwoThreads) {
  // The paper's meshes (4341 cell nodes: above the threads' threshold, so the conjugate
  // gradients' vector loops and sums really run on two threads), all physics, a few steps.
  const ScratchFolder scratch("dyn-implicit-threads");
  const std::string common = "run '" + kStudies +
                             "fig7_9_spreading.toml' -q --set time.implicit_viscosity=true "
                             "--set cell.bulk_modulus=1.375e7 --set interface.gamma_actin=0 "
                             "--set time.t_end=6e-9 --set output.series_every_steps=1 --out '";
  const auto one = scratch.path() / "one";
  const auto two = scratch.path() / "two";
  for (const auto& [threads, folder] : {std::pair{1, one}, std::pair{2, two}}) {
    ASSERT_EQ(std::system(("OMP_NUM_THREADS=" + std::to_string(threads) + " '" + std::string(CELLSPREAD_EXE) + "' " +
                           common + folder.string() + "' >/dev/null 2>&1")
                              .c_str()),
              0);
  }
  const auto a = H5File::open_read_only(one / "results.h5");
  const auto b = H5File::open_read_only(two / "results.h5");
  const auto dissipated = a.read_dataset<double>("/series/energy_dissipated_J").data;
  ASSERT_GE(dissipated.size(), 5u);
  EXPECT_GT(dissipated.back(), 0.0);  // the implicit viscosity's work is booked
  for (const char* dataset : {"/series/energy_kinetic_J", "/series/energy_dissipated_J", "/series/spreading_area_m2"}) {
    EXPECT_EQ(a.read_dataset<double>(dataset).data, b.read_dataset<double>(dataset).data) << dataset;
  }
}

TEST(Dynamics, OneAndTwoThreadsGiveBitwiseEqualResults) {
  const ScratchFolder scratch("dyn-threads");
  const std::string common = "run '" + kStudies + "demo_substrate_release3d.toml' -q --set time.t_end=2e-8 --out '";
  const auto one = scratch.path() / "one";
  const auto two = scratch.path() / "two";
  ASSERT_EQ(std::system(("OMP_NUM_THREADS=1 '" + std::string(CELLSPREAD_EXE) + "' " + common + one.string() +
                         "' >/dev/null 2>&1")
                            .c_str()),
            0);
  ASSERT_EQ(std::system(("OMP_NUM_THREADS=2 '" + std::string(CELLSPREAD_EXE) + "' " + common + two.string() +
                         "' >/dev/null 2>&1")
                            .c_str()),
            0);
  const auto a = H5File::open_read_only(one / "results.h5");
  const auto b = H5File::open_read_only(two / "results.h5");
  for (const char* dataset : {"/series/energy_kinetic_J", "/series/energy_stored_J", "/series/time"}) {
    EXPECT_EQ(a.read_dataset<double>(dataset).data, b.read_dataset<double>(dataset).data) << dataset;
  }
  for (const std::string& snapshot : a.children("/snapshots")) {
    for (const char* body : {"cell", "substrate"}) {
      std::string path = "/snapshots/";
      path.append(snapshot).append("/").append(body).append("/velocity");
      EXPECT_EQ(a.read_dataset<double>(path).data, b.read_dataset<double>(path).data) << path;
    }
  }
}

}  // namespace
