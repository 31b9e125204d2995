// libFuzzer target for the study parser (params/study.hpp): the input is a study file's text,
// and one line of it is also given as a `--set` override: the first line that starts with
// "#set " (a comment, so that the study stays valid TOML), else the input's last line.
// An InputError is the parser doing its job; any other exception or a crash is a bug.
//   bash tools/fuzz.sh [SECONDS]

#include "params/study.hpp"
#include "util/errors.hpp"

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace {

// As if the input were a file of studies/, so that `preset = "presets/..."` resolves.
const std::string kName = std::string(CELLSPREAD_SOURCE_DIR) + "/studies/fuzz-input.toml";

std::string override_line(const std::string& text) {
  std::size_t start = 0;
  std::string last;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(start, end - start);
    if (line.rfind("#set ", 0) == 0) return line.substr(5);
    if (!line.empty()) last = line;
    start = end + 1;
  }
  return last;
}

void load(const std::string& text, const std::vector<std::string>& overrides) {
  try {
    const cellspread::Study study = cellspread::load_study_text(text, kName, overrides);
    static_cast<void>(study);
  } catch (const cellspread::InputError&) {
    // Rejected input with a message: fine.
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  load(text, {});
  load(text, {override_line(text)});
  return 0;
}
