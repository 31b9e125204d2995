#include "params/study.hpp"

#include "adhesion/lennard_jones.hpp"
#include "adhesion/surface_energy_kernel.hpp"
#include "params/embedded.hpp"
#include "params/schema.hpp"
#include "util/errors.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace cellspread {

namespace {

constexpr const char* kEmbeddedPrefix = "embedded:";
constexpr int kMaximumPresetDepth = 8;

std::uint64_t fnv1a(std::uint64_t hash, std::string_view bytes) {
  for (const char c : bytes) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 1099511628211ull;
  }
  return hash;
}

/// A study file's text and where it came from.
struct StudyText {
  std::string name;   // as shown in messages
  std::string text;
  std::filesystem::path folder;  // presets resolve relative to this
  bool embedded = false;
};

/// A study's text must be text: not blank, no NUL bytes.
void check_study_text(const StudyText& study) {
  if (study.text.find_first_not_of(" \t\r\n") == std::string::npos) {
    throw InputError(study.name + ": study file is empty");
  }
  const std::size_t nul = study.text.find('\0');
  if (nul != std::string::npos) {
    throw InputError(study.name + ": not a text file (NUL byte at offset " + std::to_string(nul) + ")");
  }
}

StudyText read_study_text(const std::string& path) {
  StudyText study;
  study.name = path;
  if (path.rfind(kEmbeddedPrefix, 0) == 0) {
    const std::string name = path.substr(std::string(kEmbeddedPrefix).size());
    const auto& embedded = embedded_studies();
    const auto found = embedded.find(name);
    if (found == embedded.end()) {
      throw InputError(path + ": no such embedded study (cellspread params --list shows them)");
    }
    study.text = std::string(found->second);
    study.folder = std::filesystem::path(name).parent_path();
    study.embedded = true;
    return study;
  }
  std::error_code error;
  if (!std::filesystem::exists(path, error)) {
    throw InputError(path + ": study file not found");
  }
  if (std::filesystem::is_directory(path, error)) {
    throw InputError(path + ": is a folder, not a study file");
  }
  // A study is a small text file: a device, a pipe or a file of many megabytes is refused
  // rather than read without end.
  constexpr std::uintmax_t kLargestStudyBytes = 16u << 20;
  if (!std::filesystem::is_regular_file(path, error)) {
    throw InputError(path + ": not a regular file (a study is a TOML text file)");
  }
  if (const std::uintmax_t size = std::filesystem::file_size(path, error); !error && size > kLargestStudyBytes) {
    throw InputError(path + ": " + std::to_string(size) + " bytes, more than a study file's 16 MiB");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open study file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  study.text = buffer.str();
  study.folder = std::filesystem::path(path).parent_path();
  check_study_text(study);
  return study;
}

/// The first comment line of a study: its title.
std::string header_comment(const std::string& text) {
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    const std::size_t start = line.find_first_not_of(" \t");
    if (start == std::string::npos) continue;
    if (line[start] != '#') return "";
    std::string title = line.substr(start + 1);
    const std::size_t first = title.find_first_not_of(" \t");
    return first == std::string::npos ? "" : title.substr(first);
  }
  return "";
}

std::vector<std::string> all_parameter_names() {
  std::vector<std::string> names;
  for (const ParameterInfo& info : parameter_schema()) names.push_back(info.name);
  return names;
}

std::string unknown_key_message(const std::string& name) {
  std::string message = name + ": unknown parameter";
  if (const auto nearest = nearest_name(name, all_parameter_names())) {
    message += " (did you mean " + *nearest + "?)";
  } else {
    message += " (cellspread params --describe lists them all)";
  }
  return message;
}

std::string unknown_section_message(const std::string& section) {
  std::string message = "[" + section + "]: unknown section";
  if (const auto nearest = nearest_name(section, parameter_sections())) {
    message += " (did you mean [" + *nearest + "]?)";
  } else {
    message += " (sections: cell nematic substrate interface adhesion time output mesh)";
  }
  return message;
}

