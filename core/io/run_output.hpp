#pragma once
// The results of a time-dependent run. The run writes into a working file of its own,
// DIR/.results.h5.work.<pid>, and publishes it at DIR/results.h5 only as a whole file: a copy
// renamed over the previous one (at the start, at each checkpoint and at most once a minute at a
// snapshot), and the working file itself renamed there when the run ends. So results.h5 is
// always a complete, readable HDF5 file that no process holds open for writing (h5py and
// `cellspread params` read it while the run goes on), and a run killed at any moment leaves the
// last published one. DIR/results.xdmf indexes the published snapshots and is replaced with it.
//
// Layout: the metadata (io/results.hpp), the reference meshes, the time series under /series,
// snapshots under /snapshots/NNNNNN/<body>/{coordinates,velocity,...}. An axisymmetric run
// (mesh.geometry = "axisymmetric", dim 2) stores beside each of them, for ParaView, the same rows
// placed in 3D space: coordinates_xyz, velocity_xyz and <field>_xyz for every two-component
// snapshot field (the director), N x 3 with (r, 0, z) in the columns; its XDMF index points at
// these (Geometry XYZ, 3-component vectors), so Rotational Extrusion about z revolves the
// meridian as it is. The N x 2 datasets stay what every other reader loads. /provenance/status says
// "running", "complete", "interrupted at step N" or "failed: <message>". Every write that fails
// (a full disk, a quota) throws OutputFailure.

#include "io/checkpoint.hpp"
#include "io/hdf5.hpp"
#include "io/xdmf.hpp"
#include "observe/contact_line.hpp"
#include "observe/measures.hpp"
#include "observe/traction.hpp"
#include "io/results.hpp"
#include "params/study.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace cellspread::io {

/// A field stored with every snapshot beside coordinates and velocity, e.g. the director:
/// /snapshots/NNNNNN/<body>/<name>, rows = the body's nodes (on_nodes) or elements, listed in
/// the XDMF index as an Attribute (Center Node or Cell) so ParaView shows it.
/// An axisymmetric run's (r, z) rows placed in 3D space for ParaView (see the file comment):
/// writes `path` + "_xyz", the rows (r, 0, z) of the rows `rz` (N x 2, row-major), with `unit`.
void write_in_space(H5File& file, const std::string& path, std::span<const double> rz, std::string_view unit);

struct SnapshotField {
  int body = 0;            ///< index in SystemState::bodies
  std::string name;        ///< dataset name, e.g. "director"
  bool on_nodes = true;
  int components = 1;      ///< values per row
  std::string unit;        ///< written as the dataset's "units" attribute
};

/// The status prefix of results whose writing failed (abandon): not a failed run, so a sweep
/// that keeps failed runs as measurements resumes these from their checkpoint.
inline constexpr const char* kOutputFailureStatus = "failed: output: ";

template <int dim>
class RunOutput {
 public:
  RunOutput(const std::filesystem::path& folder, const Study& study, const DerivedRecord& derived,
            const SystemState<dim>& state, const std::vector<std::string>& term_names,
            std::vector<SnapshotField> snapshot_fields = {});
  /// Continues the published results of an interrupted run at a checkpoint: a working copy of
  /// DIR/results.h5 whose every series is truncated to the checkpoint's rows, later snapshots
  /// removed, the status "running" again; writing continues as in the uninterrupted run and
  /// DIR/results.h5 is untouched until the next publish. `state` gives the bodies' names and
  /// sizes. `snapshot_fields` must be those the interrupted run was started with. Throws
  /// std::runtime_error when the results do not hold what the checkpoint counts.
  RunOutput(const std::filesystem::path& folder, const SystemState<dim>& state, const OutputCounters& resume_from,
            std::vector<SnapshotField> snapshot_fields = {});

