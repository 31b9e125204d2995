#pragma once
// Code provenance recorded in every output: version, git hash, dirty flag, compiler, build type.

#include <string>

namespace cellspread {

struct BuildInfo {
  std::string version;     ///< project version, e.g. "0.1.0"
  std::string git_hash;    ///< short git hash at configure time, or "unknown"
  bool git_dirty;          ///< tracked files differed from the commit at configure time
  std::string compiler;    ///< compiler id and version
  std::string build_type;  ///< CMake build type
  std::string compiler_flags;  ///< CMAKE_CXX_FLAGS and those of the build type
};

const BuildInfo& build_info();

/// "0.1.0 (git 1a2b3c4d5e6f, dirty)": what --version prints.
std::string version_string();

}  // namespace cellspread
