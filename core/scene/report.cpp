#include "scene/report.hpp"

#include "params/schema.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace cellspread {

using io::Json;

namespace {

Json value_json(const ParameterValue& value) {
  struct ToJson {
    Json operator()(double v) const { return Json(v); }
    Json operator()(long long v) const { return Json(v); }
    Json operator()(bool v) const { return Json(v); }
    Json operator()(const std::string& v) const { return Json(v); }
    Json operator()(const std::vector<double>& v) const {
      Json list = Json::array();
      for (const double item : v) list.push_back(item);
      return list;
    }
  };
  return std::visit(ToJson{}, value);
}

Json angle_degrees(const ContactAngle& angle) { return Json(angle.degrees); }

Json body_json(const BodySummary& body) {
  Json j = Json::object();
  j["elements"] = body.elements;
  j["nodes"] = body.nodes;
  j["min_scaled_jacobian"] = body.quality.min_scaled_jacobian;
  j["max_scaled_jacobian"] = body.quality.max_scaled_jacobian;
  j["min_edge_m"] = body.quality.min_edge_length;
  j["max_edge_m"] = body.quality.max_edge_length;
  j["min_characteristic_length_m"] = body.quality.min_characteristic_length;
  j["volume_m3"] = body.quality.total_volume;
  return j;
}

std::string number(double value, const char* pattern = "%.4g") {
  char text[48];
  std::snprintf(text, sizeof text, pattern, value);
  return text;
}

std::string angle_text(const ContactAngle& angle) {
  return "cos = " + number(angle.cosine) +
         (angle.degrees ? ", angle = " + number(*angle.degrees) + " deg" : ", no angle");
}

}  // namespace

Json study_report_json(const Study& study, const DerivedPhysics& d) {
  // Sub-objects are built apart and moved in: a reference into `report` would dangle as soon as
  // a later member is added.
  Json meta = Json::object();
  meta["source"] = study.source;
  meta["title"] = study.title;
  Json files = Json::array();
  for (const std::string& file : study.files) files.push_back(file);
  meta["files"] = files;
  Json overrides = Json::array();
  for (const std::string& assignment : study.overrides) overrides.push_back(assignment);
  meta["overrides"] = overrides;
  meta["content_hash"] = hash_hex(study.content_hash);

  Json parameters = Json::object();
  Json units = Json::object();
  for (const ParameterInfo& info : parameter_schema()) {
    parameters[info.section()][info.key()] = value_json(info.get(study.parameters));
    units[info.name] = info.unit;
  }

  Json derived = Json::object();
  derived["cos_theta_young"] = d.young.cosine;
  derived["theta_young_deg"] = angle_degrees(d.young);
  derived["cos_theta_modified"] = d.modified.cosine;
  derived["theta_modified_deg"] = angle_degrees(d.modified);
  derived["cos_theta_effective"] = d.effective.cosine;
  derived["theta_effective_deg"] = angle_degrees(d.effective);
  derived["cos_theta_effective_modified"] = d.effective_modified.cosine;
  derived["theta_effective_modified_deg"] = angle_degrees(d.effective_modified);
  derived["flat_gap_m"] = d.flat_gap_m;
  derived["adhesion_work_J_per_m2"] = d.adhesion_work_J_per_m2;
  derived["adhesion_work_cutoff_J_per_m2"] = d.adhesion_work_cutoff_J_per_m2;
  derived["peak_traction_Pa"] = d.peak_traction_Pa;
  derived["adhesion_stiffness_Pa_per_m"] = d.adhesion_stiffness_Pa_per_m;
  derived["laplace_pressure_Pa"] = d.laplace_pressure_Pa;
  derived["volumetric_strain"] = d.volumetric_strain;
  derived["ohnesorge"] = d.ohnesorge;
  derived["capillary_viscous_time_s"] = d.capillary_viscous_time_s;
  derived["inertial_time_s"] = d.inertial_time_s;
  derived["sound_speed_cell_m_per_s"] = d.sound_speed_cell_m_per_s;
  derived["active_over_capillary"] = d.active_over_capillary;
  derived["area_unit_A0_m2"] = d.area_unit_A0_m2;
  derived["lame_lambda_Pa"] = d.lame_lambda_Pa;
  derived["lame_mu_Pa"] = d.lame_mu_Pa;
  derived["substrate_p_wave_m_per_s"] = d.substrate_p_wave_m_per_s;
  derived["substrate_s_wave_m_per_s"] = d.substrate_s_wave_m_per_s;
  Json steps = Json::object();
  for (const CriticalStep& step : d.critical_steps) steps[step.mechanism] = step.dt;
  derived["dt_critical_s"] = std::move(steps);
  derived["dt_binding_mechanism"] = d.binding_mechanism;
  derived["dt_used_s"] = d.dt_used_s;
  derived["steps_to_end"] = d.steps_to_end;

  Json mesh = Json::object();
  mesh["cell"] = body_json(d.cell_mesh);
  mesh["substrate"] = d.substrate_mesh ? body_json(*d.substrate_mesh) : Json();

  Json warnings = Json::array();
  for (const std::string& warning : d.warnings) warnings.push_back(warning);

  Json report = Json::object();
  report["study"] = std::move(meta);
  report["parameters"] = std::move(parameters);
  report["units"] = std::move(units);
  report["derived"] = std::move(derived);
  report["mesh"] = std::move(mesh);
  report["warnings"] = std::move(warnings);
  Json notes = Json::array();
  for (const std::string& note : d.notes) notes.push_back(note);
  report["notes"] = std::move(notes);
  return report;
}

