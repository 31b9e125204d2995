#pragma once
// The results of a time-dependent run, written as the run goes: DIR/results.h5 holds the
// metadata (io/results.hpp), the reference meshes, the time series under /series (appended
// and flushed at every output, so a killed run leaves a readable file), and snapshots under
// /snapshots/NNNNNN/<body>/{coordinates,velocity}; DIR/results.xdmf indexes the snapshots
// written so far and is replaced atomically each time. /provenance/status says "running",
// "complete" or "failed: <message>".

#include "io/checkpoint.hpp"
#include "io/hdf5.hpp"
#include "io/xdmf.hpp"
#include "observe/contact_line.hpp"
#include "params/derived.hpp"
#include "params/study.hpp"
#include "solver/explicit_integrator.hpp"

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
struct SnapshotField {
  int body = 0;            ///< index in SystemState::bodies
  std::string name;        ///< dataset name, e.g. "director"
  bool on_nodes = true;
  int components = 1;      ///< values per row
  std::string unit;        ///< written as the dataset's "units" attribute
};

template <int dim>
class RunOutput {
 public:
  RunOutput(const std::filesystem::path& folder, const Study& study, const DerivedPhysics& derived,
            const SystemState<dim>& state, const std::vector<std::string>& term_names,
            std::vector<SnapshotField> snapshot_fields = {});
  /// Reopens the results of an interrupted run at a checkpoint: every series is truncated to
  /// the checkpoint's rows, later snapshots are removed, the status is "running" again, and
  /// writing continues as in the uninterrupted run. `state` gives the bodies' names and sizes.
  /// `snapshot_fields` must be those the interrupted run was started with.
  RunOutput(const std::filesystem::path& folder, const SystemState<dim>& state, const OutputCounters& resume_from,
            std::vector<SnapshotField> snapshot_fields = {});

  /// One row of every series: time, step, dt, energies, the binding limit.
  void append_series(const SystemState<dim>& state, const EnergyLedger& energies, const StepLimit& binding);
  /// One row of the cell's measures (/series/contact_radius_m, spreading_area_m2,
  /// contact_face_area_m2, contact_angle_deg, cell_extent_m (N x dim), min_scaled_jacobian).
  void append_measures(const ContactLineMeasures<dim>& measures, double min_scaled_jacobian);
  /// Coordinates and velocities of every body now, and the snapshot fields (field_values[i]
  /// row-major for snapshot_fields[i]; one entry per field, or none when there are no
  /// fields); rewrites the XDMF index. Throws std::invalid_argument for values that do not
  /// match the fields' layout.
  void write_snapshot(const SystemState<dim>& state, std::span<const std::vector<double>> field_values = {});
  /// The moving-contact-line nodes of the cell into the latest snapshot (/snapshots/N/cell/mcl_nodes).
  void write_contact_line(const ContactLineMeasures<dim>& measures);
  /// Writes every buffered row and object to disk (H5Fflush): a killed run leaves the file
  /// readable up to here.
  void flush() { file_.flush(); }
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

  /// Marks the file complete (or failed, with the message), flushes and closes it.
  void finish(const std::string& status);

  int snapshot_count() const { return static_cast<int>(snapshots_.size()); }
  const std::filesystem::path& results_path() const { return results_path_; }

 private:
  void write_index() const;

  std::filesystem::path folder_;
  std::filesystem::path results_path_;
  H5File file_;
  std::vector<SeriesAppender> scalar_series_;
  std::unique_ptr<SeriesAppender> stored_by_term_;
  std::unique_ptr<IntSeriesAppender> binding_mechanism_;  // index into binding_names_
  std::vector<std::string> binding_names_;
  std::vector<SeriesAppender> measure_series_;
  std::unique_ptr<SeriesAppender> extent_;
  std::vector<XdmfSnapshot> snapshots_;
  std::vector<SnapshotField> snapshot_fields_;
};

}  // namespace cellspread::io