/// For a key written outside any section: " (did you mean cell.density?)" when some section
/// has a key of that name or one close to it.
std::string bare_key_suggestion(const std::string& key) {
  std::vector<std::string> keys;
  for (const ParameterInfo& info : parameter_schema()) keys.push_back(info.key());
  const auto nearest = nearest_name(key, keys);
  if (!nearest) return "";
  for (const ParameterInfo& info : parameter_schema()) {
    if (info.key() == *nearest) return " (did you mean " + info.name + "?)";
  }
  return "";
}

std::string describe_toml_type(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "a list";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a real number";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date or time";
  }
}

/// Converts a TOML value to the parameter's kind, or explains why it cannot (no prefix).
ParameterValue convert(const ParameterInfo& info, const toml::node& node) {
  const auto real_of = [&](const toml::node& item) -> double {
    if (item.is_integer()) return static_cast<double>(item.as_integer()->get());
    if (item.is_floating_point()) {
      const double value = item.as_floating_point()->get();
      if (!std::isfinite(value)) throw InputError("value is not a finite number");
      return value;
    }
    throw InputError("expected " + kind_name(ValueKind::Real) + ", got " + describe_toml_type(item));
  };
  switch (info.kind) {
    case ValueKind::Real: return real_of(node);
    case ValueKind::Integer: {
      if (node.is_integer()) return static_cast<long long>(node.as_integer()->get());
      if (node.is_floating_point()) {
        const double value = node.as_floating_point()->get();
        if (std::isfinite(value) && value == std::floor(value) && std::fabs(value) < 1e15) {
          return static_cast<long long>(value);
        }
      }
      throw InputError("expected an integer, got " + describe_toml_type(node));
    }
    case ValueKind::Boolean:
      if (node.is_boolean()) return node.as_boolean()->get();
      throw InputError("expected true or false, got " + describe_toml_type(node));
    case ValueKind::Text:
      if (node.is_string()) return std::string(node.as_string()->get());
      throw InputError("expected a string, got " + describe_toml_type(node));
    case ValueKind::RealList: {
      if (!node.is_array()) {
        throw InputError("expected a list of real numbers, got " + describe_toml_type(node));
      }
      std::vector<double> values;
      for (const toml::node& item : *node.as_array()) values.push_back(real_of(item));
      return values;
    }
  }
  throw InputError("unsupported value");
}

/// Range check: an explanation of the violation, or "" when the value is allowed.
std::string range_violation(const ParameterInfo& info, const ParameterValue& value) {
  const auto check = [&](double number) -> std::string {
    if (info.range.contains(number)) return "";
    std::string unit = info.unit == "-" ? "" : " " + info.unit;
    char text[64];
    std::snprintf(text, sizeof text, "%.6g", number);
    return std::string(text) + " is outside the allowed range " + info.range.describe() + unit;
  };
  if (const double* real = std::get_if<double>(&value)) return check(*real);
  if (const long long* integer = std::get_if<long long>(&value)) return check(static_cast<double>(*integer));
  if (const auto* word = std::get_if<std::string>(&value)) {
    if (info.choices.empty() || std::find(info.choices.begin(), info.choices.end(), *word) != info.choices.end()) {
      return "";
    }
    return "not one of " + describe_choices(info.choices);
  }
  if (const auto* list = std::get_if<std::vector<double>>(&value)) {
    for (const double item : *list) {
      if (std::string problem = check(item); !problem.empty()) return "list element " + problem;
    }
  }
  return "";
}

class StudyLoader {
 public:
  explicit StudyLoader(Study& study) : study_(study) {}

  void load_file(const std::string& path, int depth) {
    if (depth > kMaximumPresetDepth) {
      throw InputError(path + ": presets nested more than " + std::to_string(kMaximumPresetDepth) +
                       " deep (a preset that includes itself?)");
    }
    load_text(read_study_text(path), depth);
  }

