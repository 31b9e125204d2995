// Linked into every test binary (unit tests, verification programs, helpers): turns on the
// floating-point exception traps of util/fpe.hpp before main and before any OpenMP team
// starts, so the team's threads inherit them. A no-op unless CELLSPREAD_TRAP_FPE is on.

#include "util/fpe.hpp"

namespace {

[[maybe_unused]] const bool fpe_traps_enabled = cellspread::enable_fpe_traps();

}  // namespace
