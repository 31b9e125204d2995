#pragma once
// What every output file carries besides its data: the resolved parameters (one attribute per
// parameter on /parameters/<section>, units on /units/<section>, where each value came from on
// /origins/<section>), the derived physics, the
// whole report as JSON (/report attribute "json") and the provenance (/provenance: code
// version, git hash and dirty flag, compiler, build type, threads, study source and hash).

#include "io/hdf5.hpp"
#include "params/derived.hpp"
#include "params/study.hpp"

#include <filesystem>
#include <string>

namespace cellspread::io {

void write_study_metadata(H5File& file, const Study& study, const DerivedPhysics& derived);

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
