#include "util/errors.hpp"

#include <gtest/gtest.h>

TEST(InputError, CarriesItsMessage) {
  const cellspread::InputError error("study.toml:3: cell.density: must be positive");
  EXPECT_STREQ(error.what(), "study.toml:3: cell.density: must be positive");
}
