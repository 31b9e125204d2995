// The time loop through `cellspread run`: series and snapshots written, a fixed dt above a
// critical step refused before any output, a failing run caught with its last good state
// written, and results bitwise equal for 1 and 2 threads.

#include "cli_runner.hpp"
#include "io/hdf5.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace {

using cellspread::io::H5File;

/// /provenance wall_seconds, steps and peak_rss_MiB, present and sane for a run that ended
/// after `steps_lower_bound` or more steps (no timing asserted: only signs and loose bounds).
void expect_run_cost(const H5File& file, long long steps_lower_bound) {
  const double wall = file.read_attribute<double>("/provenance", "wall_seconds");
  EXPECT_GT(wall, 0.0);
  // An hour: these runs take about a second; only a unit slip (ms, us) would pass it.
  EXPECT_LT(wall, 3600.0);
  const auto steps = file.read_attribute<std::int64_t>("/provenance", "steps");
  EXPECT_GE(steps, steps_lower_bound);
  // The program, the HDF5 library and the meshes take megabytes; a KiB / bytes slip reads 1e3 x off.
  const double rss = file.read_attribute<double>("/provenance", "peak_rss_MiB");
  EXPECT_GT(rss, 1.0);
  EXPECT_LT(rss, 4096.0);
}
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
  // A planar 2D run is no meridian: no 3D copies, its index in the plane (XY, 2-component vectors).
  EXPECT_FALSE(file.exists("/snapshots/000000/cell/coordinates_xyz"));
  EXPECT_FALSE(file.exists("/snapshots/000001/cell/velocity_xyz"));
  const std::string index = cli_test::read_text(out / "results.xdmf");
  EXPECT_NE(index.find("<Geometry GeometryType=\"XY\">"), std::string::npos);
  EXPECT_EQ(index.find("GeometryType=\"XYZ\""), std::string::npos);
  EXPECT_EQ(index.find("_xyz"), std::string::npos);
  // The step series' last row (written at t_end) is the step count the provenance reports.
  const auto last_step = static_cast<std::int64_t>(file.read_dataset<double>("/series/step").data.back());
  expect_run_cost(file, last_step);
  EXPECT_EQ(file.read_attribute<std::int64_t>("/provenance", "steps"), last_step);
  // An explicit run takes no implicit kicks: no iteration count is claimed.
  EXPECT_FALSE(file.has_attribute("/provenance", "implicit_iterations_per_kick"));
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
  // A failed run reports what it cost too (at least one good step before the failure).
  expect_run_cost(file, 1);
}

/// Largest displacement of the substrate's nodes at the run's last snapshot, m, and the mean
/// horizontal displacement of its side nodes (outward positive; in 2D the side is x = +-R).
struct SideMotion {
  double largest = 0.0;
  double side_outward = 0.0;
};
SideMotion substrate_motion(const H5File& file) {
  const auto reference = file.read_dataset<double>("/mesh/substrate/coordinates");
  const auto last = file.read_dataset<double>("/snapshots/" + file.children("/snapshots").back() +
                                              "/substrate/coordinates");
  const std::size_t dim = reference.dims.at(1);
  double radius = 0.0;
  for (std::size_t n = 0; n < reference.dims[0]; ++n) radius = std::max(radius, std::abs(reference.data[n * dim]));
  SideMotion motion;
  int side_nodes = 0;
  for (std::size_t n = 0; n < reference.dims[0]; ++n) {
    double squared = 0.0;
    for (std::size_t d = 0; d < dim; ++d) {
      const double u = last.data[n * dim + d] - reference.data[n * dim + d];
      squared += u * u;
    }
    motion.largest = std::max(motion.largest, std::sqrt(squared));
    const double x = reference.data[n * dim];
    if (std::abs(std::abs(x) - radius) < 1e-3 * radius) {
      motion.side_outward += (last.data[n * dim] - x) * (x > 0 ? 1.0 : -1.0);
      ++side_nodes;
    }
  }
  motion.side_outward /= std::max(side_nodes, 1);
  return motion;
}