std::string study_report_text(const Study& study, const DerivedPhysics& d) {
  std::ostringstream out;
  out << "study   " << study.source << (study.title.empty() ? "" : "  (" + study.title + ")") << "\n";
  for (std::size_t i = 1; i < study.files.size(); ++i) out << "preset  " << study.files[i] << "\n";
  for (const std::string& assignment : study.overrides) out << "--set   " << assignment << "\n";

  std::string section;
  for (const ParameterInfo& info : parameter_schema()) {
    if (info.section() != section) {
      section = info.section();
      out << "\n[" << section << "]\n";
    }
    char line[200];
    std::snprintf(line, sizeof line, "  %-26s %-22s %-8s %s\n", info.key().c_str(),
                  format_value(info.get(study.parameters)).c_str(), info.unit.c_str(),
                  study.origin.at(info.name).c_str());
    out << line;
  }

  out << "\nderived physics\n";
  out << "  Young (Eq. 1)                      " << angle_text(d.young) << "\n";
  out << "  modified Young (Eq. 2)             " << angle_text(d.modified) << "\n";
  out << "  effective, adhesion work counted   " << angle_text(d.effective) << "\n";
  out << "  effective, late stage              " << angle_text(d.effective_modified) << "\n";
  out << "  flat-gap equilibrium g*            " << number(d.flat_gap_m) << " m\n";
  out << "  adhesion work w = -U(g*)           " << number(d.adhesion_work_J_per_m2) << " J/m^2 ("
      << number(d.adhesion_work_cutoff_J_per_m2) << " with the pair cutoff: the angles use it)\n";
  out << "  peak adhesive traction             " << number(d.peak_traction_Pa) << " Pa\n";
  out << "  adhesion stiffness dT/dg at g*     " << number(d.adhesion_stiffness_Pa_per_m) << " Pa/m\n";
  out << "  Laplace pressure                   " << number(d.laplace_pressure_Pa) << " Pa (volumetric strain "
      << number(d.volumetric_strain) << ")\n";
  out << "  Ohnesorge number                   " << number(d.ohnesorge) << "\n";
  out << "  capillary-viscous time r mu/gamma  " << number(d.capillary_viscous_time_s) << " s\n";
  out << "  inertial time sqrt(rho r^3/gamma)  " << number(d.inertial_time_s) << " s\n";
  out << "  active stress / Laplace pressure   " << number(d.active_over_capillary) << "\n";
  out << "  substrate Lame lambda, mu          " << number(d.lame_lambda_Pa) << ", " << number(d.lame_mu_Pa)
      << " Pa; waves c_p " << number(d.substrate_p_wave_m_per_s) << ", c_s " << number(d.substrate_s_wave_m_per_s)
      << " m/s\n";

  const auto mesh_line = [&](const char* name, const BodySummary& body) {
    out << "  " << name << body.elements << " elements, " << body.nodes << " nodes; scaled Jacobian "
        << number(body.quality.min_scaled_jacobian, "%.3f") << " to "
        << number(body.quality.max_scaled_jacobian, "%.3f") << "; smallest element "
        << number(body.quality.min_characteristic_length) << " m\n";
  };
  out << "\nmeshes\n";
  mesh_line("cell       ", d.cell_mesh);
  if (d.substrate_mesh) mesh_line("substrate  ", *d.substrate_mesh);

  out << "\ncritical time steps\n";
  std::size_t name_width = 20;
  for (const CriticalStep& step : d.critical_steps) name_width = std::max(name_width, step.mechanism.size());
  for (const CriticalStep& step : d.critical_steps) {
    char value[32];
    std::snprintf(value, sizeof value, " %10.3e s   ", step.dt);
    out << "  " << step.mechanism << std::string(name_width - step.mechanism.size(), ' ') << value << step.formula
        << (step.mechanism == d.binding_mechanism ? "   <- binding" : "") << "\n";
  }
  out << "  step used " << number(d.dt_used_s) << " s, " << number(d.steps_to_end, "%.0f")
      << " steps to t_end\n";

  out << "\n" << (d.warnings.empty() ? "no warnings" : std::to_string(d.warnings.size()) + " warnings") << "\n";
  for (const std::string& warning : d.warnings) out << "  warning: " << warning << "\n";
  for (const std::string& note : d.notes) out << "  note: " << note << "\n";
  return out.str();
}

