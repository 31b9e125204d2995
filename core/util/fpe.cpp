#include "util/fpe.hpp"

#if CELLSPREAD_TRAP_FPE
#include <cfenv>
#endif

namespace cellspread {

bool enable_fpe_traps() {
#if CELLSPREAD_TRAP_FPE
  std::feclearexcept(FE_ALL_EXCEPT);
  return feenableexcept(FE_INVALID | FE_DIVBYZERO) != -1;
#else
  return false;
#endif
}

void disable_fpe_traps() {
#if CELLSPREAD_TRAP_FPE
  fedisableexcept(FE_INVALID | FE_DIVBYZERO);
  std::feclearexcept(FE_ALL_EXCEPT);
#endif
}

}  // namespace cellspread