  /// One row of every series: time, step, dt, energies, the binding limit.
  void append_series(const SystemState<dim>& state, const EnergyLedger& energies, const StepLimit& binding);
  /// One row of the cell's measures: every row of the table cell_measures() (observe/measures.hpp)
  /// and /series/cell_extent_m and cell_centroid_m (N x dim; the centroid the cell's centre of mass).
  void append_measures(const CellObservation<dim>& observation);
  /// Coordinates and velocities of every body now, and the snapshot fields (field_values[i]
  /// row-major for snapshot_fields[i]; one entry per field, or none when there are no
  /// fields); rewrites the XDMF index. Throws std::invalid_argument for values that do not
  /// match the fields' layout.
  void write_snapshot(const SystemState<dim>& state, std::span<const std::vector<double>> field_values = {});
  /// The moving-contact-line nodes of the cell into the latest snapshot (/snapshots/N/cell/mcl_nodes).
  void write_contact_line(const ContactLineMeasures<dim>& measures);
  /// The substrate top's traction summary (observe/traction.hpp) into the latest snapshot:
  /// /snapshots/N/substrate/traction_energy_J (U, one value; J/m in plane strain) and
  /// net_traction_N (F, dim values; N/m in plane strain). Its fields (displacement, traction)
  /// are snapshot fields.
  void write_traction_summary(const SurfaceTraction<dim>& view);
  /// Publishes the working file as DIR/results.h5 (a complete copy, renamed into place) with
  /// its XDMF index.
  void publish();
  /// publish() when the last one is at least `interval_s` of wall-clock time ago.
  void publish_if_due(double interval_s);
  /// From now on publish() does nothing: the run appears only when finish() renames it into
  /// place (a run that replaces a complete one, which must never be replaced by a partial one).
  void publish_only_when_finished() { publish_only_when_finished_ = true; }
  /// The rows, snapshots and mechanism names written so far (for a checkpoint).
  OutputCounters counters() const;

  /// What the run cost, as /provenance attributes: wall_seconds (s, every segment of a resumed
  /// run), steps (time steps taken, all segments) and peak_rss_MiB (this process's peak resident
  /// memory, getrusage ru_maxrss: a resumed run's last segment). Written by every way a run ends
  /// (complete, failed, interrupted), before finish().
  /// With implicit kicks also their mean conjugate-gradient iterations
  /// (/provenance implicit_iterations_per_kick; over all segments of a resumed run), and per body
  /// (implicit_iterations_per_kick_<body name>, one per (name, mean) given).
  void write_run_cost(double wall_seconds, long long steps, double peak_rss_mib,
                      std::optional<double> implicit_iterations_per_kick = std::nullopt,
                      const std::vector<std::pair<std::string, double>>& per_kick_by_body = {});

  /// Marks the file complete (or failed or interrupted, with the message), closes it and
  /// renames it to DIR/results.h5 (with its index), or to `elsewhere` when given (no index).
  void finish(const std::string& status, const std::filesystem::path& elsewhere = {});
  /// After an OutputFailure: closes the working file (errors ignored) and, where the disk still
  /// allows a copy, marks the published results.h5 "failed: output: <why>" (through a copy renamed into
  /// place, so the published file is never left half-written). Never throws. Returns whether
  /// the published file says so; false when there was no room even for that, or none was published.
  bool abandon(const std::string& why) noexcept;
  /// Appends `version` to /provenance code_versions (created with the file's own version): a
  /// resume by another code version than the one that started the run.
  void append_code_version(const std::string& version);
  /// Whether this run has published a results.h5 of its own (a resumed run: always).
  bool published() const { return published_; }

  ~RunOutput();
  RunOutput(const RunOutput&) = delete;
  RunOutput& operator=(const RunOutput&) = delete;

  int snapshot_count() const { return static_cast<int>(snapshots_.size()); }
  const std::filesystem::path& results_path() const { return results_path_; }

 private:
  void write_index() const;
  /// A kept snapshot of a resumed revolved run without its 3D copies gets them (see the .cpp).
  void add_missing_space_copies(int index, const SystemState<dim>& state);
  void open_series();
  void close_series() noexcept;
  /// Closes the working file (errors ignored) and removes it.
  void discard_working_file() noexcept;
  template <class Action>
  void guarded(const char* what, Action&& action);

  std::filesystem::path folder_;
  std::filesystem::path results_path_;
  std::filesystem::path working_path_;
  H5File file_;
  bool published_ = false;
  bool publish_only_when_finished_ = false;
  std::chrono::steady_clock::time_point last_publish_ = std::chrono::steady_clock::now();
  std::vector<SeriesAppender> scalar_series_;
  std::unique_ptr<SeriesAppender> stored_by_term_;
  std::unique_ptr<IntSeriesAppender> binding_mechanism_;  // index into binding_names_
  std::vector<std::string> binding_names_;
  std::vector<SeriesAppender> measure_series_;
  std::unique_ptr<SeriesAppender> extent_;
  std::unique_ptr<SeriesAppender> centroid_;
  std::vector<XdmfSnapshot> snapshots_;
  std::vector<SnapshotField> snapshot_fields_;
  /// An axisymmetric run's (r, z) meridian: snapshots also in 3D space (see the file comment).
  bool revolved_ = false;
};

}  // namespace cellspread::io