std::string describe_parameters() {
  std::ostringstream out;
  out << "Every study parameter: section.key, unit, default, allowed range, paper equation.\n"
         "Set one in a study file under [section], or on the command line with\n"
         "--set section.key=value. Units are SI.\n";
  const Parameters defaults;
  std::string section;
  for (const ParameterInfo& info : parameter_schema()) {
    if (info.section() != section) {
      section = info.section();
      out << "\n[" << section << "]\n";
    }
    const bool numeric = info.kind == ValueKind::Real || info.kind == ValueKind::Integer ||
                         info.kind == ValueKind::RealList;
    char line[320];
    std::snprintf(line, sizeof line, "  %-32s %-7s default %-12s %-16s %-12s %s\n", info.name.c_str(),
                  info.unit.c_str(), format_value(info.get(defaults)).c_str(),
                  numeric ? info.range.describe().c_str() : describe_choices(info.choices).c_str(),
                  info.equation.c_str(), info.help.c_str());
    out << line;
  }
  return out.str();
}

std::string describe_parameters_markdown() {
  std::ostringstream out;
  out << "# Parameters\n\n"
         "Every study parameter with its unit, default, allowed range and the paper's equation, "
         "generated from the schema (`core/params/schema.cpp`) by "
         "`cellspread params --describe --markdown > reference/parameters.md`; a test checks that "
         "this page is the program's. Set one in a study file under `[section]`, or on the command "
         "line with `--set section.key=value`. Units are SI (2D scenes: per metre of depth where a "
         "quantity is per length).\n";
  const Parameters defaults;
  std::string section;
  const auto cell = [](std::string text) {
    std::string escaped;
    for (const char c : text) {
      if (c == '|') escaped += "\\";
      escaped += c;
    }
    return escaped;
  };
  for (const ParameterInfo& info : parameter_schema()) {
    if (info.section() != section) {
      section = info.section();
      out << "\n## [" << section << "]\n\n| key | unit | default | range | equation | meaning |\n"
          << "|---|---|---|---|---|---|\n";
    }
    const bool numeric = info.kind == ValueKind::Real || info.kind == ValueKind::Integer ||
                         info.kind == ValueKind::RealList;
    out << "| `" << info.name << "` | " << cell(info.unit) << " | `" << cell(format_value(info.get(defaults)))
        << "` | " << cell(numeric ? info.range.describe() : describe_choices(info.choices)) << " | "
        << cell(info.equation) << " | " << cell(info.help) << " |\n";
  }
  return out.str();
}

io::DerivedRecord derived_record(const Study& study, const DerivedPhysics& derived) {
  io::DerivedRecord record;
  auto& attributes = record.attributes;
  const auto angle = [&](const char* name, const ContactAngle& a) {
    attributes.emplace_back(std::string("cos_") + name, a.cosine);
    // No angle is stored as NaN in HDF5 (null in the JSON report).
    attributes.emplace_back(std::string(name) + "_deg", a.degrees.value_or(std::nan("")));
  };
  angle("theta_young", derived.young);
  angle("theta_modified", derived.modified);
  angle("theta_effective", derived.effective);
  angle("theta_effective_modified", derived.effective_modified);
  attributes.emplace_back("flat_gap_m", derived.flat_gap_m);
  attributes.emplace_back("adhesion_work_J_per_m2", derived.adhesion_work_J_per_m2);
  attributes.emplace_back("dt_used_s", derived.dt_used_s);
  attributes.emplace_back("dt_binding_mechanism", derived.binding_mechanism);
  for (const CriticalStep& step : derived.critical_steps) {
    attributes.emplace_back("dt_critical_" + step.mechanism + "_s", step.dt);
  }
  attributes.emplace_back("warning_count", static_cast<std::int64_t>(derived.warnings.size()));
  record.report_json = study_report_json(study, derived).dump();
  return record;
}

}  // namespace cellspread