  void load_text(const StudyText& text, int depth) {
    study_.files.push_back(text.name);
    study_.content_hash = fnv1a(study_.content_hash, text.text);
    if (depth == 0) study_.title = header_comment(text.text);

    toml::table document;
    try {
      document = toml::parse(std::string_view(text.text), std::string_view(text.name));
    } catch (const toml::parse_error& error) {
      throw InputError(text.name + ":" + std::to_string(error.source().begin.line) +
                       ": malformed TOML: " + std::string(error.description()));
    }

    // The preset comes first so that the study's own values override it.
    if (const toml::node* preset = document.get("preset")) {
      if (!preset->is_string()) {
        throw InputError(location(text.name, *preset) + ": preset: expected a string path");
      }
      const std::string preset_path = resolve_preset(text, std::string(preset->as_string()->get()),
                                                     location(text.name, *preset));
      load_file(preset_path, depth + 1);
    }

    for (auto&& [section_key, section_node] : document) {
      const std::string section(section_key.str());
      if (section == "preset") continue;
      if (section == "sweep") {
        read_sweep(text, section_node, depth);
        continue;
      }
      const auto& known_sections = parameter_sections();
      if (section_node.is_array_of_tables() &&
          std::find(known_sections.begin(), known_sections.end(), section) != known_sections.end()) {
        throw InputError(location(text.name, section_node) + ": [[" + section + "]]: a section is a single table; write [" +
                         section + "] ([[...]] is only for [[sweep]] cases)");
      }
      if (!section_node.is_table()) {
        // A top-level key: either a misplaced parameter or something unknown.
        throw InputError(location(text.name, section_node) + ": " + section +
                         ": keys belong in a section such as [cell]" + bare_key_suggestion(section));
      }
      const auto& sections = parameter_sections();
      if (std::find(sections.begin(), sections.end(), section) == sections.end()) {
        throw InputError(location(text.name, section_node) + ": " + unknown_section_message(section));
      }
      for (auto&& [key, node] : *section_node.as_table()) {
        const std::string name = section + "." + std::string(key.str());
        assign(name, node, location(text.name, node));
      }
    }
  }

  void apply_override(const std::string& assignment) {
    const std::string where = "--set " + assignment;
    const std::size_t equals = assignment.find('=');
    if (equals == std::string::npos || equals == 0 || equals + 1 == assignment.size()) {
      throw InputError(where + ": expected section.key=value");
    }
    std::string name = assignment.substr(0, equals);
    std::string value_text = assignment.substr(equals + 1);
    const auto trim = [](std::string& s) {
      const std::size_t first = s.find_first_not_of(" \t");
      const std::size_t last = s.find_last_not_of(" \t");
      s = first == std::string::npos ? "" : s.substr(first, last - first + 1);
    };
    trim(name);
    trim(value_text);
    if (name.find('.') == std::string::npos) {
      throw InputError(where + ": " + name + ": expected section.key, e.g. cell.density");
    }
    const ParameterInfo* info = find_parameter(name);
    if (!info && !find_legacy_switch(name)) throw InputError(where + ": " + unknown_key_message(name));
    if (value_text.empty()) throw InputError(where + ": " + name + ": empty value");
    if (value_text.find('\n') != std::string::npos) {
      throw InputError(where + ": " + name + ": value spans several lines");
    }
    toml::table parsed;
    try {
      const std::string line = "value = " + value_text;
      parsed = toml::parse(std::string_view(line), std::string_view("--set"));
    } catch (const toml::parse_error& error) {
      if (info && info->kind == ValueKind::Text) {
        parsed = toml::table{{"value", value_text}};
      } else {
        throw InputError(where + ": " + name + ": cannot read '" + value_text + "' as " +
                         kind_name(info ? info->kind : ValueKind::Boolean));
      }
    }
    assign(name, *parsed.get("value"), where);  // origin: "--set section.key=value"
    study_.content_hash = fnv1a(study_.content_hash, assignment);
  }

