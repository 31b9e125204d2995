#include "util/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace cellspread {

ProgressBar::ProgressBar(double end_time, bool quiet)
    : end_time_(end_time),
      active_(!quiet && ::isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

double ProgressBar::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void ProgressBar::update(long long step, double time) {
  if (!active_) return;
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_draw_).count() < 0.2) return;
  last_draw_ = now;
  draw(step, time, false);
}

void ProgressBar::finish(long long step, double time) {
  if (!active_) return;
  draw(step, time, true);
}

void ProgressBar::draw(long long step, double time, bool final_line) {
  const double fraction = end_time_ > 0.0 ? std::clamp(time / end_time_, 0.0, 1.0) : 1.0;
  const double elapsed = elapsed_seconds();
  const double steps_per_second = elapsed > 0.0 ? static_cast<double>(step) / elapsed : 0.0;
  const double remaining = fraction > 0.0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
  constexpr int kWidth = 28;
  const int filled = static_cast<int>(fraction * kWidth + 0.5);
  char bar[kWidth + 1];
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '-';
  bar[kWidth] = '\0';
  std::fprintf(stderr, "\r[%s] %5.1f%%  step %lld  t = %.4g s  %.0f steps/s  %s %.0f s   ", bar,
               100.0 * fraction, step, time, steps_per_second, final_line ? "wall" : "ETA",
               final_line ? elapsed : remaining);
  if (final_line) std::fputc('\n', stderr);
  std::fflush(stderr);
}

}  // namespace cellspread
