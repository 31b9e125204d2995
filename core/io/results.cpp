#include "io/results.hpp"

#include "params/schema.hpp"
#include "util/version.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <stdexcept>
#include <type_traits>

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

ParameterValue read_parameter(const H5File& file, const std::string& group, const ParameterInfo& info) {
  const std::string key = info.key();
  switch (info.kind) {
    case ValueKind::Real: return file.read_attribute<double>(group, key);
    case ValueKind::Integer: return static_cast<long long>(file.read_attribute<std::int64_t>(group, key));
    case ValueKind::Boolean: return file.read_attribute<bool>(group, key);
    case ValueKind::Text: return file.read_attribute<std::string>(group, key);
    case ValueKind::RealList: return file.read_attribute<std::vector<double>>(group, key);
  }
  return {};
}

std::string text_attribute_or(const H5File& file, const std::string& name, const std::string& fallback) {
  return file.has_attribute("/provenance", name) ? file.read_attribute<std::string>("/provenance", name) : fallback;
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

void write_study_metadata(H5File& file, const Study& study, const DerivedRecord& derived) {
  for (const ParameterInfo& info : parameter_schema()) {
    const std::string group = "/parameters/" + info.section();
    const std::string units = "/units/" + info.section();
    file.create_group(group);
    file.create_group(units);
    write_parameter(file, group, info.key(), info.get(study.parameters));
    file.write_attribute(units, info.key(), std::string_view(info.unit));
    // Where the value came from ("study.toml:12", "--set ...", "default"), for `params FILE.h5`.
    const auto origin = study.origin.find(info.name);
    if (origin != study.origin.end()) {
      file.create_group("/origins/" + info.section());
      file.write_attribute("/origins/" + info.section(), info.key(), std::string_view(origin->second));
    }
  }

  file.create_group("/derived");
  for (const auto& [name, value] : derived.attributes) {
    std::visit([&, &attribute = name](const auto& v) {
      if constexpr (std::is_same_v<std::decay_t<decltype(v)>, std::string>) {
        file.write_attribute("/derived", attribute, std::string_view(v));
      } else {
        file.write_attribute("/derived", attribute, v);
      }
    }, value);
  }

  file.create_group("/report");
  file.write_attribute("/report", "json", std::string_view(derived.report_json));

  const BuildInfo& build = build_info();
  file.create_group("/provenance");
  file.write_attribute("/provenance", "version", std::string_view(build.version));
  file.write_attribute("/provenance", "git_hash", std::string_view(build.git_hash));
  file.write_attribute("/provenance", "git_dirty", build.git_dirty);
  file.write_attribute("/provenance", "compiler", std::string_view(build.compiler));
  file.write_attribute("/provenance", "build_type", std::string_view(build.build_type));
  file.write_attribute("/provenance", "compiler_flags", std::string_view(build.compiler_flags));
  file.write_attribute("/provenance", "threads", static_cast<std::int64_t>(omp_get_max_threads()));
  file.write_attribute("/provenance", "study_source", std::string_view(study.source));
  file.write_attribute("/provenance", "study_title", std::string_view(study.title));
  // FNV-1a over the bytes of the study file, each preset it reads and each --set override.
  file.write_attribute("/provenance", "study_hash", std::string_view(hash_hex(study.content_hash)));
  std::string overrides;
  for (const std::string& assignment : study.overrides) overrides += (overrides.empty() ? "" : "\n") + assignment;
  file.write_attribute("/provenance", "overrides", std::string_view(overrides));
  file.write_attribute("/provenance", "created_utc", std::string_view(utc_now()));
}

Study read_study_metadata(const H5File& file) {
  if (file.kind("/parameters") != ObjectKind::group) {
    throw std::runtime_error(file.path().string() + ": no /parameters group (not a cellspread output)");
  }
  Study study;
  const std::string where = file.path().string();
  for (const ParameterInfo& info : parameter_schema()) {
    const std::string group = "/parameters/" + info.section();
    if (file.kind(group) == ObjectKind::group && file.has_attribute(group, info.key())) {
      info.set(study.parameters, read_parameter(file, group, info));
      const std::string origins = "/origins/" + info.section();
      study.origin[info.name] = file.kind(origins) == ObjectKind::group && file.has_attribute(origins, info.key())
                                    ? file.read_attribute<std::string>(origins, info.key())
                                    : where;
    } else {
      study.origin[info.name] = "default (not in " + where + ")";
    }
  }
  // A file written before time.scheme holds the switches it replaced: read as their scheme.
  if (study.origin["time.scheme"].rfind("default (not in ", 0) == 0 && file.kind("/parameters/time") == ObjectKind::group) {
    TimeSchemeSwitches switches;
    bool any = false;
    for (const LegacySwitch& legacy : legacy_switches()) {
      const std::string key = legacy.name.substr(legacy.name.find('.') + 1);
      if (!file.has_attribute("/parameters/time", key)) continue;
      switches.*legacy.field = file.read_attribute<bool>("/parameters/time", key);
      any = true;
    }
    if (any) {
      const TimeScheme* scheme = find_time_scheme(switches);
      if (!scheme) throw std::runtime_error(where + ": its stored time switches make no time.scheme this cellspread has");
      study.parameters.time.scheme = std::string(scheme->name);
      study.origin["time.scheme"] = where + " (read from the time switches it stores)";
    }
  }
  study.source = text_attribute_or(file, "study_source", where);
  study.title = text_attribute_or(file, "study_title", "");
  study.files = {study.source};
  std::string overrides = text_attribute_or(file, "overrides", "");
  for (std::size_t start = 0; !overrides.empty() && start <= overrides.size();) {
    const std::size_t end = std::min(overrides.find('\n', start), overrides.size());
    study.overrides.push_back(overrides.substr(start, end - start));
    start = end + 1;
  }
  const std::string hash = text_attribute_or(file, "study_hash", "0");
  study.content_hash = std::strtoull(hash.c_str(), nullptr, 16);
  return study;
}

bool is_hdf5_file(const std::filesystem::path& path) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) return false;  // a pipe would block the open
  std::ifstream in(path, std::ios::binary);
  char signature[8] = {};
  if (!in.read(signature, sizeof signature)) return false;
  return std::string_view(signature, sizeof signature) == std::string_view("\x89HDF\r\n\x1a\n", 8);
}

