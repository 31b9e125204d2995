#pragma once
// Errors a user can act on. An InputError is a problem with what the user gave (a study file,
// a --set override, an output folder): the CLI prints its one-line message and exits with 2.

#include <stdexcept>
#include <string>

namespace cellspread {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace cellspread