// The substrate is a truncated layer: on rollers at its side (the default) its top's uniform
// tension gamma_ms does nothing, since the area of a flat tiled top depends on its rim alone;
// with a free side the rim is pulled inward by the line force gamma_ms (the artefact that
// collapsed the rim elements of the paper-mesh case I, E = 40 kPa). The cell is 20 um up, out of
// every term's reach (adhesion cutoff 5 sigma0 = 5 um, contact band 2.3 sigma0).
TEST(Dynamics, SubstrateOnRollersStaysAtRestUnderItsTopTension) {
  const ScratchFolder scratch("dyn-side");
  const std::string common = " -q --set cell.initial_gap=2e-5 --set substrate.youngs_modulus=4e4"
                             " --set time.t_end=4e-7 --set output.snapshot_interval=4e-7";
  const auto roller_side = scratch.path() / "roller";
  const auto free_side = scratch.path() / "free";
  auto result = run_cli("run '" + kStudies + "droplet2d.toml'" + common + " --out '" + roller_side.string() + "'",
                        scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  result = run_cli("run '" + kStudies + "droplet2d.toml'" + common + " --set substrate.side_support=free --out '" +
                       free_side.string() + "'",
                   scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const SideMotion held = substrate_motion(H5File::open_read_only(roller_side / "results.h5"));
  const SideMotion released = substrate_motion(H5File::open_read_only(free_side / "results.h5"));
  // Rollers: the top's forces cancel node by node up to round-off (gamma_ms x 1e-16 relative);
  // over 0.4 us that moves nothing by more than 1e-15 m (the free rim moves ~1e-7 m).
  EXPECT_LT(held.largest, 1e-15);
  // Free: the rim moves inward, by tens of nanometres within 0.4 us at E = 40 kPa.
  EXPECT_LT(released.side_outward, -1e-8);
}

/// Runs the paper's meshes (the cell's 4000 elements: above the 512 of the operator's partition,
/// so the operator passes and the conjugate gradients' node loops and sums really run on two
/// parts, util/thread_partition.hpp), all physics, a few steps, IMEX plus `extra`, on one and two
/// threads, and asserts the series and the mean CG iterations bitwise equal.
void expect_implicit_run_bitwise_equal_on_one_and_two_threads(const std::string& name, const std::string& extra) {
  const ScratchFolder scratch(name);
  const std::string common = "run '" + kStudies +
                             "fig7_9_spreading.toml' -q --set time.scheme=imex "
                             "--set cell.bulk_modulus=1.375e7 --set interface.gamma_actin=0 "
                             "--set time.t_end=6e-9 --set output.series_every_steps=1 " + extra + " --out '";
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
  for (const char* dataset : {"/series/energy_kinetic_J", "/series/energy_stored_J", "/series/energy_dissipated_J",
                              "/series/spreading_area_m2"}) {
    EXPECT_EQ(a.read_dataset<double>(dataset).data, b.read_dataset<double>(dataset).data) << dataset;
  }
  // The kicks' mean CG iterations: the same on both team sizes (the same iterates), at least one
  // (every kick starts from v, a force acts) and below the default cap of 500 (none failed).
  const double iterations = a.read_attribute<double>("/provenance", "implicit_iterations_per_kick");
  EXPECT_EQ(iterations, b.read_attribute<double>("/provenance", "implicit_iterations_per_kick"));
  EXPECT_GE(iterations, 1.0);
  EXPECT_LT(iterations, 500.0);
  // The same per body (the cell always kicks implicitly here; the substrate with its bulk).
  ASSERT_TRUE(a.has_attribute("/provenance", "implicit_iterations_per_kick_cell"));
  for (const char* body : {"implicit_iterations_per_kick_cell", "implicit_iterations_per_kick_substrate"}) {
    ASSERT_EQ(a.has_attribute("/provenance", body), b.has_attribute("/provenance", body)) << body;
    if (a.has_attribute("/provenance", body)) {
      EXPECT_EQ(a.read_attribute<double>("/provenance", body), b.read_attribute<double>("/provenance", body)) << body;
    }
  }
}

TEST(Dynamics, ImplicitViscosityIsBitwiseEqualOnOneAndTwoThreads) {
  expect_implicit_run_bitwise_equal_on_one_and_two_threads("dyn-implicit-threads", "");
}

TEST(Dynamics, ImplicitSubstrateBulkIsBitwiseEqualOnOneAndTwoThreads) {
  // Two bodies with implicit kicks: on two threads they run side by side, one thread each
  // (ImplicitKick::kick_bodies), on one in turn. The substrate starts compressed
  // by 1e-3, so its kick has work to do (the cell is still 1 um above it).
  expect_implicit_run_bitwise_equal_on_one_and_two_threads(
      "dyn-implicit-substrate-threads", "--set time.scheme=imex_substrate_bulk --set substrate.initial_compression=1e-3");
}

TEST(Dynamics, NodalBlockPreconditionerIsBitwiseEqualOnOneAndTwoThreads) {
  // time.implicit_preconditioner = nodal_block on both implicit bodies (the cell with its bulk,
  // the compressed substrate): the inverse blocks are per node, so the team size changes nothing.
  expect_implicit_run_bitwise_equal_on_one_and_two_threads(
      "dyn-nodal-block-threads", "--set time.scheme=imex_both_bulks "
                                 "--set substrate.initial_compression=1e-3 --set time.implicit_preconditioner=nodal_block");
}

TEST(Dynamics, NodalBlockAndDiagonalPreconditionersSolveTheSameKicks) {
  // Both preconditioners solve the same kick equations; at a CG tolerance of 1e-11 the runs must
  // agree far below what any output reads. The kicks' error is ~1e-11 of the right-hand side
  // times the operator's condition number (M + k C' at these steps: < 1e3): 1e-8 relative at
  // most, so the series agree to 1e-7 of their scale.
  const ScratchFolder scratch("dyn-preconditioners");
  const std::string common = "run '" + kStudies +
                             "fig7_9_spreading.toml' -q --set time.scheme=imex_both_bulks "
                             "--set substrate.initial_compression=1e-3 "
                             "--set cell.bulk_modulus=1.375e7 --set interface.gamma_actin=0 --set time.implicit_tolerance=1e-11 "
                             "--set time.t_end=6e-9 --set output.series_every_steps=1 ";
  for (const std::string name : {"diagonal", "nodal_block"}) {
    ASSERT_EQ(std::system(("OMP_NUM_THREADS=2 '" + std::string(CELLSPREAD_EXE) + "' " + common +
                           "--set time.implicit_preconditioner=" + name + " --out '" + (scratch.path() / name).string() +
                           "' >/dev/null 2>&1")
                              .c_str()),
              0)
        << name;
  }
  const auto diagonal = H5File::open_read_only(scratch.path() / "diagonal" / "results.h5");
  const auto block = H5File::open_read_only(scratch.path() / "nodal_block" / "results.h5");
  for (const char* dataset : {"/series/energy_kinetic_J", "/series/energy_stored_J", "/series/cell_extent_m"}) {
    const auto a = diagonal.read_dataset<double>(dataset).data;
    const auto b = block.read_dataset<double>(dataset).data;
    ASSERT_EQ(a.size(), b.size()) << dataset;
    double scale = 0.0, difference = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      scale = std::max(scale, std::abs(a[i]));
      difference = std::max(difference, std::abs(a[i] - b[i]));
    }
    ASSERT_GT(scale, 0.0) << dataset;
    EXPECT_LT(difference, 1e-7 * scale) << dataset;
    // Other iterates: the option does something (the kinetic energy reads the velocities' last bits).
    if (std::string(dataset) == "/series/energy_kinetic_J") {
      EXPECT_GT(difference, 0.0);
    }
  }
}

TEST(Dynamics, RezoneIntervalInTimeMatchesTheStepCountAtAFixedStep) {
  // mesh.cell_smoothing_interval: a rezone after each step that crosses a multiple of it. At a
  // fixed step dt an interval just under 10 dt (by 1e-9 of it, far above the accumulated time's
  // round-off of ~100 ulp) rezones after the same steps as cell_smoothing_every_steps = 10: the
  // runs must be bitwise equal, and differ from one without rezones (the rezones do something:
  // the neighbour-mean target moves the sheared drop's graded interior).
  const ScratchFolder scratch("dyn-rezone-interval");
  const std::string common = "run '" + kStudies +
                             "demo_shear_drop3d.toml' -q --set time.dt=5e-10 --set time.t_end=5e-8 "
                             "--set mesh.cell_smoothing_target=neighbour_mean ";
  const std::vector<std::pair<std::string, std::string>> runs = {
      {"steps", "--set mesh.cell_smoothing_every_steps=10"},
      {"time", "--set mesh.cell_smoothing_interval=4.99999999e-9"},
      {"none", ""}};
  for (const auto& [name, extra] : runs) {
    ASSERT_EQ(std::system(("OMP_NUM_THREADS=1 '" + std::string(CELLSPREAD_EXE) + "' " + common + extra + " --out '" +
                           (scratch.path() / name).string() + "' >/dev/null 2>&1")
                              .c_str()),
              0)
        << name;
  }
  const auto steps = H5File::open_read_only(scratch.path() / "steps" / "results.h5");
  const auto time = H5File::open_read_only(scratch.path() / "time" / "results.h5");
  const auto none = H5File::open_read_only(scratch.path() / "none" / "results.h5");
  for (const char* dataset : {"/series/min_scaled_jacobian", "/series/energy_kinetic_J", "/series/cell_extent_m"}) {
    EXPECT_EQ(steps.read_dataset<double>(dataset).data, time.read_dataset<double>(dataset).data) << dataset;
  }
  EXPECT_NE(steps.read_dataset<double>("/series/min_scaled_jacobian").data,
            none.read_dataset<double>("/series/min_scaled_jacobian").data);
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
