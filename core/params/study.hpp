#pragma once
// Study files: declarative TOML with the sections of params/schema.hpp. A study may start
// from a preset (`preset = "presets/paper-calibrated.toml"`, relative to the study's folder)
// and override any of its keys; `--set section.key=value` overrides come last. Every problem
// with the input is an InputError whose one-line message names the file, the line and the key.

#include "params/parameters.hpp"

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace cellspread {

/// One case of a sweep: a name (its output folder) and the overrides it applies after the
/// study's own values and the command line's --set.
struct SweepCase {
  std::string name;                    ///< letters, digits, '_', '-', '.'; unique in the study
  std::vector<std::string> overrides;  ///< section.key=value, as --set takes them
  std::string where;                   ///< "file.toml:12", for messages
};

/// A replaced key (params/schema.hpp, LegacySwitch) as a study or --set gave it: read at the
/// end of loading into the scheme its combination names.
struct LegacySetting {
  std::string name;   ///< "time.implicit_viscosity"
  bool value = false;
  std::string where;  ///< "file.toml:12" or "--set ..."
};

struct Study {
  Parameters parameters;
  /// The study's [[sweep]] cases (the study file itself only, not its presets): empty for a
  /// single run. Each case is checked by loading the study with its overrides.
  std::vector<SweepCase> sweep;
  std::string source;                  ///< the study file as given, or "embedded:<name>"
  std::string title;                   ///< the study's header comment, first line
  std::vector<std::string> files;      ///< every file read, the study first, then its presets
  std::vector<std::string> overrides;  ///< the --set strings applied, in order
  std::uint64_t content_hash = 0;      ///< FNV-1a over every file's bytes and the overrides
  /// Where each parameter's value came from: "default", "file.toml:12" or "--set".
  std::map<std::string, std::string> origin;
  /// Replaced keys read but not yet resolved into time.scheme (empty once loaded).
  std::vector<LegacySetting> legacy_settings;
  /// One line each, for the user and not an error: a replaced key read, say.
  std::vector<std::string> notes;
};

/// Reads a study file (or "embedded:<name>" for a study compiled into the program), applies
/// the overrides in order, and checks every value. Throws InputError.
Study load_study(const std::string& path, const std::vector<std::string>& overrides = {});

/// The same for a study given as text: `name` stands for the file in messages and in
/// Study::source and Study::files, and a preset resolves relative to its folder (on disk).
Study load_study_text(const std::string& text, const std::string& name,
                      const std::vector<std::string>& overrides = {});

/// `base` (a loaded study) with more overrides applied after its own, checked as load_study
/// checks: what load_study(base's file, base's overrides + `overrides`) gives, without reading
/// the file again (a sweep of thousands of cases checks each against one parse). Throws InputError.
Study with_overrides(const Study& base, const std::vector<std::string>& overrides);

/// Checks a study read back from a results or checkpoint file as load_study checks a study
/// file: every value finite where it must be, in its range and among its choices, and no two
/// values contradicting each other. `where` names the file in the message. Throws InputError.
void check_stored_study(const Study& study, const std::string& where);

/// The study `cellspread run` uses when given none.
std::string default_study_name();

/// Names of the studies compiled into the program ("default.toml", "presets/...").
std::vector<std::string> embedded_study_names();

/// Hex text of a 64-bit hash, 16 digits.
std::string hash_hex(std::uint64_t hash);

}  // namespace cellspread