  /// [[sweep]] tables: name = "...", set = ["section.key=value", ...]. Each case's overrides
  /// are checked for syntax and keys here; their values when the sweep loads each case.
  void read_sweep(const StudyText& text, const toml::node& node, int depth) {
    const std::string where = location(text.name, node);
    if (depth > 0) throw InputError(where + ": sweep: a preset cannot declare a sweep (only the study file)");
    const toml::array* cases = node.as_array();
    if (!cases || cases->empty() || !cases->is_array_of_tables()) {
      throw InputError(where + ": sweep: expected [[sweep]] tables with name = \"...\" and set = [\"section.key=value\", ...]");
    }
    for (const toml::node& entry : *cases) {
      const toml::table& table = *entry.as_table();
      SweepCase sweep_case;
      sweep_case.where = location(text.name, entry);
      for (auto&& [key, value] : table) {
        const std::string key_name(key.str());
        const std::string at = location(text.name, value);
        if (key_name == "name") {
          if (!value.is_string()) throw InputError(at + ": sweep.name: expected a string");
          sweep_case.name = std::string(value.as_string()->get());
        } else if (key_name == "set") {
          const toml::array* list = value.as_array();
          if (!list) throw InputError(at + ": sweep.set: expected a list of \"section.key=value\" strings");
          for (const toml::node& item : *list) {
            if (!item.is_string()) throw InputError(location(text.name, item) + ": sweep.set: expected a string \"section.key=value\"");
            const std::string assignment(item.as_string()->get());
            const std::size_t equals = assignment.find('=');
            const std::string name = equals == std::string::npos ? assignment : assignment.substr(0, equals);
            const std::string trimmed = name.substr(0, name.find_last_not_of(" \t") + 1);
            if (equals == std::string::npos || (!find_parameter(trimmed) && !find_legacy_switch(trimmed))) {
              throw InputError(location(text.name, item) + ": sweep.set: " +
                               (equals == std::string::npos ? assignment + ": expected section.key=value"
                                                            : unknown_key_message(trimmed)));
            }
            sweep_case.overrides.push_back(assignment);
          }
        } else {
          throw InputError(at + ": sweep." + key_name + ": unknown key (a case has name and set)");
        }
      }
      const bool valid_name = !sweep_case.name.empty() && sweep_case.name != "." && sweep_case.name != ".." &&
                              std::all_of(sweep_case.name.begin(), sweep_case.name.end(), [](char c) {
                                return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
                              });
      if (!valid_name) {
        throw InputError(sweep_case.where + ": sweep.name: '" + sweep_case.name +
                         "': expected letters, digits, '_', '-' or '.' (it names the case's folder)");
      }
      // The case's folder and its log, <name>.log, are names in one folder: each at most 255 bytes.
      if (sweep_case.name.size() > 251) {
        throw InputError(sweep_case.where + ": sweep.name: '" + sweep_case.name.substr(0, 40) + "...' has " +
                         std::to_string(sweep_case.name.size()) +
                         " characters, at most 251 (the case's log <name>.log is a file name of at most 255)");
      }
      for (const SweepCase& other : study_.sweep) {
        if (other.name == sweep_case.name) {
          throw InputError(sweep_case.where + ": sweep.name: '" + sweep_case.name + "' is already a case at " + other.where);
        }
        if (other.name + ".log" == sweep_case.name || sweep_case.name + ".log" == other.name) {
          throw InputError(sweep_case.where + ": sweep.name: '" + sweep_case.name + "' and the case '" + other.name +
                           "' at " + other.where + ": one's folder would be the other's log");
        }
      }
      study_.sweep.push_back(std::move(sweep_case));
    }
  }

 private:
  static std::string location(const std::string& file, const toml::node& node) {
    return file + ":" + std::to_string(node.source().begin.line);
  }

  static std::string resolve_preset(const StudyText& from, const std::string& preset,
                                    const std::string& where) {
    if (from.embedded) {
      const std::string name = (from.folder / preset).lexically_normal().generic_string();
      if (!embedded_studies().count(name)) {
        throw InputError(where + ": preset: no embedded study named " + name);
      }
      return kEmbeddedPrefix + name;
    }
    const std::filesystem::path resolved = (from.folder / preset).lexically_normal();
    std::error_code error;
    if (std::filesystem::is_directory(resolved, error)) {
      throw InputError(where + ": preset: " + resolved.string() + " is a folder, not a study file");
    }
    if (!std::filesystem::is_regular_file(resolved, error)) {
      throw InputError(where + ": preset: " + resolved.string() + " not found");
    }
    return resolved.string();
  }

