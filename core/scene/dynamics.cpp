#include "scene/dynamics.hpp"

#include "adhesion/adhesion_term.hpp"
#include "io/run_output.hpp"
#include "mesh/quality.hpp"
#include "nematic/nematic_term.hpp"
#include "observe/contact_line.hpp"
#include "materials/st_venant_kirchhoff.hpp"
#include "scene/initial_geometry.hpp"
#include "solver/bulk_terms.hpp"
#include "solver/explicit_integrator.hpp"
#include "solver/mesh_smoothing.hpp"
#include "util/errors.hpp"
#include "util/progress.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <numbers>
#include <optional>

namespace cellspread {

namespace {

template <int dim>
BodyState<dim> make_body(std::string name, Mesh<dim> mesh) {
  BodyState<dim> body;
  body.name = std::move(name);
  body.x = mesh.nodes;
  body.v.assign(mesh.nodes.size(), Vec<dim>::Zero());
  body.fixed.assign(mesh.nodes.size(), 0);
  body.reference = std::move(mesh);
  return body;
}

/// The instants at which snapshots are written: 0, every snapshot_interval, the listed
/// snapshot_times, and t_end; sorted and unique.
std::vector<double> snapshot_instants(const Parameters& p) {
  std::vector<double> instants{0.0};
  for (double t = p.output.snapshot_interval; t < p.time.t_end; t += p.output.snapshot_interval) {
    instants.push_back(t);
  }
  for (const double t : p.output.snapshot_times) {
    if (t <= p.time.t_end) instants.push_back(t);
  }
  instants.push_back(p.time.t_end);
  std::sort(instants.begin(), instants.end());
  instants.erase(std::unique(instants.begin(), instants.end()), instants.end());
  return instants;
}

/// The cell's contact-line measures and its worst element now.
template <int dim>
std::pair<ContactLineMeasures<dim>, double> measure_cell(const Scene<dim>& scene) {
  const BodyState<dim>& cell = scene.state.bodies[0];
  const auto& faces = cell.reference.face_sets.at("outer");
  const std::vector<double> weights = scene.tension ? scene.tension->contact_weights(scene.state)
                                                    : std::vector<double>(faces.size(), 0.0);
  Mesh<dim> current = cell.reference;
  current.nodes = cell.x;
  double worst = 1.0;
  for (int e = 0; e < current.element_count(); ++e) worst = std::min(worst, scaled_jacobian(current, e));
  return {measure_contact_line<dim>(cell.x, faces, weights), worst};
}

template <int dim>
int run_scene(const Study& study, const DerivedPhysics& derived, const std::filesystem::path& folder,
              const DynamicsOptions& options) {
  const Parameters& p = study.parameters;
  Scene<dim> scene = build_scene<dim>(p);
  IntegratorOptions integrator_options;
  integrator_options.fixed_dt = p.time.dt;
  integrator_options.safety = p.time.safety;
  integrator_options.allow_unstable = p.time.allow_unstable;
  ExplicitIntegrator<dim> integrator(scene.state, scene.terms, integrator_options);
  try {
    integrator.prepare();
  } catch (const UnstableStepError& error) {
    throw InputError(study.source + ": " + error.what());
  }

  io::RunOutput<dim> output(folder, study, derived, scene.state, integrator.term_names());
  const auto record = [&](bool snapshot) {
    const auto [measures, worst] = measure_cell(scene);
    output.append_series(scene.state, integrator.energies(), integrator.binding_limit());
    output.append_measures(measures, worst);
    if (snapshot) {
      output.write_snapshot(scene.state);
      output.write_contact_line(measures);
    }
  };
  output.write_snapshot(scene.state);
  output.write_contact_line(measure_cell(scene).first);
  integrator.start();
  record(false);

  if (!options.quiet) {
    std::string terms;
    for (const std::string& name : integrator.term_names()) terms += (terms.empty() ? "" : ", ") + name;
    std::printf("cellspread: %s: terms %s; dt %.4g s (%s), %.0f steps to t_end = %.4g s\n", study.source.c_str(),
                terms.c_str(), scene.state.dt, p.time.dt > 0.0 ? "fixed" : integrator.binding_limit().mechanism.c_str(),
                std::ceil(p.time.t_end / scene.state.dt), p.time.t_end);
    std::fflush(stdout);
  }

  // Optional ALE rezone of the cell's interior nodes between steps (off by default).
  std::optional<CellMeshSmoother<dim>> smoother;
  const int smoothing_every = p.mesh.cell_smoothing_every_steps;
  if (smoothing_every > 0) {
    const BodyState<dim>& cell = scene.state.bodies[scene.fluid->body()];
    smoother.emplace(cell.reference, cell.fixed, p.mesh.cell_smoothing_weight);
  }

  const std::vector<double> instants = snapshot_instants(p);
  std::size_t next_snapshot = 1;
  ProgressBar progress(p.time.t_end, options.quiet);
  const double time_tolerance = 1e-9 * p.time.t_end;  // round-off in accumulated time
  try {
    while (scene.state.time < p.time.t_end - time_tolerance) {
      // Land exactly on the next snapshot instant (or t_end) by shortening the last step.
      const double target = instants[std::min(next_snapshot, instants.size() - 1)];
      if (scene.state.time + scene.state.dt > target) scene.state.dt = target - scene.state.time;
      integrator.step();
      if (smoother && scene.state.step % smoothing_every == 0) {
        smoother->rezone(scene.state.bodies[scene.fluid->body()], scene.fluid->kernel(), scene.fluid->density());
      }
      const bool at_snapshot = scene.state.time >= target - time_tolerance && next_snapshot < instants.size();
      if (at_snapshot || scene.state.step % p.output.series_every_steps == 0) record(at_snapshot);
      if (at_snapshot) ++next_snapshot;
      progress.update(scene.state.step, scene.state.time);
    }
  } catch (const SimulationFailure& failure) {
    progress.finish(scene.state.step, scene.state.time);
    output.write_snapshot(scene.state);
    output.finish(std::string("failed: ") + failure.what());
    std::fprintf(stderr, "cellspread: run failed at %s; last good state (step %lld, t = %.4g s) written to %s\n",
                 failure.what(), scene.state.step, scene.state.time, output.results_path().c_str());
    return 4;
  }
  progress.finish(scene.state.step, scene.state.time);
  output.finish("complete");
  if (!options.quiet) {
    const EnergyLedger& e = integrator.energies();
    std::printf("cellspread: reached t = %.4g s in %lld steps, %.2f s wall; %d snapshots in %s\n",
                scene.state.time, scene.state.step, progress.elapsed_seconds(), output.snapshot_count(),
                output.results_path().c_str());
    std::printf("cellspread: energy kinetic %.4g J, stored %.4g J, dissipated %.4g J, balance residual %.3g J\n",
                e.kinetic, e.stored, e.dissipated, e.residual);
  }
  return 0;
}

}  // namespace

template <int dim>
Scene<dim> build_scene(const Parameters& p) {
  InitialBodies<dim> bodies = build_initial_bodies<dim>(p);
  Scene<dim> scene;

  // The cell, with the optional initial shear flow v_x = U sin(pi (z - z_c) / c).
  const auto [horizontal, vertical] = initial_semi_axes<dim>(p.cell);
  (void)horizontal;
  Vec<dim> center = Vec<dim>::Zero();
  for (const Vec<dim>& x : bodies.cell.nodes) center += x;
  center /= static_cast<double>(bodies.cell.nodes.size());
  scene.state.bodies.push_back(make_body<dim>("cell", std::move(bodies.cell)));
  {
    BodyState<dim>& cell = scene.state.bodies.back();
    for (std::size_t i = 0; i < cell.x.size(); ++i) {
      cell.v[i][0] = p.cell.initial_shear_velocity *
                     std::sin(std::numbers::pi * (cell.x[i][dim - 1] - center[dim - 1]) / vertical);
    }
    auto fluid = std::make_unique<CellFluidTerm<dim>>(
        0, cell.reference, CellFluid{p.cell.bulk_modulus, p.cell.viscosity}, p.cell.density,
        p.cell.hourglass_coefficient);
    cell.mass = fluid->lumped_masses();
    scene.fluid = fluid.get();
    scene.terms.push_back(std::move(fluid));
    // The director (Eq. 25-29): radial at t = 0, held to the outward normal on the surface.
    if (p.nematic.enabled) {
      const NematicConstants constants{p.nematic.eta, p.nematic.nu1,  p.nematic.nu2,   p.nematic.epsilon,
                                       p.nematic.gamma, p.nematic.xi, p.nematic.lambda};
      auto nematic = std::make_unique<NematicTerm<dim>>(0, cell.reference, cell.reference.face_sets.at("outer"),
                                                        constants, NematicTerm<dim>::radial_director(cell.x, center));
      scene.nematic = nematic.get();
      scene.terms.push_back(std::move(nematic));
    }
  }

  // The substrate, bottom fixed, optionally released from a compression u_z = -c z.
  if (bodies.substrate) {
    scene.state.bodies.push_back(make_body<dim>("substrate", std::move(*bodies.substrate)));
    BodyState<dim>& substrate = scene.state.bodies.back();
    for (const int node : substrate.reference.node_sets.at("bottom")) substrate.fixed[node] = kAllComponents;
    for (Vec<dim>& x : substrate.x) x[dim - 1] *= 1.0 - p.substrate.initial_compression;
    const int body = static_cast<int>(scene.state.bodies.size()) - 1;
    auto elastic = std::make_unique<SubstrateElasticTerm<dim>>(
        body, substrate.reference,
        svk_from_young_poisson(p.substrate.youngs_modulus, p.substrate.poisson_ratio), p.substrate.density);
    substrate.mass = elastic->lumped_masses();
    scene.terms.push_back(std::move(elastic));
  }

  const int substrate_body = scene.state.bodies.size() > 1 ? 1 : -1;
  const auto& cell_faces = scene.state.bodies[0].reference.face_sets.at("outer");
  using Faces = std::vector<typename Mesh<dim>::Face>;
  const Faces top_faces = substrate_body >= 0 ? scene.state.bodies[1].reference.face_sets.at("top") : Faces{};
  const double sigma0 = p.adhesion.sigma0;
  if (p.interface.enabled) {
    TensionParams tension;
    tension.gamma_cm = p.interface.gamma_cm;
    tension.gamma_cs = p.interface.gamma_cs;
    tension.gamma_ms = p.interface.gamma_ms;
    tension.gamma_actin = p.interface.gamma_actin;
    tension.actin_on_time = p.interface.gamma_actin > 0.0 ? p.interface.actin_on_time
                                                          : std::numeric_limits<double>::infinity();
    tension.contact_gap = p.interface.contact_gap_sigma0 * sigma0;
    tension.contact_transition = p.interface.contact_transition_sigma0 * sigma0;
    tension.quadrature_order = p.interface.quadrature_order;
    auto term = std::make_unique<TensionTerm<dim>>(0, cell_faces, substrate_body, top_faces, tension, p.cell.density);
    scene.tension = term.get();
    scene.terms.push_back(std::move(term));
  }
  if (substrate_body >= 0 && p.adhesion.enabled) {
    const FlatGapLaw law{p.adhesion.beta_cell, p.adhesion.beta_substrate,
                         LennardJones{p.adhesion.epsilon, p.adhesion.sigma0}};
    scene.terms.push_back(std::make_unique<AdhesionTerm<dim>>(0, substrate_body, cell_faces, top_faces, law,
                                                              p.adhesion.cutoff_sigma0 * sigma0,
                                                              p.adhesion.skin_sigma0 * sigma0,
                                                              p.adhesion.quadrature_order));
  }
  return scene;
}

int run_dynamics(const Study& study, const DerivedPhysics& derived, const std::filesystem::path& folder,
                 const DynamicsOptions& options) {
  return study.parameters.mesh.dim == 2 ? run_scene<2>(study, derived, folder, options)
                                        : run_scene<3>(study, derived, folder, options);
}

template Scene<2> build_scene<2>(const Parameters&);
template Scene<3> build_scene<3>(const Parameters&);

}  // namespace cellspread
