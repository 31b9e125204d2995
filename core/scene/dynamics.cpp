#include "scene/dynamics.hpp"

#include "cell/director_remap.hpp"
#include "cell/fluid_term.hpp"
#include "cell/nematic_term.hpp"
#include "cell/rezone.hpp"
#include "fem/q1.hpp"
#include "io/run_output.hpp"
#include "mesh/quality.hpp"
#include "observe/contact_line.hpp"
#include "scene/interrupt.hpp"
#include "scene/report.hpp"
#include "solver/leapfrog_integrator.hpp"
#include "substrate/elastic_term.hpp"
#include "util/errors.hpp"
#include "util/progress.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <cmath>
#include <limits>
#include <cstdio>
#include <numbers>
#include <optional>
#include <type_traits>

namespace cellspread {

namespace {

namespace fs = std::filesystem;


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

/// The cell's contact-line measures and its worst element now. The angle's fit leaves out the
/// band of 2 sigma0 above the contact plane, where the adhesion bends the free surface.
template <int dim>
std::pair<ContactLineMeasures<dim>, double> measure_cell(const Scene<dim>& scene, const Parameters& p) {
  const BodyState<dim>& cell = scene.state.bodies[0];
  const auto& faces = cell.reference.face_sets.at("outer");
  const std::vector<double> weights = scene.tension ? scene.tension->contact_weights(scene.state)
                                                    : std::vector<double>(faces.size(), 0.0);
  Mesh<dim> current = cell.reference;
  current.nodes = cell.x;
  double worst = 1.0;
  for (int e = 0; e < current.element_count(); ++e) worst = std::min(worst, scaled_jacobian(current, e));
  // The contact line between the nodes needs the substrate below: each surface node's gap.
  const bool with_substrate = scene.tension && scene.state.bodies.size() > 1;
  const std::vector<double> gaps = with_substrate ? scene.tension->node_gaps(scene.state) : std::vector<double>{};
  const SurfaceGeometry geometry = p.mesh.axisymmetric() ? SurfaceGeometry::revolved : SurfaceGeometry::planar;
  return {measure_contact_line<dim>(cell.x, faces, weights, 2.0 * p.adhesion.sigma0, gaps,
                                    with_substrate ? scene.tension->half_weight_gap() : 0.0, geometry),
          worst};
}

/// The fields each snapshot stores beyond coordinates and velocity: with the director on, the
/// cell's nodal h and the element fields of Eq. 43-46 (cell/nematic_term.hpp); with a substrate,
/// its nodes' displacement and the traction on its top (observe/traction.hpp).
template <int dim>
std::vector<io::SnapshotField> snapshot_field_layout(const Scene<dim>& scene) {
  std::vector<io::SnapshotField> fields;
  if (scene.nematic) {
    const int cell = scene.nematic->body();
    const int dipole_components = DipoleMoment<dim>::RowsAtCompileTime;  // 3 in 3D, the out-of-plane one in 2D
    fields.push_back({cell, "director", true, dim, "-"});
    fields.push_back({cell, "dipole", false, dipole_components, "Pa"});         // m = e_ijk sigma_jk (Eq. 43)
    fields.push_back({cell, "dipole_change", false, dipole_components, "Pa"});  // p = m - R m0 (Eq. 44)
    fields.push_back({cell, "order_parameter", false, 1, "-"});                 // cos theta-bar (Eq. 46)
  }
  if (const int substrate = scene.state.body_index("substrate"); substrate >= 0) {
    fields.push_back({substrate, "displacement", true, dim, "m"});  // u = x - X
    fields.push_back({substrate, "traction", true, dim, "Pa"});     // t on the top, 0 elsewhere
  }
  return fields;
}

template <int n, typename Vectors>
std::vector<double> flatten_rows(const Vectors& rows) {
  std::vector<double> flat;
  flat.reserve(rows.size() * n);
  for (const auto& row : rows) flat.insert(flat.end(), row.data(), row.data() + n);
  return flat;
}

/// The substrate top's TFM view now, or none without a substrate.
template <int dim>
std::optional<SurfaceTraction<dim>> traction_now(Scene<dim>& scene) {
  if (scene.state.body_index("substrate") < 0) return std::nullopt;
  return substrate_traction(scene);
}

/// The values of snapshot_field_layout now, in its order (`traction`: traction_now). Output
/// calls leave the nematic term's trajectory bitwise unchanged (its cached Laplacian is
/// recomputed where needed), and the substrate's loads' too (scene.hpp, substrate_traction).
/// A field group that cannot be computed (the last good state of a failed run: an inverted
/// element, loads that no longer evaluate) is NaN when `nan_if_unavailable`, so the snapshot
/// keeps the layout; otherwise the error propagates.
template <int dim>
std::vector<std::vector<double>> snapshot_field_values(Scene<dim>& scene,
                                                       const std::optional<SurfaceTraction<dim>>& traction,
                                                       bool nan_if_unavailable = false) {
  std::vector<std::vector<double>> values;
  const auto nan_rows = [&](int body, bool on_nodes, int components) {
    const BodyState<dim>& b = scene.state.bodies[static_cast<std::size_t>(body)];
    const std::size_t rows = on_nodes ? b.x.size() : b.reference.elements.size();
    values.emplace_back(rows * static_cast<std::size_t>(components), std::numeric_limits<double>::quiet_NaN());
  };
  if (scene.nematic) {
    constexpr int dipole_components = DipoleMoment<dim>::RowsAtCompileTime;
    try {
      const NematicElementFields<dim> elements = scene.nematic->element_fields(scene.state);
      values.push_back(flatten_rows<dim>(scene.nematic->director()));
      values.push_back(flatten_rows<dipole_components>(elements.dipole));
      values.push_back(flatten_rows<dipole_components>(elements.polarization));
      values.push_back(elements.orientation_order);
    } catch (const std::exception&) {
      if (!nan_if_unavailable) throw;
      const int cell = scene.nematic->body();
      values.clear();
      nan_rows(cell, true, dim);
      nan_rows(cell, false, dipole_components);
      nan_rows(cell, false, dipole_components);
      nan_rows(cell, false, 1);
    }
  }
  if (const int substrate = scene.state.body_index("substrate"); substrate >= 0) {
    if (traction) {
      values.push_back(flatten_rows<dim>(traction->displacement));
      values.push_back(flatten_rows<dim>(traction->traction));
    } else {
      if (!nan_if_unavailable) throw std::logic_error("snapshot: the substrate's traction was not computed");
      nan_rows(substrate, true, dim);
      nan_rows(substrate, true, dim);
    }
  }
  return values;
}


/// Everything a resumed run needs, taken between two steps (after the step's output).
template <int dim>
io::Checkpoint capture_checkpoint(const Scene<dim>& scene, const LeapfrogIntegrator<dim>& integrator,
                                  const io::RunOutput<dim>& output, std::size_t next_snapshot,
                                  double wall_seconds) {
  io::Checkpoint checkpoint;
  checkpoint.wall_seconds = wall_seconds;
  checkpoint.dim = dim;
  checkpoint.step = scene.state.step;
  checkpoint.time = scene.state.time;
  checkpoint.dt = scene.state.dt;
  checkpoint.next_snapshot = static_cast<long long>(next_snapshot);
  for (const BodyState<dim>& body : scene.state.bodies) {
    checkpoint.bodies.push_back({body.name, flatten_vectors<dim>(body.x), flatten_vectors<dim>(body.v), body.mass});
  }
  checkpoint.integrator = integrator.saved_state();
  for (const auto& term : scene.terms) checkpoint.terms.push_back({term->name(), term->internal_state()});
  checkpoint.output = output.counters();
  return checkpoint;
}

/// Puts a checkpoint's state into a scene built from its parameters. Throws InputError when
/// the checkpoint does not fit (another dimension, other bodies or terms).
template <int dim>
void restore_checkpoint(Scene<dim>& scene, LeapfrogIntegrator<dim>& integrator, const io::Checkpoint& checkpoint,
                        const std::string& source) {
  const auto refuse = [&](const std::string& what) {
    throw InputError(source + ": checkpoint does not fit the scene its parameters build: " + what);
  };
  if (checkpoint.dim != dim) refuse("dim " + std::to_string(checkpoint.dim));
  if (checkpoint.bodies.size() != scene.state.bodies.size()) refuse("body count");
  if (checkpoint.terms.size() != scene.terms.size()) refuse("term count");
  for (std::size_t b = 0; b < scene.state.bodies.size(); ++b) {
    BodyState<dim>& body = scene.state.bodies[b];
    const io::CheckpointBody& saved = checkpoint.bodies[b];
    if (saved.name != body.name || saved.mass.size() != body.x.size()) refuse("body " + saved.name);
    body.x = unflatten_vectors<dim>(saved.x);
    body.v = unflatten_vectors<dim>(saved.v);
    body.mass = saved.mass;
  }
  try {
    for (std::size_t t = 0; t < scene.terms.size(); ++t) {
      if (checkpoint.terms[t].name != scene.terms[t]->name()) refuse("term " + checkpoint.terms[t].name);
      scene.terms[t]->restore_internal_state(checkpoint.terms[t].arrays);
    }
    integrator.resume(checkpoint.integrator);
  } catch (const std::invalid_argument& error) {
    refuse(error.what());
  }
  scene.state.step = checkpoint.step;
  scene.state.time = checkpoint.time;
  scene.state.dt = checkpoint.dt;
}

/// When the loop writes a checkpoint: every N steps and after an interval of wall-clock time
/// (either off at 0).
class CheckpointSchedule {
 public:
  explicit CheckpointSchedule(const OutputParams& output)
      : every_steps_(output.checkpoint_every_steps), interval_s_(output.checkpoint_interval_s) {}