  void assign(const std::string& name, const toml::node& node, const std::string& where) {
    const ParameterInfo* info = find_parameter(name);
    if (!info) {
      if (!find_legacy_switch(name)) throw InputError(where + ": " + unknown_key_message(name));
      if (!node.is_boolean()) {
        throw InputError(where + ": " + name + ": expected true or false, got " + describe_toml_type(node));
      }
      study_.legacy_settings.push_back({name, node.as_boolean()->get(), where});
      return;
    }
    ParameterValue value;
    try {
      value = convert(*info, node);
    } catch (const InputError& error) {
      throw InputError(where + ": " + name + ": " + error.what());
    }
    if (const std::string problem = range_violation(*info, value); !problem.empty()) {
      throw InputError(where + ": " + name + " = " + format_value(value) + ": " + problem);
    }
    info->set(study_.parameters, value);
    study_.origin[name] = where;
  }

  Study& study_;
};

/// Parameters that a study may ask to be derived from others (interface.theta_young_deg).
void resolve_derived_parameters(Study& study) {
  Parameters& p = study.parameters;
  if (p.interface.theta_young_deg <= 0.0) return;
  const bool adhesion = p.substrate.enabled && p.adhesion.enabled;
  // The work the discrete model holds, with its pair cutoff (scene/derived_physics.hpp).
  const double work =
      adhesion ? flat_adhesion_work_with_cutoff(FlatGapLaw{p.adhesion.beta_cell, p.adhesion.beta_substrate,
                                                           LennardJones{p.adhesion.epsilon, p.adhesion.sigma0}},
                                                p.adhesion.cutoff_sigma0 * p.adhesion.sigma0, p.mesh.physical_dim())
               : 0.0;
  const double cosine = std::cos(p.interface.theta_young_deg * 3.14159265358979323846 / 180.0);
  const double gamma_ms = p.interface.gamma_cs + p.interface.gamma_cm * cosine - work;
  if (!(gamma_ms > 0.0)) {
    char text[96];
    std::snprintf(text, sizeof text, "%.4g", gamma_ms);
    throw InputError(study.origin.at("interface.theta_young_deg") + ": interface.theta_young_deg needs gamma_ms = " +
                     text + " N/m, not positive: raise the angle, lower the adhesion work or raise gamma_cs");
  }
  p.interface.gamma_ms = gamma_ms;
  study.origin["interface.gamma_ms"] = adhesion ? "derived from interface.theta_young_deg (adhesion work counted)"
                                                : "derived from interface.theta_young_deg";
}

std::string origin_of(const Study& study, const std::string& name);

/// The replaced time switches a study set, read on top of its time.scheme into the scheme of
/// their combination, with one note naming the new key; a combination no scheme has is refused.
void resolve_legacy_switches(Study& study) {
  if (study.legacy_settings.empty()) return;
  const std::string base = study.parameters.time.scheme;
  TimeSchemeSwitches switches = study.parameters.time.switches();
  const LegacySetting& last = study.legacy_settings.back();
  std::string keys, keys_with_places;  // "time.implicit_bulk = true" and the same with "(file:line)"
  for (const LegacySetting& setting : study.legacy_settings) {
    switches.*(find_legacy_switch(setting.name)->field) = setting.value;
    const std::string key = setting.name + (setting.value ? " = true" : " = false");
    const std::string separator = keys.empty() ? "" : ", ";
    keys += separator + key + (setting.where == last.where ? "" : " (" + setting.where + ")");
    keys_with_places += separator + key + " (" + setting.where + ")";
  }
  const TimeScheme* scheme = find_time_scheme(switches);
  if (!scheme) {
    throw InputError(last.where + ": " + keys + " on time.scheme = \"" + base + "\" (" + origin_of(study, "time.scheme") +
                     ") is a combination no scheme has been tested with; set time.scheme to one of " +
                     describe_choices(find_parameter("time.scheme")->choices));
  }
  study.parameters.time.scheme = std::string(scheme->name);
  study.origin["time.scheme"] = "read from " + keys_with_places;
  study.notes.push_back(last.where + ": " + (study.legacy_settings.size() == 1 ? "this key is" : "these keys are") +
                        " replaced by time.scheme; read as time.scheme = \"" + std::string(scheme->name) +
                        "\" (write that instead; the old keys are read until the next release)");
  study.legacy_settings.clear();
}

