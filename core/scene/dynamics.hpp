#pragma once
// The time loop of `cellspread run`: bodies of the scene as a SystemState, the force terms the
// study asks for, the leapfrog integrator, output at the series and snapshot instants, a
// progress bar, and failure handling (the last good state is written, the status says why).

#include "io/checkpoint.hpp"
#include "params/study.hpp"
#include "scene/derived_physics.hpp"
#include "scene/scene.hpp"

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
