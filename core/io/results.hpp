#pragma once
// What every output file carries besides its data: the resolved parameters (one attribute per
// parameter on /parameters/<section>, units on /units/<section>), the derived physics, the
// whole report as JSON (/report attribute "json") and the provenance (/provenance: code
// version, git hash and dirty flag, compiler, build type, threads, study source and hash).

#include "io/hdf5.hpp"
#include "params/derived.hpp"
#include "params/study.hpp"

namespace cellspread::io {

void write_study_metadata(H5File& file, const Study& study, const DerivedPhysics& derived);

}  // namespace cellspread::io
