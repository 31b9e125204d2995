#pragma once
// Shared reporting for verification programs: each check prints the measured value, the
// expected one, the error and the tolerance with the reason for it, and remembers failure.
// A verification program returns `checks.exit_code()` from main.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace verification {

class Checks {
 public:
  explicit Checks(std::string case_name) : case_name_(std::move(case_name)) {
    std::printf("== %s\n", case_name_.c_str());
  }

  /// |measured - expected| <= tolerance * scale, scale = |expected| unless given.
  bool relative(const std::string& what, double measured, double expected, double tolerance,
                const std::string& reason, double scale = -1.0) {
    if (scale < 0.0) scale = std::fabs(expected);
    const double error = std::fabs(measured - expected) / (scale > 0.0 ? scale : 1.0);
    return record(what, measured, expected, error, tolerance, "relative", reason);
  }

  bool absolute(const std::string& what, double measured, double expected, double tolerance,
                const std::string& reason) {
    const double error = std::fabs(measured - expected);
    return record(what, measured, expected, error, tolerance, "absolute", reason);
  }

  /// measured >= bound (a one-sided check: the error printed is how far below the bound).
  bool at_least(const std::string& what, double measured, double bound, const std::string& reason) {
    return record(what, measured, bound, std::max(0.0, bound - measured), 0.0, "below by", reason);
  }

  int exit_code() const {
    std::printf("== %s: %d checks, %d failed\n", case_name_.c_str(), count_, failed_);
    return failed_ == 0 ? 0 : 1;
  }

 private:
  bool record(const std::string& what, double measured, double expected, double error,
              double tolerance, const char* kind, const std::string& reason) {
    const bool ok = std::isfinite(measured) && error <= tolerance;
    ++count_;
    if (!ok) ++failed_;
    std::printf("%s %-48s measured %.12e expected %.12e %s error %.3e (tol %.1e: %s)\n",
                ok ? "PASS" : "FAIL", what.c_str(), measured, expected, kind, error, tolerance,
                reason.c_str());
    return ok;
  }

  std::string case_name_;
  int count_ = 0;
  int failed_ = 0;
};

}  // namespace verification
