#pragma once
// `cellspread run`: build a study's bodies, check every input, and write the results folder
// (results.h5 with meshes, resolved parameters, derived physics and provenance, plus the
// results.xdmf index that ParaView opens). Files appear only when complete.

#include "params/study.hpp"

#include <string>

namespace cellspread {

struct RunOptions {
  std::string output_folder;  ///< empty: runs/<study name>
  bool quiet = false;         ///< no progress output
};

/// The folder a run writes to when none is given: runs/<study file stem>.
std::string default_output_folder(const Study& study);

/// Runs the study; returns the process exit code (0, or 4 for a failed run). Throws InputError
/// for bad input before any output exists.
int run_study(const Study& study, const RunOptions& options);

}  // namespace cellspread
