#pragma once
// The parameter schema: for every `section.key` of a study, its type, unit, default, range,
// equation number and help text, and how it reads and writes the Parameters struct. This is
// the one place where a parameter is bound to the study file and to the command line.

#include "params/parameters.hpp"

#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace cellspread {

/// A parameter's value as read from a study: real, integer, boolean, text or a list of reals.
using ParameterValue = std::variant<double, long long, bool, std::string, std::vector<double>>;

enum class ValueKind { Real, Integer, Boolean, Text, RealList };

/// An interval with open or closed ends; infinite ends are open.
struct Range {
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  bool lower_open = true;
  bool upper_open = true;

  static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true, true}; }
  static Range non_negative() { return {0.0, std::numeric_limits<double>::infinity(), false, true}; }
  static Range closed(double lo, double hi) { return {lo, hi, false, false}; }
  static Range open(double lo, double hi) { return {lo, hi, true, true}; }
  static Range any() { return {}; }

  bool contains(double value) const;
  /// "(0, inf)", "[2, 3]", "(-1, 0.5)".
  std::string describe() const;
};

/// "{a, b}": a text parameter's allowed values as `--describe` and messages list them.
std::string describe_choices(const std::vector<std::string>& choices);

struct ParameterInfo {
  std::string name;      ///< "cell.density"
  ValueKind kind;
  std::string unit;      ///< SI unit, "-" for dimensionless
  std::string equation;  ///< "Eq. 25" where the paper has one, else ""
  std::string help;      ///< one line
  Range range;           ///< for reals and integers (each element of a list)
  std::vector<std::string> choices;  ///< for text: the allowed values (never empty for text)
  std::function<ParameterValue(const Parameters&)> get;
  std::function<void(Parameters&, const ParameterValue&)> set;

  std::string section() const { return name.substr(0, name.find('.')); }
  std::string key() const { return name.substr(name.find('.') + 1); }
};

/// Every parameter, in the order `--describe` lists them.
const std::vector<ParameterInfo>& parameter_schema();

/// The parameter named `name` ("section.key"), or nullptr.
const ParameterInfo* find_parameter(const std::string& name);

/// A key of the time section that `time.scheme` replaced: each names one switch of a scheme
/// (params/time_scheme.hpp). A study that sets them is read as the scheme their combination
/// names, with a note naming the new key; a combination outside the table is refused.
struct LegacySwitch {
  std::string name;                     ///< "time.implicit_viscosity"
  bool TimeSchemeSwitches::*field;  ///< the switch it sets
};

/// The replaced keys, each read (as true or false) until the release after the one that
/// replaced them.
const std::vector<LegacySwitch>& legacy_switches();

/// The replaced key named `name`, or nullptr.
const LegacySwitch* find_legacy_switch(const std::string& name);

/// The section names in schema order: cell, nematic, substrate, interface, adhesion, time,
/// output, mesh.
const std::vector<std::string>& parameter_sections();

/// The closest name among `candidates` by edit distance, if one is close enough to be a typo.
std::optional<std::string> nearest_name(const std::string& name,
                                        const std::vector<std::string>& candidates);

/// "1000", "2.2e+08", "true", "[1e-06, 2e-06]": a value as a study file would spell it.
std::string format_value(const ParameterValue& value);

/// Type name for messages: "a real number", "an integer", ...
std::string kind_name(ValueKind kind);

}  // namespace cellspread
