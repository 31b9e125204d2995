#pragma once
// `cellspread run`: build a study's bodies, check every input, and write the results folder
// (results.h5 with meshes, resolved parameters, derived physics and provenance, plus the
// results.xdmf index that ParaView opens). Files appear only when complete.

#include "params/study.hpp"

#include <optional>
#include <filesystem>
#include <string>

namespace cellspread {

struct RunOptions {
  std::string output_folder;  ///< empty: runs/<study name>
  bool quiet = false;         ///< no progress output
};

/// results.h5's /provenance/status ("running", "complete", "failed: ...", "interrupted ..."),
/// or "" when there is no readable file.
std::string results_status(const std::filesystem::path& results);

/// The folder a run writes to when none is given: runs/<study file stem>.
std::string default_output_folder(const Study& study);

/// Runs the study; returns the process exit code (0, or 4 for a failed run). Throws InputError
/// for bad input before any output exists.
int run_study(const Study& study, const RunOptions& options);

/// `cellspread run --resume DIR`: continues the run in `folder` from DIR/checkpoint.h5 with the
/// study the checkpoint stores; the finished results.h5 is bitwise the one an uninterrupted
/// run writes (same thread count). `given`, if set, must resolve to the same parameters
/// (InputError otherwise). A folder whose results.h5 says "complete" is reported and left
/// alone (exit 0). Throws InputError for a folder without a checkpoint, an unreadable
/// checkpoint or a results.h5 that does not match it.
int resume_run(const std::string& folder, const std::optional<Study>& given, const RunOptions& options);

}  // namespace cellspread
