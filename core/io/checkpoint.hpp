#pragma once
// Checkpoints of a time-dependent run: DIR/checkpoint.h5 holds everything `cellspread run
// --resume DIR` needs to continue bit for bit:
//   /parameters, /units, /derived, /report, /provenance   as in results.h5 (io/results.hpp):
//                                       the resolved study a resume runs, and what produced it
//   /checkpoint                         attributes dim, step, time, dt, next_snapshot,
//                                       series_rows, measure_rows, wall_seconds (the run's
//                                       wall time so far, so that a resumed run's total adds
//                                       up; 0 when read from a checkpoint written before it)
//   /checkpoint/bodies/<name>/{x,v,mass}  positions x^n, half-step velocities v^(n+1/2)
//                                       (N x dim), lumped masses (an ALE rezone changes them);
//                                       attribute "names" on /checkpoint/bodies gives the order
//   /checkpoint/integrator              the ledger, the limits, the private counters
//                                       (solver/leapfrog_integrator.hpp, IntegratorState)
//   /checkpoint/terms/<i>/<array>       every term's internal_state() (attribute "term": its
//                                       name, "arrays": the array names in order)
//   /checkpoint/output                  snapshot_times (the snapshots written so far) and the
//                                       binding-mechanism names the series index
//   /checkpoint attributes format_version (kCheckpointFormatVersion) and digest: FNV-1a 64
//                                       over every value above and the resolved parameters,
//                                       as 16 hex digits; read_checkpoint recomputes it, so
//                                       one flipped bit in the state or the study is refused
// The reference meshes are not stored: the rezone moves x and remaps the fluid's reference
// volumes (a term's state) but leaves BodyState::reference as built, so the resumed scene is
// built from the parameters. The file is written to a temporary sibling, closed, fsynced and
// renamed over the previous checkpoint (io/atomic_file.hpp): a reader never sees a partial one.

#include "io/hdf5.hpp"
#include "io/results.hpp"
#include "params/study.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace cellspread::io {

/// One body's moving state, flattened (dim doubles per node).
struct CheckpointBody {
  std::string name;
  std::vector<double> x;     ///< m
  std::vector<double> v;     ///< m/s, at the half step
  std::vector<double> mass;  ///< kg (kg/m in 2D)
};

/// One force term's internal_state().
struct CheckpointTerm {
  std::string name;
  TermStateArrays arrays;
};

/// Where the results file and the time loop's output schedule stood.
struct OutputCounters {
  std::uint64_t series_rows = 0;   ///< rows of every /series dataset written by append_series
  std::uint64_t measure_rows = 0;  ///< rows of the cell-measure series (append_measures)
  std::vector<double> snapshot_times;      ///< s, one per snapshot written, in order
  std::vector<std::string> binding_names;  ///< /series/dt_binding_mechanism indexes these
};

/// The layout version write_checkpoint writes; 1 = written before the digest existed, 2 = before
/// time.scheme replaced the time switches (the digest covers every parameter by name), 3 = before
/// the 3D bodies' nodes were numbered along x (scene/initial_geometry.cpp): its node arrays would
/// land on other nodes, so it is refused.
inline constexpr int kCheckpointFormatVersion = 4;

struct Checkpoint {
  int format_version = kCheckpointFormatVersion;  ///< as read: 1 for a checkpoint without a digest
  int dim = 0;
  long long step = 0;
  double time = 0.0;  ///< s
  double dt = 0.0;    ///< the step to take next, s
  long long next_snapshot = 0;  ///< index of the next snapshot instant of the loop
  double wall_seconds = 0.0;    ///< wall time of the run up to this checkpoint, all segments
  std::vector<CheckpointBody> bodies;
  IntegratorState integrator;
  std::vector<CheckpointTerm> terms;
  OutputCounters output;
};

/// The checkpoint's file name inside a run folder.
inline constexpr const char* kCheckpointFileName = "checkpoint.h5";

/// Writes `checkpoint` with the study's metadata to `path` atomically. Throws std::runtime_error.
void write_checkpoint(const std::filesystem::path& path, const Checkpoint& checkpoint, const Study& study,
                      const DerivedRecord& derived);

/// Reads the /checkpoint part of a checkpoint file and verifies its digest against what was
/// read and the file's /parameters. Throws std::runtime_error naming the file and the object for
/// a file that is not a checkpoint, is damaged or whose digest does not match. A checkpoint of
/// format 1 (no digest) is read unverified, with format_version = 1.
Checkpoint read_checkpoint(const H5File& file);

/// The digest write_checkpoint stores: FNV-1a 64 over every value of `checkpoint` and the
/// resolved parameters.
std::uint64_t checkpoint_digest(const Checkpoint& checkpoint, const Parameters& parameters);

}  // namespace cellspread::io