std::string provenance_text(const H5File& file) {
  std::string text;
  const auto line = [&](const std::string& label, const std::string& value) { text += label + ": " + value + "\n"; };
  const auto text_of = [&](const std::string& name) -> std::string {
    if (!file.has_attribute("/provenance", name)) return "(not recorded)";
    try {
      return file.read_attribute<std::string>("/provenance", name);
    } catch (const std::runtime_error&) {
      const std::vector<double> values = file.read_attribute<std::vector<double>>("/provenance", name);
      char number[32];
      std::snprintf(number, sizeof number, "%.17g", values.empty() ? 0.0 : values.front());
      return number;
    }
  };
  line("file", file.path().string());
  line("code version", text_of("version"));
  const std::string dirty = file.has_attribute("/provenance", "git_dirty")
                                ? (file.read_attribute<bool>("/provenance", "git_dirty") ? " (dirty)" : " (clean)")
                                : "";
  line("git hash", text_of("git_hash") + dirty);
  line("compiler", text_of("compiler"));
  line("compiler flags", text_of("compiler_flags"));
  line("build type", text_of("build_type"));
  line("threads", text_of("threads"));
  line("study", text_of("study_source"));
  line("study title", text_of("study_title"));
  line("study hash", text_of("study_hash"));
  std::string overrides = text_of("overrides");
  for (char& c : overrides) c = c == '\n' ? ' ' : c;
  line("overrides", overrides.empty() ? "(none)" : overrides);
  line("created", text_of("created_utc"));
  line("status", text_of("status"));
  return text;
}

}  // namespace cellspread::io