/// Where a value came from, for a message: its file and line, or the study for a default.
std::string origin_of(const Study& study, const std::string& name) {
  const std::string& origin = study.origin.at(name);
  return origin == "default" ? study.source + " (" + name + " default)" : origin;
}

/// What an axisymmetric scene (mesh.geometry = "axisymmetric") needs and what it does not have:
/// a 2D mesh whose axis r = 0 runs along mesh lines (even core and column counts), and none of
/// the ingredients that have no axisymmetric form in the toolkit (surface elasticity and
/// viscosity).
void check_axisymmetric_scene(const Study& study) {
  const Parameters& p = study.parameters;
  const std::string where = origin_of(study, "mesh.geometry");
  const auto refuse = [&](const std::string& key, const std::string& why) {
    throw InputError(origin_of(study, key) + ": " + key + " with mesh.geometry = \"axisymmetric\" (" + where + "): " + why);
  };
  if (p.mesh.dim != 2) refuse("mesh.dim", "the meridional mesh is 2D; set mesh.dim = 2");
  if (p.mesh.cell_core_cells % 2 != 0) {
    refuse("mesh.cell_core_cells", "needs an even count, " + std::to_string(p.mesh.cell_core_cells) +
                                       " given, so that the axis r = 0 runs along a mesh line of the cell");
  }
  if (p.substrate.enabled && (p.mesh.substrate_core_cells + 2 * p.mesh.substrate_ring_layers) % 2 != 0) {
    refuse("mesh.substrate_core_cells", "needs mesh.substrate_core_cells + 2 mesh.substrate_ring_layers even, so that "
                                        "the axis r = 0 runs along a column line of the substrate");
  }
  if (p.substrate.surface_lame_lambda > 0.0 || p.substrate.surface_lame_mu > 0.0) {
    refuse(p.substrate.surface_lame_lambda > 0.0 ? "substrate.surface_lame_lambda" : "substrate.surface_lame_mu",
           "the surface elasticity has no axisymmetric form here; set both surface Lame constants to 0");
  }
  if (p.interface.surface_viscosity > 0.0) {
    refuse("interface.surface_viscosity", "the surface viscosity has no axisymmetric form here; set it to 0");
  }
}

/// Values each in range that cannot hold together.
void check_contradictions(const Study& study) {
  const Parameters& p = study.parameters;
  // An actin switch (Eq. 2-3) after t_end is a shortened run, not a contradiction: derive_physics
  // notes it (DerivedPhysics::notes).
  const TimeSchemeSwitches scheme = p.time.switches();
  if (p.nematic.implicit_diffusion && p.nematic.max_substeps > 1) {
    throw InputError(origin_of(study, "nematic.implicit_diffusion") + ": nematic.implicit_diffusion = true and " +
                     "nematic.max_substeps = " + std::to_string(p.nematic.max_substeps) + " (" +
                     origin_of(study, "nematic.max_substeps") +
                     ") both set: the implicit diffusion replaces the substeps; set nematic.max_substeps = 1");
  }
  if (p.mesh.cell_smoothing_interval > 0.0 && p.mesh.cell_smoothing_every_steps > 0) {
    throw InputError(origin_of(study, "mesh.cell_smoothing_interval") + ": mesh.cell_smoothing_interval and " +
                     "mesh.cell_smoothing_every_steps (" + origin_of(study, "mesh.cell_smoothing_every_steps") +
                     ") both set: the rezones are counted in time or in steps, not both; set the other to 0");
  }
  if (scheme.implicit_substrate_bulk && !(p.substrate.poisson_ratio > 0.0)) {
    throw InputError(origin_of(study, "time.scheme") + ": time.scheme = \"" + p.time.scheme + "\" needs " +
                     "substrate.poisson_ratio > 0 (the substrate's lambda part is Newmark-corrected; " +
                     origin_of(study, "substrate.poisson_ratio") + ")");
  }
  if (p.mesh.axisymmetric()) check_axisymmetric_scene(study);
  if (p.time.implicit_preconditioner != "diagonal" && !scheme.implicit_viscosity) {
    throw InputError(origin_of(study, "time.implicit_preconditioner") + ": time.implicit_preconditioner = \"" +
                     p.time.implicit_preconditioner + "\" needs an imex time.scheme (" + origin_of(study, "time.scheme") +
                     " is \"" + p.time.scheme + "\"): it preconditions the implicit kick");
  }
}

