#pragma once
// Floating-point exception traps for Debug builds (CMake option CELLSPREAD_TRAP_FPE): an
// invalid operation (0/0, inf-inf, sqrt(-1)) or a division by zero raises SIGFPE where it
// happens instead of spreading NaN or inf silently. Code that means inf or NaN writes
// std::numeric_limits<double>::infinity() / quiet_NaN() instead of computing it.

namespace cellspread {

/// Enables the traps for FE_INVALID and FE_DIVBYZERO on the calling thread (threads started
/// afterwards, such as the OpenMP team, inherit them) when the build has CELLSPREAD_TRAP_FPE;
/// otherwise does nothing. Returns whether traps are on.
bool enable_fpe_traps();

/// Turns the traps off again on the calling thread (before any OpenMP team starts): for a run
/// that asks to go unstable (time.allow_unstable), whose blow-up the integrator reports as a
/// non-finite state instead.
void disable_fpe_traps();

}  // namespace cellspread
