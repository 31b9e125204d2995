#pragma once
// The time loop of `cellspread run`: bodies of the scene as a SystemState, the force terms the
// study asks for, the explicit integrator, output at the series and snapshot instants, a
// progress bar, and failure handling (the last good state is written, the status says why).

#include "cell/fluid_term.hpp"
#include "cell/nematic_term.hpp"
#include "interfaces/tension_term.hpp"
#include "io/checkpoint.hpp"
#include "scene/derived_physics.hpp"
#include "params/study.hpp"
#include "solver/system.hpp"
#include "substrate/elastic_term.hpp"

#include <filesystem>
#include <functional>
#include <string>

namespace cellspread {

struct DynamicsOptions {
  bool quiet = false;
  /// Continue from this checkpoint (its folder's results.h5 is reopened) instead of t = 0.
  const io::Checkpoint* resume = nullptr;
  /// Called once every check has passed, just before the first file is written.
  std::function<void()> before_first_output;
  /// Called once the run's first results.h5 is published (a fresh run).
  std::function<void()> after_first_publish;
  /// The folder holds a complete run this one replaces (--overwrite): publish results.h5 only
  /// when the run has ended, and write no checkpoint meanwhile (a checkpoint would need results
  /// beside it); a signal then stops the run leaving the complete one as it was, and a failed
  /// run writes its last good state to DIR/results.failed.h5 beside it.
  bool replaces_complete_run = false;
  /// A resume by another code version than the checkpoint's: this version, appended to the
  /// results' /provenance code_versions.
  std::string code_version_change;
};

/// The scene's bodies at t = 0 with masses, Dirichlet nodes (the substrate's bottom) and the
/// initial velocity and deformation the study prescribes, and the bulk force terms.
template <int dim>
struct Scene {
  SystemState<dim> state;
  ForceTerms<dim> terms;
  const TensionTerm<dim>* tension = nullptr;  ///< owned by terms; null without tensions
  CellFluidTerm<dim>* fluid = nullptr;         ///< owned by terms: the cell's bulk term
  NematicTerm<dim>* nematic = nullptr;         ///< owned by terms; null without the director
};

template <int dim>
Scene<dim> build_scene(const Parameters& parameters);

/// The check a run makes before its first output, made alone: a fixed time.dt above a critical
/// step of the scene's terms (unless time.allow_unstable) is refused with InputError. Builds
/// the scene only when time.dt is fixed.
void check_time_step(const Study& study);

/// Runs the study's time loop into `folder` (which must exist and be locked by the caller).
/// Returns the exit code: 0 when the run reached t_end, 4 when it failed (message on stderr,
/// last good state written), 128 + signal number when SIGINT or SIGTERM stopped it (checkpoint
/// written, see scene/interrupt.hpp; nothing written when stopped before the first output).
/// Writes DIR/checkpoint.h5 every output.checkpoint_every_steps steps and every
/// output.checkpoint_interval_s of wall-clock time, publishing results.h5 first. Throws
/// InputError for a fixed dt above a critical step before any output exists, or a checkpoint
/// that does not fit the scene its parameters build; OutputFailure when a write fails (the
/// last checkpoint and published results intact).
int run_dynamics(const Study& study, const DerivedPhysics& derived, const std::filesystem::path& folder,
                 const DynamicsOptions& options);

}  // namespace cellspread
