#pragma once
// A measured value kept in the test's XML record (--gtest_output=xml), so the margins to the
// tolerances can be read off without editing the tests. Header-only.

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace cellspread::fixtures {

inline void record_measurement(const std::string& name, double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3e", value);
  ::testing::Test::RecordProperty(name, text);
}

}  // namespace cellspread::fixtures
