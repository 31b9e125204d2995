#include "io/results.hpp"

#include "io/report.hpp"
#include "params/schema.hpp"
#include "util/version.hpp"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <ctime>

namespace cellspread::io {

namespace {

void write_parameter(H5File& file, const std::string& group, const std::string& key,
                     const ParameterValue& value) {
  std::visit(
      [&](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, long long>) {
          file.write_attribute(group, key, static_cast<std::int64_t>(v));
        } else if constexpr (std::is_same_v<T, std::vector<double>>) {
          file.write_attribute(group, key, std::span<const double>(v));
        } else if constexpr (std::is_same_v<T, std::string>) {
          file.write_attribute(group, key, std::string_view(v));
        } else {
          file.write_attribute(group, key, v);
        }
      },
      value);
}

std::string utc_now() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

}  // namespace

void write_study_metadata(H5File& file, const Study& study, const DerivedPhysics& derived) {
  for (const ParameterInfo& info : parameter_schema()) {
    const std::string group = "/parameters/" + info.section();
    const std::string units = "/units/" + info.section();
    file.create_group(group);
    file.create_group(units);
    write_parameter(file, group, info.key(), info.get(study.parameters));
    file.write_attribute(units, info.key(), std::string_view(info.unit));
  }

  file.create_group("/derived");
  const auto angle = [&](const char* name, const ContactAngle& a) {
    file.write_attribute("/derived", std::string("cos_") + name, a.cosine);
    // No angle is stored as NaN in HDF5 (null in the JSON report).
    file.write_attribute("/derived", std::string(name) + "_deg", a.degrees.value_or(std::nan("")));
  };
  angle("theta_young", derived.young);
  angle("theta_modified", derived.modified);
  angle("theta_effective", derived.effective);
  angle("theta_effective_modified", derived.effective_modified);
  file.write_attribute("/derived", "flat_gap_m", derived.flat_gap_m);
  file.write_attribute("/derived", "adhesion_work_J_per_m2", derived.adhesion_work_J_per_m2);
  file.write_attribute("/derived", "dt_used_s", derived.dt_used_s);
  file.write_attribute("/derived", "dt_binding_mechanism", std::string_view(derived.binding_mechanism));
  for (const CriticalStep& step : derived.critical_steps) {
    file.write_attribute("/derived", "dt_critical_" + step.mechanism + "_s", step.dt);
  }
  file.write_attribute("/derived", "warning_count", static_cast<std::int64_t>(derived.warnings.size()));

  file.create_group("/report");
  file.write_attribute("/report", "json", std::string_view(study_report_json(study, derived).dump()));

  const BuildInfo& build = build_info();
  file.create_group("/provenance");
  file.write_attribute("/provenance", "version", std::string_view(build.version));
  file.write_attribute("/provenance", "git_hash", std::string_view(build.git_hash));
  file.write_attribute("/provenance", "git_dirty", build.git_dirty);
  file.write_attribute("/provenance", "compiler", std::string_view(build.compiler));
  file.write_attribute("/provenance", "build_type", std::string_view(build.build_type));
  file.write_attribute("/provenance", "threads", static_cast<std::int64_t>(omp_get_max_threads()));
  file.write_attribute("/provenance", "study_source", std::string_view(study.source));
  file.write_attribute("/provenance", "study_hash", std::string_view(hash_hex(study.content_hash)));
  std::string overrides;
  for (const std::string& assignment : study.overrides) overrides += (overrides.empty() ? "" : "\n") + assignment;
  file.write_attribute("/provenance", "overrides", std::string_view(overrides));
  file.write_attribute("/provenance", "created_utc", std::string_view(utc_now()));
}

}  // namespace cellspread::io
