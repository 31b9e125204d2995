#pragma once
// A one-line progress bar on a terminal: step, simulated time, steps per second and the time
// left. Silent when stderr is not a terminal or when asked to be quiet, so logs and pipes stay
// clean.

#include <chrono>
#include <string>

namespace cellspread {

class ProgressBar {
 public:
  /// `end_time` in s; `quiet` silences it.
  ProgressBar(double end_time, bool quiet);
  /// Redraws at most every 0.2 s.
  void update(long long step, double time);
  /// Draws the final line with the wall time and ends it.
  void finish(long long step, double time);
  /// Wall seconds since construction.
  double elapsed_seconds() const;

 private:
  void draw(long long step, double time, bool final_line);

  double end_time_;
  bool active_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace cellspread
