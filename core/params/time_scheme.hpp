#pragma once
// The time schemes: one named choice (`time.scheme`) for each combination of implicit parts that
// the tests and studies have measured. A scheme fixes which stiff or dissipative parts of the
// model leave the explicit leapfrog for the implicit kick (solver/implicit_kick.hpp), and
// so which critical time steps stop binding. Combinations outside this table were never checked
// for accuracy or stability and are not offered.

#include <array>
#include <string_view>

namespace cellspread {

/// What a scheme takes implicitly. Every part needs the implicit viscosity: its conjugate
/// gradients solve the others too.
struct TimeSchemeSwitches {
  /// The cell's viscosity (Eq. 25, 2 mu d, and the hourglass control) backward Euler in the kick:
  /// the cell's viscous step limit no longer binds.
  bool implicit_viscosity = false;
  /// The cell's bulk (Eq. 25, kappa ln J) Newmark-corrected in the same solve (beta = gamma = 1/2):
  /// the cell's acoustic limit no longer binds (the acoustic waves' periods lengthen instead).
  bool implicit_bulk = false;
  /// The substrate's volumetric part (Eq. 31, lambda tr E; neo-Hookean lambda ln J) Newmark-corrected
  /// in a solve of its own: its P-wave limit no longer binds, the shear waves' does. Either law, nu > 0.
  bool implicit_substrate_bulk = false;
  /// The kick's iterations start from the last kick's velocity change carried forward: the same
  /// solution to time.implicit_tolerance in fewer iterations (results move within it).
  bool implicit_extrapolation = false;
  /// The capillary waves' step limit counts the damping the implicit viscosity gives them
  /// (interfaces/tension_term.hpp): on the paper's cell 3-4x the undamped limit.
  bool damped_capillary_limit = false;

  friend bool operator==(const TimeSchemeSwitches&, const TimeSchemeSwitches&) = default;
};

/// One row of the table: the name a study writes, its switches, and one line of help.
struct TimeScheme {
  std::string_view name;
  TimeSchemeSwitches switches;
  std::string_view help;
};

/// Every scheme, the default ("explicit") first.
inline constexpr std::array<TimeScheme, 8> kTimeSchemes{{
    {"explicit", {false, false, false, false, false},
     "leapfrog, every term explicit: the smallest critical step of all binds"},
    {"imex", {true, false, false, false, false},
     "the cell's viscosity implicit (backward Euler in the kick): the scheme of the Figs. 10-12 sweep"},
    {"imex_bulk", {true, true, false, false, false},
     "imex and the cell's bulk Newmark-corrected: no acoustic limit in the cell"},
    {"imex_substrate_bulk", {true, false, true, false, false},
     "imex and the substrate's lambda part Newmark-corrected: no P-wave limit in the substrate"},
    {"imex_both_bulks", {true, true, true, false, false},
     "imex_bulk and imex_substrate_bulk together: the scheme of fig7_9_paper"},
    {"imex_bulk_damped", {true, true, false, false, true},
     "imex_bulk with the capillary limit counting the implicit viscosity's damping"},
    {"imex_bulk_extrapolated", {true, true, false, true, false},
     "imex_bulk with the kick's iterations started from the last velocity change carried forward"},
    {"fast", {true, true, true, true, true},
     "every implicit part, the damped capillary limit and the extrapolated start: fig7_9_fast"},
}};

/// The scheme named `name`, or nullptr.
constexpr const TimeScheme* find_time_scheme(std::string_view name) {
  for (const TimeScheme& scheme : kTimeSchemes) {
    if (scheme.name == name) return &scheme;
  }
  return nullptr;
}

/// The scheme with exactly these switches, or nullptr (an untested combination).
constexpr const TimeScheme* find_time_scheme(const TimeSchemeSwitches& switches) {
  for (const TimeScheme& scheme : kTimeSchemes) {
    if (scheme.switches == switches) return &scheme;
  }
  return nullptr;
}

}  // namespace cellspread
