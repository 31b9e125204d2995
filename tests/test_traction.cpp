// The substrate top's traction output (observe/traction.hpp, scene substrate_traction): the
// tributary areas, Newton's third law between the cell and the substrate's top (the net traction
// is minus the loads' net force on the cell), a trajectory that the output leaves bitwise the same,
// and the fields and numbers a run's snapshots store. The layer under a pressure patch against
// its Fourier solution is verification/traction_layer_pressure_patch.cpp.

#include "cli_runner.hpp"
#include "helpers/bodies.hpp"
#include "io/hdf5.hpp"
#include "mesh/box.hpp"
#include "observe/traction.hpp"
#include "params/study.hpp"
#include "scene/scene.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

namespace cellspread {
namespace {

const std::string kStudies = std::string(CELLSPREAD_SOURCE_DIR) + "/studies/";

TEST(TractionMeasure, TributaryAreasSumToTheTopsArea) {
  const Mesh<2> strip = make_box<2>(Vec<2>(0.0, -1e-6), Vec<2>(3e-6, 0.0), {7, 2});
  double length = 0.0;
  for (const double a : tributary_areas<2>(strip, strip.face_sets.at("y+"))) length += a;
  // Exact quadrature of N_a |a| (constant |a|): round-off of 8 additions.
  EXPECT_NEAR(length, 3e-6, 1e-20);
  const Mesh<3> block = make_box<3>(Vec<3>(0.0, 0.0, -1e-6), Vec<3>(2e-6, 3e-6, 0.0), {4, 5, 1});
  double area = 0.0;
  for (const double a : tributary_areas<3>(block, block.face_sets.at("z+"))) area += a;
  EXPECT_NEAR(area, 6e-12, 1e-26);
  // Revolved: the strip 0 <= r <= R sweeps the disc pi R^2 (N_a r is quadratic: 2 points exact).
  double disc = 0.0;
  for (const double a : tributary_areas<2>(strip, strip.face_sets.at("y+"), SurfaceGeometry::revolved)) disc += a;
  EXPECT_NEAR(disc, std::numbers::pi * 9e-12, 1e-25);
}

TEST(TractionMeasure, HeldComponentsCarryNoTraction) {
  // A strip's top under a uniform load (1, -2) N/m per node, its first node held along x (a roller):
  // that node's x load goes to the support, so it is no traction and not in the net force.
  const Mesh<2> strip = make_box<2>(Vec<2>(0.0, -1e-6), Vec<2>(4e-6, 0.0), {4, 1});
  BodyState<2> body = fixtures::body_at_rest<2>("substrate", strip, 1.0);
  const auto& top = strip.face_sets.at("y+");
  const std::vector<int> nodes = face_set_nodes<2>(top);
  std::vector<Vec<2>> forces(strip.nodes.size(), Vec<2>::Zero());
  for (const int node : nodes) forces[node] = Vec<2>(1.0, -2.0);
  body.fixed[nodes.front()] = 0x1;
  const SurfaceTraction<2> view = surface_traction<2>(body, top, forces);
  EXPECT_EQ(view.traction[nodes.front()][0], 0.0);
  EXPECT_LT(view.traction[nodes.front()][1], 0.0);
  EXPECT_DOUBLE_EQ(view.net_force[0], static_cast<double>(nodes.size() - 1));
  EXPECT_DOUBLE_EQ(view.net_force[1], -2.0 * static_cast<double>(nodes.size()));
}

/// The scene of `study_file` (with `overrides`) after `steps` steps of its integrator.
template <int dim>
Scene<dim> scene_after(const std::string& study_file, const std::vector<std::string>& overrides, int steps) {
  const Study study = load_study(kStudies + study_file, overrides);
  Scene<dim> scene = build_scene<dim>(study.parameters);
  LeapfrogIntegrator<dim> integrator(scene.state, scene.terms, integrator_options(study.parameters));
  integrator.initialize();
  for (int n = 0; n < steps; ++n) integrator.step();
  return scene;
}

/// The loads' net force on the cell, and the largest nodal force of theirs on it (the scale of
/// the round-off in the sums).
template <int dim>
std::pair<Vec<dim>, double> loads_on_cell(Scene<dim>& scene) {
  BodyForces<dim> forces(scene.state.bodies.size());
  for (std::size_t b = 0; b < forces.size(); ++b) forces[b].assign(scene.state.bodies[b].x.size(), Vec<dim>::Zero());
  for (ForceTerm<dim>* term : scene.substrate_loads) term->add_forces(scene.state, forces);
  Vec<dim> net = Vec<dim>::Zero();
  double largest = 0.0;
  for (const Vec<dim>& f : forces[0]) {
    net += f;
    largest = std::max(largest, f.norm());
  }
  return {net, largest};
}

template <int dim>
void expect_third_law(Scene<dim>& scene, bool revolved) {
  ASSERT_EQ(scene.substrate_loads.size(), 2u);  // the interface tensions and the adhesion
  const SurfaceTraction<dim> view = substrate_traction(scene);
  const auto [on_cell, largest] = loads_on_cell(scene);
  ASSERT_GT(largest, 0.0);
  // The loads' energies are invariant under a common translation: their forces on the two
  // bodies sum to zero up to the round-off of the two sums of N nodal forces, at most
  // N eps max|f| each (the measured gap is 1e-3 of this bound or less).
  const double tolerance =
      2.0 * static_cast<double>(scene.state.bodies[0].x.size()) * std::numeric_limits<double>::epsilon() * largest;
  for (int d = revolved ? dim - 1 : 0; d < dim; ++d) EXPECT_NEAR(view.net_force[d], -on_cell[d], tolerance) << d;
  // And they are not zero: the cell is drawn to the substrate (adhesion), the top pulled up.
  EXPECT_GT(std::fabs(view.net_force[dim - 1]), 1e6 * tolerance);
  // The strain energy is that of the top's displacement under these forces: finite, and the
  // top nodes alone carry traction.
  EXPECT_TRUE(std::isfinite(view.strain_energy));
  const auto& top = scene.state.bodies[1].reference.node_sets.at("top");
  for (std::size_t i = 0; i < view.traction.size(); ++i) {
    if (!std::binary_search(top.begin(), top.end(), static_cast<int>(i))) {
      EXPECT_EQ(view.traction[i].norm(), 0.0) << i;
    }
  }
}

TEST(SubstrateTraction, NetTractionIsMinusTheLoadsNetForceOnTheCellIn2D) {
  Scene<2> scene = scene_after<2>("droplet2d.toml", {"time.t_end=1e-8"}, 20);
  expect_third_law(scene, false);
}

TEST(SubstrateTraction, NetTractionIsMinusTheLoadsNetForceOnTheCellIn3D) {
  Scene<3> scene = scene_after<3>("fig7_9_fast.toml", {"time.t_end=1e-8"}, 4);
  expect_third_law(scene, false);
}

TEST(SubstrateTraction, NetAxialTractionIsMinusTheLoadsOnTheCellInTheTwin) {
  Scene<2> scene = scene_after<2>("fig7_9_twin.toml", {"time.t_end=1e-8"}, 20);
  expect_third_law(scene, true);
  // Rings: the radial part of the net force is no force (it cancels around each ring).
  EXPECT_EQ(substrate_traction(scene).net_force[0], 0.0);
}

TEST(SubstrateTraction, LeavesTheTrajectoryBitwiseTheSame) {
  const Study study = load_study(kStudies + "droplet2d.toml", {"time.t_end=1e-8"});
  const auto positions_after = [&](bool observe) {
    Scene<2> scene = build_scene<2>(study.parameters);
    LeapfrogIntegrator<2> integrator(scene.state, scene.terms, integrator_options(study.parameters));
    integrator.initialize();
    for (int n = 0; n < 40; ++n) {
      integrator.step();
      if (observe) (void)substrate_traction(scene);
    }
    std::vector<Vec<2>> x = scene.state.bodies[0].x;
    x.insert(x.end(), scene.state.bodies[1].x.begin(), scene.state.bodies[1].x.end());
    return x;
  };
  const std::vector<Vec<2>> plain = positions_after(false);
  const std::vector<Vec<2>> observed = positions_after(true);
  ASSERT_EQ(plain.size(), observed.size());
  EXPECT_EQ(std::memcmp(plain.data(), observed.data(), plain.size() * sizeof(Vec<2>)), 0);
}

TEST(SubstrateTraction, SnapshotsStoreTheFieldsAndTheSummary) {
  const cli_test::ScratchFolder scratch("traction-snapshots");
  const auto out = scratch.path() / "out";
  const auto result = cli_test::run_cli("run '" + kStudies + "droplet2d.toml' -q --set time.t_end=2e-8"
                                        " --set output.snapshot_interval=1e-8 --out '" + out.string() + "'",
                                        scratch.path());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto file = io::H5File::open_read_only(out / "results.h5");
  for (const char* snapshot : {"000000", "000002"}) {
    const std::string group = std::string("/snapshots/") + snapshot + "/substrate/";
    const auto displacement = file.read_dataset<double>(group + "displacement");
    const auto traction = file.read_dataset<double>(group + "traction");
    const auto coordinates = file.read_dataset<double>(group + "coordinates");
    ASSERT_EQ(displacement.data.size(), coordinates.data.size());
    ASSERT_EQ(traction.data.size(), coordinates.data.size());
    EXPECT_EQ(file.read_attribute<std::string>(group + "traction", "units"), "Pa");
    const auto energy = file.read_dataset<double>(group + "traction_energy_J").data;
    ASSERT_EQ(energy.size(), 1u);
    EXPECT_TRUE(std::isfinite(energy[0]));
    EXPECT_EQ(file.read_attribute<std::string>(group + "traction_energy_J", "units"), "J/m");
    EXPECT_EQ(file.read_dataset<double>(group + "net_traction_N").data.size(), 2u);
  }
  // At t = 0 nothing has moved: u = 0, U = 0.
  for (const double u : file.read_dataset<double>("/snapshots/000000/substrate/displacement").data) EXPECT_EQ(u, 0.0);
  // The index shows both fields on the substrate's grid.
  const std::string index = cli_test::read_text(out / "results.xdmf");
  EXPECT_NE(index.find("Name=\"traction\""), std::string::npos);
  EXPECT_NE(index.find("Name=\"displacement\""), std::string::npos);
}

}  // namespace
}  // namespace cellspread
