#pragma once
// Errors a user can act on. An InputError is a problem with what the user gave (a study file,
// a --set override, an output folder): the CLI prints its one-line message and exits with 2.

#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>

namespace cellspread {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace cellspread


namespace cellspread {

/// Writing a run's results or checkpoint failed (a full disk, a quota, a file-size limit, a folder
/// removed under the run): the CLI prints one line and exits with 5. The last checkpoint and the
/// last published results.h5 are left intact.
class OutputFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace cellspread

namespace cellspread {

/// The text up to its first line break (HDF5's and the system's messages may run on).
inline std::string first_line(std::string_view text) {
  return std::string(text.substr(0, text.find_first_of("\r\n")));
}

/// `text` as one printable line: every control character written as an escape (\n, \t, \xNN),
/// so a key or value echoed in a message cannot break it over several lines.
inline std::string one_line(std::string_view text) {
  std::string line;
  line.reserve(text.size());
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (c == '\n') {
      line += "\\n";
    } else if (c == '\r') {
      line += "\\r";
    } else if (c == '\t') {
      line += "\\t";
    } else if (byte < 0x20 || byte == 0x7f) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\x%02x", byte);
      line += escaped;
    } else {
      line += c;
    }
  }
  return line;
}

}  // namespace cellspread
