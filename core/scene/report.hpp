#pragma once
// Reports of a study: its resolved parameters and what they imply (scene/derived_physics.hpp), as
// JSON (`cellspread params --json`, stored in every output) and as text for a terminal.

#include "io/json.hpp"
#include "io/results.hpp"
#include "params/study.hpp"
#include "scene/derived_physics.hpp"

#include <string>

namespace cellspread {

/// {"study": {...}, "parameters": {section: {key: value}}, "units": {...}, "derived": {...},
///  "mesh": {"cell": {...}, "substrate": {...}}, "warnings": [...]}
io::Json study_report_json(const Study& study, const DerivedPhysics& derived);

/// What every output file records of the derived physics (/derived attributes: the four angles'
/// cosines and degrees, NaN for no angle, the flat gap, the adhesion work, the step used, its
/// binding mechanism, every critical step, the warning count) and the JSON report.
io::DerivedRecord derived_record(const Study& study, const DerivedPhysics& derived);

/// The same report for a person: parameters with units and origin, then derived physics.
std::string study_report_text(const Study& study, const DerivedPhysics& derived);

/// Every parameter: name, unit, default, range, equation, help (`params --describe`).
std::string describe_parameters();

/// The same as a Markdown page, one table per section (`params --describe --markdown`, which
/// writes reference/parameters.md).
std::string describe_parameters_markdown();

}  // namespace cellspread