  bool due(long long step) const {
    if (every_steps_ > 0 && step % every_steps_ == 0) return true;
    return interval_s_ > 0.0 && seconds_since_last() >= interval_s_;
  }
  void written() { last_ = std::chrono::steady_clock::now(); }

 private:
  double seconds_since_last() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - last_).count();
  }

  int every_steps_;
  double interval_s_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

/// This process's peak resident memory, MiB (Linux reports ru_maxrss in KiB).
double peak_rss_mib() {
  rusage usage{};
  if (getrusage(RUSAGE_SELF, &usage) != 0) return 0.0;
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

template <int dim>
int run_scene(const Study& study, const DerivedPhysics& derived, const std::filesystem::path& folder,
              const DynamicsOptions& options) {
  // Wall time of the run: this segment's (from here, the scene's set-up included) plus the
  // earlier segments' a checkpoint carries.
  const auto segment_start = std::chrono::steady_clock::now();
  const double earlier_wall_seconds = options.resume ? options.resume->wall_seconds : 0.0;
  const auto wall_seconds = [&] {
    return earlier_wall_seconds + std::chrono::duration<double>(std::chrono::steady_clock::now() - segment_start).count();
  };
  const Parameters& p = study.parameters;
  Scene<dim> scene = build_scene<dim>(p);
  LeapfrogIntegrator<dim> integrator(scene.state, scene.terms, integrator_options(p));
  std::optional<io::RunOutput<dim>> output;
  const std::vector<io::SnapshotField> field_layout = snapshot_field_layout(scene);
  const auto write_snapshot = [&] {
    const std::optional<SurfaceTraction<dim>> traction = traction_now(scene);
    output->write_snapshot(scene.state, snapshot_field_values(scene, traction));
    if (traction) output->write_traction_summary(*traction);
  };
  const auto record = [&](bool snapshot) {
    const auto [measures, worst] = measure_cell(scene, p);
    output->append_series(scene.state, integrator.energies(), integrator.binding_limit());
    output->append_measures(CellObservation<dim>{scene.state, measures, worst});
    if (snapshot) {
      write_snapshot();
      output->write_contact_line(measures);
    }
  };

  std::size_t next_snapshot = 1;
  if (options.resume) restore_checkpoint(scene, integrator, *options.resume, (folder / io::kCheckpointFileName).string());
  if (!options.resume) {
    try {
      integrator.prepare();
    } catch (const UnstableStepError& error) {
      throw InputError(study.source + ": " + error.what());
    }
  }
  // Every check has passed: from here on the run writes into its folder.
  if (const int signal_number = requested_interrupt()) return interrupted_before_start(signal_number, folder.c_str());
  if (options.before_first_output) options.before_first_output();
  if (options.resume) {
    try {
      output.emplace(folder, scene.state, options.resume->output, field_layout);
    } catch (const OutputFailure&) {
      throw;
    } catch (const std::runtime_error& error) {
      throw InputError((folder / "results.h5").string() + ": cannot continue it from the checkpoint: " + error.what());
    }
    if (!options.code_version_change.empty()) output->append_code_version(options.code_version_change);
    next_snapshot = static_cast<std::size_t>(options.resume->next_snapshot);
  } else {
    output.emplace(folder, study, derived_record(study, derived), scene.state, integrator.term_names(), field_layout);
    if (options.replaces_complete_run) output->publish_only_when_finished();
    write_snapshot();
    output->write_contact_line(measure_cell(scene, p).first);
    integrator.start();
    record(false);
    output->publish();
    if (options.after_first_publish && !options.replaces_complete_run) options.after_first_publish();
  }

  if (!options.quiet) {
    std::string terms;
    for (const std::string& name : integrator.term_names()) terms += (terms.empty() ? "" : ", ") + name;
    std::printf("cellspread: %s: terms %s; dt %.4g s (%s), %.0f steps to t_end = %.4g s%s\n", study.source.c_str(),
                terms.c_str(), scene.state.dt, p.time.dt > 0.0 ? "fixed" : integrator.binding_limit().mechanism.c_str(),
                std::ceil((p.time.t_end - scene.state.time) / scene.state.dt), p.time.t_end,
                options.resume ? (" (resumed at step " + std::to_string(scene.state.step) + ")").c_str() : "");
    for (const std::string& note : derived.notes) std::printf("cellspread: note: %s\n", note.c_str());
    std::fflush(stdout);
  }

  // Optional ALE rezone of the cell's interior nodes between steps (off by default).
  // With the director on, h is remapped to the nodes' new places (remap_director_after_rezone).
  std::optional<CellMeshSmoother<dim>> smoother;
  std::vector<Vec<dim>> positions_before_rezone;
  std::vector<double> face_contact_weights;  // per outer face, for the sliding contact patch
  const int smoothing_every = p.mesh.cell_smoothing_every_steps;
  const double smoothing_interval = p.mesh.cell_smoothing_interval;
  // A rezone after step n + 1 when it counts a multiple of the steps, or when t crossed a multiple
  // of the interval (stateless: a resumed run rezones where the uninterrupted one does).
  const auto rezone_due = [&](long long step, double time_before, double time_after) {
    if (smoothing_interval > 0.0) return std::floor(time_after / smoothing_interval) > std::floor(time_before / smoothing_interval);
    return step % smoothing_every == 0;
  };
  if (smoothing_every > 0 || smoothing_interval > 0.0) {
    const BodyState<dim>& cell = scene.state.bodies[scene.fluid->body()];
    smoother.emplace(cell.reference, cell.fixed, p.mesh.cell_smoothing_weight,
                     smoothing_target_from_name(p.mesh.cell_smoothing_target));
    // The patch's faces and contact weights are the tension term's (the "outer" faces).
    if (p.mesh.cell_smoothing_contact_patch && scene.tension) {
      smoother->slide_contact_patch(cell.reference.face_sets.at("outer"));
      face_contact_weights.assign(cell.reference.face_sets.at("outer").size(), 0.0);
    }
  }
  const auto rezone = [&] {
    BodyState<dim>& cell = scene.state.bodies[scene.fluid->body()];
    if (scene.nematic) positions_before_rezone = cell.x;
    if (!face_contact_weights.empty()) scene.tension->contact_weights(scene.state, face_contact_weights);
    smoother->rezone(cell, *scene.fluid, face_contact_weights);
    if (scene.nematic) {
      scene.nematic->remap_after_rezone(cell.reference, positions_before_rezone, cell.x);
    }
  };

  const fs::path checkpoint_path = folder / io::kCheckpointFileName;
  CheckpointSchedule schedule(p.output);
  long long last_checkpoint_step = options.resume ? options.resume->step : -1;
  const io::DerivedRecord derived_metadata = derived_record(study, derived);
  const auto write_checkpoint = [&] {
    if (options.replaces_complete_run) return;
    // results.h5 first: a crash between the two leaves results that hold at least what the
    // (older) checkpoint counts, so a resume still fits them.
    output->publish();
    try {
      io::write_checkpoint(checkpoint_path, capture_checkpoint(scene, integrator, *output, next_snapshot, wall_seconds()),
                           study, derived_metadata);
    } catch (const std::runtime_error& error) {
      throw OutputFailure("cannot write " + checkpoint_path.string() + ": " + error.what());
    }
    last_checkpoint_step = scene.state.step;
    schedule.written();
  };
  // The implicit kicks' mean iterations per body, named: the cell's and the substrate's solves differ.
  const auto per_kick_by_body = [&] {
    std::vector<std::pair<std::string, double>> named;
    const auto means = integrator.implicit_kick().iterations_per_kick_by_body();
    for (std::size_t b = 0; b < means.size(); ++b) {
      if (means[b]) named.emplace_back(scene.state.bodies[b].name, *means[b]);
    }
    return named;
  };
  const auto write_run_cost = [&] {
    output->write_run_cost(wall_seconds(), scene.state.step, peak_rss_mib(),
                           integrator.implicit_kick().iterations_per_kick(), per_kick_by_body());
  };

  const std::vector<double> instants = snapshot_instants(p);
  ProgressBar progress(p.time.t_end, options.quiet);
  const double time_tolerance = 1e-9 * p.time.t_end;  // round-off in accumulated time
  // How often a snapshot also publishes results.h5 (wall clock): often enough to follow a run
  // in ParaView, seldom enough that copying the file costs little.
  constexpr double kPublishInterval_s = 60.0;
  try {
    try {
      while (scene.state.time < p.time.t_end - time_tolerance) {
        // Land exactly on the next snapshot instant (or t_end) by shortening the last step.
        const double target = instants[std::min(next_snapshot, instants.size() - 1)];
        if (scene.state.time + scene.state.dt > target) scene.state.dt = target - scene.state.time;
        const double time_before = scene.state.time;
        integrator.step();
        if (!(scene.state.time > time_before)) {
          char text[128];
          std::snprintf(text, sizeof text, "a step that no longer advances time (dt = %.4g s at t = %.6g s)",
                        scene.state.dt, time_before);
          throw SimulationFailure(text, scene.state.step, scene.state.time);
        }
        if (smoother && rezone_due(scene.state.step, time_before, scene.state.time)) rezone();
        const bool at_snapshot = scene.state.time >= target - time_tolerance && next_snapshot < instants.size();
        if (at_snapshot || scene.state.step % p.output.series_every_steps == 0) record(at_snapshot);
        if (at_snapshot) {
          ++next_snapshot;
          output->publish_if_due(kPublishInterval_s);
        }
        progress.update(scene.state.step, scene.state.time);
        if (const int signal_number = requested_interrupt()) {
          if (options.replaces_complete_run) {
            progress.finish(scene.state.step, scene.state.time);
            output.reset();  // the working file goes; the complete run in the folder stays as it was
            std::fprintf(stderr,
                         "cellspread: interrupted at step %lld (t = %.6g s); %s still holds the complete run this one "
                         "was to replace (a replacing run is published only when it ends)\n",
                         scene.state.step, scene.state.time, folder.string().c_str());
            return interrupted_exit_code(signal_number);
          }
          write_checkpoint();
          progress.finish(scene.state.step, scene.state.time);
          write_run_cost();
          output->finish("interrupted at step " + std::to_string(scene.state.step));
          std::fprintf(stderr, "cellspread: interrupted at step %lld (t = %.6g s); resume with: cellspread run --resume %s\n",
                       scene.state.step, scene.state.time, folder.string().c_str());
          return interrupted_exit_code(signal_number);
        }
        if (schedule.due(scene.state.step)) write_checkpoint();
      }
    } catch (const SimulationFailure& failure) {
      progress.finish(scene.state.step, scene.state.time);
      std::optional<SurfaceTraction<dim>> traction;
      try {
        traction = traction_now(scene);
      } catch (const std::exception&) {
        // the last good state's loads cannot be evaluated: the fields go NaN, no summary
      }
      output->write_snapshot(scene.state, snapshot_field_values(scene, traction, true));
      if (traction) output->write_traction_summary(*traction);
      write_run_cost();
      // A failed run does not replace a complete one: its results go beside it.
      const fs::path written = options.replaces_complete_run ? folder / "results.failed.h5" : output->results_path();
      output->finish(std::string("failed: ") + failure.what(), options.replaces_complete_run ? written : fs::path());
      std::fprintf(stderr, "cellspread: run failed at %s; last good state (step %lld, t = %.4g s) written to %s%s\n",
                   failure.what(), scene.state.step, scene.state.time, written.c_str(),
                   options.replaces_complete_run ? " (results.h5 still holds the complete run this one was to replace)" : "");
      return 4;
    }
    progress.finish(scene.state.step, scene.state.time);
    write_run_cost();
    output->finish("complete");
    if (options.after_first_publish && options.replaces_complete_run) options.after_first_publish();
  } catch (const OutputFailure& failure) {
    const bool marked = output->abandon(first_line(failure.what()));
    throw OutputFailure(std::string(failure.what()) +
                        (marked ? "; results.h5 marked failed" : "; results.h5 left as last published (no room to mark it)") +
                        (last_checkpoint_step >= 0 ? "; the checkpoint of step " + std::to_string(last_checkpoint_step) +
                                                         " is intact: resume with cellspread run --resume " + folder.string()
                                                   : std::string("; no checkpoint was written yet")));
  }
  if (!options.quiet) {
    const EnergyLedger& e = integrator.energies();
    std::printf("cellspread: reached t = %.4g s in %lld steps, %.2f s wall; %d snapshots in %s\n",
                scene.state.time, scene.state.step, progress.elapsed_seconds(), output->snapshot_count(),
                output->results_path().c_str());
    std::printf("cellspread: energy kinetic %.4g J, stored %.4g J, dissipated %.4g J, balance residual %.3g J\n",
                e.kinetic, e.stored, e.dissipated, e.residual);
    if (const std::optional<double> per_kick = integrator.implicit_kick().iterations_per_kick()) {
      std::string by_body;
      for (const auto& [body, mean] : per_kick_by_body()) {
        char entry[96];
        std::snprintf(entry, sizeof entry, "%s%s %.1f", by_body.empty() ? " (" : ", ", body.c_str(), mean);
        by_body += entry;
      }
      if (!by_body.empty()) by_body += ")";
      std::printf("cellspread: implicit kick: %.1f conjugate-gradient iterations per kick over %lld kicks%s\n", *per_kick,
                  integrator.implicit_kick().kicks(), by_body.c_str());
    }
    if (scene.nematic && scene.nematic->diffusion_solves() > 0) {
      std::printf("cellspread: director diffusion: %.1f conjugate-gradient iterations per step over the %lld steps "
                  "of this process\n",
                  static_cast<double>(scene.nematic->diffusion_iterations_total()) / scene.nematic->diffusion_solves(),
                  scene.nematic->diffusion_solves());
    }
  }
  return 0;
}

}  // namespace


int run_dynamics(const Study& study, const DerivedPhysics& derived, const std::filesystem::path& folder,
                 const DynamicsOptions& options) {
  return study.parameters.mesh.dim == 2 ? run_scene<2>(study, derived, folder, options)
                                        : run_scene<3>(study, derived, folder, options);
}


}  // namespace cellspread
