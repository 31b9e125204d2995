#pragma once
// `cellspread run`: build a study's bodies, check every input, and write the results folder
// (results.h5 with meshes, resolved parameters, derived physics and provenance, plus the
// results.xdmf index that ParaView opens).
//
// What a run promises its folder:
//  * one owner: run and resume hold the folder's lock (io/folder_lock.hpp) before they delete,
//    create or replace anything in it; a second process is refused (exit 2, the holder's pid);
//  * whole files: results.h5 and checkpoint.h5 appear and are replaced only as complete files
//    (io/run_output.hpp, io/checkpoint.hpp); a folder holding a complete run, or a checkpoint
//    to resume, is not reused without RunOptions::overwrite;
//  * refusals change nothing: every check (parameters, resources, the critical step, a
//    checkpoint's integrity and origin) is made before the first file is written, and a folder
//    the run created is removed again when it is refused.

#include "scene/derived_physics.hpp"
#include "params/study.hpp"

#include <optional>
#include <filesystem>
#include <string>

namespace cellspread {

struct RunOptions {
  std::string output_folder;  ///< empty: runs/<study name>
  bool quiet = false;         ///< no progress output
  bool overwrite = false;     ///< reuse a folder that holds a complete run or a checkpoint
  bool force = false;         ///< run past the resource limits (check_run_resources)
  bool allow_version_change = false;  ///< resume a checkpoint another code version wrote
};

/// Documented limits of one run, past which it is refused unless forced: more steps or
/// snapshots than these cannot end in useful time or fill memory and disk with an index.
inline constexpr double kMaxRunSteps = 1e8;
inline constexpr double kMaxRunSnapshots = 1e5;

/// Refuses (InputError) an output folder that cannot be created or written (a file, a dangling
/// link, a read-only parent, a name over 255 bytes, a results.h5, results.xdmf or
/// checkpoint.h5 in it that is not a regular file), before anything is written.
void check_output_folder(const std::filesystem::path& folder);

/// Refuses (InputError) a study whose meshes cannot fit this machine's memory, estimated
/// from the mesh counts before anything is built. What `params` and `run` check first.
void check_mesh_memory(const Study& study, bool force);

/// Refuses (InputError) a run that cannot end or fit: a step that cannot advance time, more
/// than kMaxRunSteps steps or kMaxRunSnapshots snapshots, or results larger than the free
/// space of the output folder's file system (not checked for an empty `folder`). The message
/// states each estimate.
void check_run_resources(const Study& study, const DerivedPhysics& derived, const std::filesystem::path& folder,
                         bool force);

/// results.h5's /provenance/status ("running", "complete", "failed: ...", "interrupted ..."),
/// or "" when there is no readable file.
std::string results_status(const std::filesystem::path& results);

/// The folder a run writes to when none is given: runs/<study file stem>.
std::string default_output_folder(const Study& study);

/// Runs the study; returns the process exit code (0, 4 for a failed run, 128 + signal when
/// stopped). Throws InputError for bad input before any output exists (the folder as it was),
/// OutputFailure when writing fails.
int run_study(const Study& study, const RunOptions& options);

/// `cellspread run --resume DIR`: continues the run in `folder` from DIR/checkpoint.h5 with the
/// study the checkpoint stores; the finished results.h5 is bitwise the one an uninterrupted
/// run writes (same thread count). `given`, if set, must resolve to the same parameters
/// (InputError otherwise). A folder whose results.h5 says "complete" is reported and left
/// alone (exit 0). Throws InputError, leaving the folder as it was, for a folder without a
/// checkpoint, a damaged checkpoint (its digest), one from another study or format than the
/// folder's results.h5, one written by another code version (unless allow_version_change),
/// restored values that are not finite or not consistent with the study, or a results.h5 that
/// does not hold what the checkpoint counts.
int resume_run(const std::string& folder, const std::optional<Study>& given, const RunOptions& options);

}  // namespace cellspread
