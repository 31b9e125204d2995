#pragma once
// What every output file carries besides its data: the resolved parameters (one attribute per
// parameter on /parameters/<section>, units on /units/<section>, where each value came from on
// /origins/<section>), the derived physics, the
// whole report as JSON (/report attribute "json") and the provenance (/provenance: code
// version, git hash and dirty flag, compiler, build type, threads, study source and hash).

#include "io/hdf5.hpp"
#include "params/study.hpp"

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace cellspread::io {

/// What a study implies, as an output file records it: the /derived attributes in the order they
/// are written, and the whole report as JSON text (/report "json"). The scene makes it from its
/// derived physics (scene/report.hpp: derived_record).
struct DerivedRecord {
  std::vector<std::pair<std::string, std::variant<double, std::int64_t, std::string>>> attributes;
  std::string report_json;
};

void write_study_metadata(H5File& file, const Study& study, const DerivedRecord& derived);

/// The study a file written by write_study_metadata stores: every parameter from /parameters
/// (a key the file lacks keeps its default, origin "default (not in FILE)") with its origin
/// from /origins (the file where none is stored), source, title, overrides and hash from
/// /provenance. Throws std::runtime_error
/// for a file without /parameters.
Study read_study_metadata(const H5File& file);

/// Whether `path` is a readable file that starts with the HDF5 signature.
bool is_hdf5_file(const std::filesystem::path& path);

/// What produced a file, one "key: value" line each: code version, git hash and dirty flag,
/// compiler, flags and build type, threads, study source, title, hash and overrides, creation
/// time, status.
std::string provenance_text(const H5File& file);

}  // namespace cellspread::io
