#include "util/version.hpp"

namespace cellspread {

const BuildInfo& build_info() {
  static const BuildInfo info{CELLSPREAD_VERSION, CELLSPREAD_GIT_HASH, CELLSPREAD_GIT_DIRTY != 0,
                              CELLSPREAD_COMPILER, CELLSPREAD_BUILD_TYPE, CELLSPREAD_COMPILER_FLAGS};
  return info;
}

std::string version_string() {
  const BuildInfo& info = build_info();
  return info.version + " (git " + info.git_hash + (info.git_dirty ? ", dirty" : "") + ", " +
         info.compiler + ", " + info.build_type + ")";
}

}  // namespace cellspread