/// The command line's overrides after the files, then what every loaded study gets: the derived
/// parameters and the contradictions check.
void apply_overrides_and_check(Study& study, StudyLoader& loader, const std::vector<std::string>& overrides) {
  for (const std::string& assignment : overrides) {
    loader.apply_override(assignment);
    study.overrides.push_back(assignment);
  }
  resolve_legacy_switches(study);
  resolve_derived_parameters(study);
  check_contradictions(study);
}

/// Both entry points: the study named `source`, its text read by `load`, then the overrides.
template <typename Load>
Study load_study_with(const std::string& source, const std::vector<std::string>& overrides, Load&& load) {
  Study study;
  study.source = source;
  study.content_hash = 14695981039346656037ull;
  for (const ParameterInfo& info : parameter_schema()) study.origin[info.name] = "default";
  StudyLoader loader(study);
  load(loader);
  apply_overrides_and_check(study, loader, overrides);
  return study;
}

}  // namespace

void check_stored_study(const Study& study, const std::string& where) {
  for (const ParameterInfo& info : parameter_schema()) {
    const ParameterValue value = info.get(study.parameters);
    const auto not_finite = [](double number) { return !std::isfinite(number); };
    bool finite = true;
    if (const double* real = std::get_if<double>(&value)) finite = !not_finite(*real);
    if (const auto* list = std::get_if<std::vector<double>>(&value)) finite = std::none_of(list->begin(), list->end(), not_finite);
    if (!finite) throw InputError(where + ": stored parameter " + info.name + " is not a finite number");
    if (std::string problem = range_violation(info, value); !problem.empty()) {
      throw InputError(where + ": stored parameter " + info.name + " = " + format_value(value) + ": " + problem);
    }
  }
  try {
    check_contradictions(study);
  } catch (const InputError& error) {
    throw InputError(where + ": stored parameters contradict each other: " + error.what());
  }
}

Study with_overrides(const Study& base, const std::vector<std::string>& overrides) {
  Study study = base;
  StudyLoader loader(study);
  apply_overrides_and_check(study, loader, overrides);
  return study;
}

Study load_study(const std::string& path, const std::vector<std::string>& overrides) {
  return load_study_with(path, overrides, [&](StudyLoader& loader) { loader.load_file(path, 0); });
}

Study load_study_text(const std::string& text, const std::string& name,
                      const std::vector<std::string>& overrides) {
  StudyText study_text;
  study_text.name = name;
  study_text.text = text;
  study_text.folder = std::filesystem::path(name).parent_path();
  check_study_text(study_text);
  return load_study_with(name, overrides, [&](StudyLoader& loader) { loader.load_text(study_text, 0); });
}

std::string default_study_name() { return std::string(kEmbeddedPrefix) + "default.toml"; }

std::vector<std::string> embedded_study_names() {
  std::vector<std::string> names;
  for (const auto& [name, text] : embedded_studies()) names.push_back(name);
  return names;
}

std::string hash_hex(std::uint64_t hash) {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(hash));
  return text;
}

}  // namespace cellspread
