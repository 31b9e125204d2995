#include "io/run_output.hpp"

#include "io/atomic_file.hpp"
#include "io/results.hpp"
#include "util/errors.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace cellspread::io {

namespace {

// The scalar series, in the order append_series writes them.
const std::vector<std::pair<std::string, std::string>>& scalar_series_names() {
  static const std::vector<std::pair<std::string, std::string>> names = {
      {"time", "s"},
      {"step", "-"},
      {"dt_s", "s"},
      {"energy_kinetic_J", "J"},
      {"energy_stored_J", "J"},
      {"energy_dissipated_J", "J"},
      {"energy_external_work_J", "J"},
      {"energy_residual_J", "J"},
      {"dt_critical_s", "s"},
  };
  return names;
}

std::string snapshot_group(int index) {
  char name[32];
  std::snprintf(name, sizeof name, "/snapshots/%06d", index);
  return name;
}

/// The run's own working file beside results.h5 (removed when it is published or abandoned;
/// one left by a killed process is removed by the next owner of the folder).
std::filesystem::path working_file(const std::filesystem::path& folder) {
  return folder / (".results.h5.work." + std::to_string(::getpid()));
}

/// Copies `from` to a temporary sibling of `to`, syncs it and renames it over `to`.
void publish_copy(const std::filesystem::path& from, const std::filesystem::path& to) {
  AtomicOutput output(to);
  std::error_code error;
  std::filesystem::copy_file(from, output.temporary(), std::filesystem::copy_options::overwrite_existing, error);
  if (error) throw std::runtime_error("cannot copy " + from.string() + " to " + output.temporary().string() + ": " + error.message());
  output.commit();
}

template <int dim>
std::span<const double> flat(const std::vector<Vec<dim>>& vectors) {
  return {vectors.empty() ? nullptr : vectors.front().data(), vectors.size() * dim};
}

/// The suffix of a revolved run's 3D copy of an (r, z) dataset: coordinates -> coordinates_xyz.
constexpr const char* kSpaceSuffix = "_xyz";

/// Whether a snapshot field of a revolved run is an (r, z) vector stored again as (r, 0, z): every
/// two-component field (the director; the dipole fields have one, the azimuthal m_theta).
bool meridional_vector(const SnapshotField& field) { return field.components == 2; }

/// The XDMF entry of snapshot `index` at `time`: the bodies' names and sizes come from `state`
/// (they do not change during a run). `revolved`: the 3D copies of a revolved run's datasets.
template <int dim>
XdmfSnapshot xdmf_entry(int index, double time, const SystemState<dim>& state,
                        const std::vector<SnapshotField>& fields, bool revolved) {
  const std::string group = snapshot_group(index);
  const std::string space = revolved ? kSpaceSuffix : "";
  const int vector_components = revolved ? 3 : dim;
  XdmfSnapshot snapshot;
  snapshot.time = time;
  for (const BodyState<dim>& body : state.bodies) {
    const std::string body_group = group + "/" + body.name;
    XdmfBody entry;
    entry.name = body.name;
    entry.dim = dim;
    entry.space_dim = revolved ? 3 : 0;
    entry.node_count = static_cast<long>(body.x.size());
    entry.element_count = static_cast<long>(body.reference.elements.size());
    entry.coordinates_dataset = body_group + "/coordinates" + space;
    entry.topology_dataset = "/mesh/" + body.name + "/topology";
    entry.fields.push_back({"velocity", true, vector_components, body_group + "/velocity" + space});
    for (const SnapshotField& field : fields) {
      if (state.bodies[field.body].name != body.name) continue;
      const bool in_3d = revolved && meridional_vector(field);
      entry.fields.push_back({field.name, field.on_nodes, in_3d ? 3 : field.components,
                              body_group + "/" + field.name + (in_3d ? space : "")});
    }
    snapshot.bodies.push_back(entry);
  }
  return snapshot;
}

}  // namespace

/// Rows (r, z) as rows (r, 0, z): the meridian is the plane y = 0 of the revolved body, which
/// ParaView's Rotational Extrusion turns about the z axis.
std::vector<double> in_space(std::span<const double> rz) {
  std::vector<double> xyz;
  xyz.reserve(rz.size() / 2 * 3);
  for (std::size_t i = 0; i + 1 < rz.size(); i += 2) xyz.insert(xyz.end(), {rz[i], 0.0, rz[i + 1]});
  return xyz;
}

/// Writes `path` + "_xyz", the (r, 0, z) rows of the (r, z) rows `rz`, with `unit`.
void write_in_space(H5File& file, const std::string& path, std::span<const double> rz, std::string_view unit) {
  const std::vector<double> xyz = in_space(rz);
  const std::string target = path + kSpaceSuffix;
  file.write_dataset(target, std::span<const double>(xyz), {xyz.size() / 3, 3});
  file.write_attribute(target, "units", unit);
}


template <int dim>
RunOutput<dim>::RunOutput(const std::filesystem::path& folder, const Study& study,
                          const DerivedRecord& derived, const SystemState<dim>& state,
                          const std::vector<std::string>& term_names, std::vector<SnapshotField> snapshot_fields)
    : folder_(folder),
      results_path_(folder / "results.h5"),
      working_path_(working_file(folder)),
      snapshot_fields_(std::move(snapshot_fields)),
      revolved_(dim == 2 && study.parameters.mesh.axisymmetric()) {
  guarded("create", [&] { file_ = H5File::create(working_path_); });
  guarded("write", [&] {
  write_study_metadata(file_, study, derived);
  file_.write_attribute("/provenance", "status", "running");
  for (const BodyState<dim>& body : state.bodies) {
    write_mesh(file_, "/mesh/" + body.name, body.reference);
    file_.write_dataset("/mesh/" + body.name + "/lumped_mass", std::span<const double>(body.mass),
                        {body.mass.size()});
  }
  file_.create_group("/series");
  for (const auto& [name, unit] : scalar_series_names()) {
    scalar_series_.emplace_back(file_, "/series/" + name);
    file_.write_attribute("/series/" + name, "units", std::string_view(unit));
  }
  stored_by_term_ = std::make_unique<SeriesAppender>(file_, "/series/energy_stored_by_term_J",
                                                     std::max<std::uint64_t>(1, term_names.size()));
  std::string names;
  for (const std::string& term : term_names) names += (names.empty() ? "" : ",") + term;
  file_.write_attribute("/series/energy_stored_by_term_J", "columns", std::string_view(names));
  file_.write_attribute("/series/energy_stored_by_term_J", "units", "J");
  binding_mechanism_ = std::make_unique<IntSeriesAppender>(file_, "/series/dt_binding_mechanism");
  for (const CellMeasure<dim>& measure : cell_measures<dim>()) {
    const std::string dataset = "/series/" + std::string(measure.name);
    measure_series_.emplace_back(file_, dataset);
    file_.write_attribute(dataset, "units", measure.unit);
  }
  extent_ = std::make_unique<SeriesAppender>(file_, "/series/cell_extent_m", dim);
  file_.write_attribute("/series/cell_extent_m", "units", "m");
  centroid_ = std::make_unique<SeriesAppender>(file_, "/series/cell_centroid_m", dim);
  file_.write_attribute("/series/cell_centroid_m", "units", "m");
  });
}

template <int dim>
template <class Action>
void RunOutput<dim>::guarded(const char* what, Action&& action) {
  try {
    action();
  } catch (const OutputFailure&) {
    throw;
  } catch (const std::runtime_error& error) {
    throw OutputFailure(std::string("cannot ") + what + " " + results_path_.string() + ": " + error.what());
  }
}

template <int dim>
void RunOutput<dim>::publish() {
  if (publish_only_when_finished_) return;
  guarded("publish", [&] {
    file_.flush();
    publish_copy(working_path_, results_path_);
    write_index();
  });
  published_ = true;
  last_publish_ = std::chrono::steady_clock::now();
}

template <int dim>
void RunOutput<dim>::publish_if_due(double interval_s) {
  if (std::chrono::duration<double>(std::chrono::steady_clock::now() - last_publish_).count() >= interval_s) publish();
}

template <int dim>
RunOutput<dim>::~RunOutput() {
  // Unfinished (an exception on the way out): the working file is no result of its own; the
  // published results.h5 and the checkpoint are what the run leaves.
  discard_working_file();
}

template <int dim>
void RunOutput<dim>::close_series() noexcept {
  scalar_series_.clear();
  stored_by_term_.reset();
  binding_mechanism_.reset();
  measure_series_.clear();
  extent_.reset();
  centroid_.reset();
}

template <int dim>
void RunOutput<dim>::discard_working_file() noexcept {
  close_series();
  try {
    file_.close();
  } catch (const std::exception&) {
    // A file that cannot be closed (its last writes failed) is removed all the same.
  }
  std::error_code ignored;
  if (!working_path_.empty()) std::filesystem::remove(working_path_, ignored);
  working_path_.clear();
}

template <int dim>
void RunOutput<dim>::append_series(const SystemState<dim>& state, const EnergyLedger& energies,
                                   const StepLimit& binding) {
  guarded("write", [&] {
    const double row[] = {state.time,          static_cast<double>(state.step), state.dt,
                          energies.kinetic,    energies.stored,                 energies.dissipated,
                          energies.external_work, energies.residual,            binding.dt};
    for (std::size_t i = 0; i < scalar_series_.size(); ++i) scalar_series_[i].append(row[i]);
    const auto known = std::find(binding_names_.begin(), binding_names_.end(), binding.mechanism);
    if (known == binding_names_.end()) binding_names_.push_back(binding.mechanism);
    binding_mechanism_->append(
        static_cast<std::int64_t>(std::find(binding_names_.begin(), binding_names_.end(), binding.mechanism) -
                                  binding_names_.begin()));
    std::vector<double> by_term = energies.stored_by_term;
    by_term.resize(stored_by_term_->row_width(), 0.0);
    stored_by_term_->append(std::span<const double>(by_term));
  });
}

template <int dim>
void RunOutput<dim>::append_measures(const CellObservation<dim>& observation) {
  guarded("write", [&] {
    const auto measures = cell_measures<dim>();
    for (std::size_t i = 0; i < measure_series_.size(); ++i) measure_series_[i].append(measures[i].compute(observation));
    extent_->append(std::span<const double>(observation.contact.extent_m.data(), dim));
    // The cell's centre of mass (the lumped masses' mean position): how far a crawling cell went.
    const BodyState<dim>& cell = observation.state.bodies[0];
    Vec<dim> moment = Vec<dim>::Zero();
    double mass = 0.0;
    for (std::size_t i = 0; i < cell.x.size(); ++i) {
      moment += cell.mass[i] * cell.x[i];
      mass += cell.mass[i];
    }
    const Vec<dim> centroid = mass > 0.0 ? Vec<dim>(moment / mass) : Vec<dim>::Zero();
    centroid_->append(std::span<const double>(centroid.data(), dim));
  });
}

template <int dim>
void RunOutput<dim>::write_snapshot(const SystemState<dim>& state, std::span<const std::vector<double>> field_values) {
  if (field_values.size() != snapshot_fields_.size()) {
    throw std::invalid_argument("snapshot: " + std::to_string(field_values.size()) + " field arrays for " +
                                std::to_string(snapshot_fields_.size()) + " fields");
  }
  for (std::size_t i = 0; i < snapshot_fields_.size(); ++i) {
    const SnapshotField& field = snapshot_fields_[i];
    const BodyState<dim>& body = state.bodies.at(field.body);
    const std::size_t rows = field.on_nodes ? body.x.size() : body.reference.elements.size();
    if (field_values[i].size() != rows * static_cast<std::size_t>(field.components)) {
      throw std::invalid_argument("snapshot field " + field.name + ": " + std::to_string(field_values[i].size()) +
                                  " values, expected " + std::to_string(rows * field.components));
    }
  }
  const int index = static_cast<int>(snapshots_.size());
  const std::string group = snapshot_group(index);
  guarded("write", [&] {
    file_.create_group(group);
    file_.write_attribute(group, "time", state.time);
    file_.write_attribute(group, "step", static_cast<std::int64_t>(state.step));
    for (const BodyState<dim>& body : state.bodies) {
      const std::string body_group = group + "/" + body.name;
      const std::uint64_t nodes = body.x.size();
      file_.write_dataset(body_group + "/coordinates", flat(body.x), {nodes, static_cast<std::uint64_t>(dim)});
      file_.write_dataset(body_group + "/velocity", flat(body.v), {nodes, static_cast<std::uint64_t>(dim)});
      if (revolved_) {
        write_in_space(file_, body_group + "/coordinates", flat(body.x), "m");
        write_in_space(file_, body_group + "/velocity", flat(body.v), "m/s");
      }
    }
    for (std::size_t i = 0; i < snapshot_fields_.size(); ++i) {
      const SnapshotField& field = snapshot_fields_[i];
      const BodyState<dim>& body = state.bodies[field.body];
      const std::string dataset = group + "/" + body.name + "/" + field.name;
      const std::uint64_t rows = field.on_nodes ? body.x.size() : body.reference.elements.size();
      if (field.components == 1) {
        file_.write_dataset(dataset, std::span<const double>(field_values[i]), {rows});
      } else {
        file_.write_dataset(dataset, std::span<const double>(field_values[i]),
                            {rows, static_cast<std::uint64_t>(field.components)});
      }
      file_.write_attribute(dataset, "units", std::string_view(field.unit));
      if (revolved_ && meridional_vector(field)) {
        write_in_space(file_, dataset, std::span<const double>(field_values[i]), field.unit);
      }
    }
  });
  snapshots_.push_back(xdmf_entry(index, state.time, state, snapshot_fields_, revolved_));
}

template <int dim>
void RunOutput<dim>::write_index() const {
  write_xdmf(folder_ / "results.xdmf", results_path_.filename().string(), snapshots_);
}

template <int dim>
void RunOutput<dim>::open_series() {
  for (const auto& [name, unit] : scalar_series_names()) scalar_series_.emplace_back(file_, "/series/" + name);
  const Dims by_term = file_.dataset_dims("/series/energy_stored_by_term_J");
  stored_by_term_ = std::make_unique<SeriesAppender>(file_, "/series/energy_stored_by_term_J",
                                                     by_term.size() == 2 ? by_term[1] : 1);
  binding_mechanism_ = std::make_unique<IntSeriesAppender>(file_, "/series/dt_binding_mechanism");
  for (const CellMeasure<dim>& measure : cell_measures<dim>()) {
    measure_series_.emplace_back(file_, "/series/" + std::string(measure.name));
  }
  extent_ = std::make_unique<SeriesAppender>(file_, "/series/cell_extent_m", dim);
  centroid_ = std::make_unique<SeriesAppender>(file_, "/series/cell_centroid_m", dim);
}

template <int dim>
RunOutput<dim>::RunOutput(const std::filesystem::path& folder, const SystemState<dim>& state,
                          const OutputCounters& resume_from, std::vector<SnapshotField> snapshot_fields)
    : folder_(folder),
      results_path_(folder / "results.h5"),
      working_path_(working_file(folder)),
      published_(true),
      snapshot_fields_(std::move(snapshot_fields)) {
  {
    std::error_code error;
    std::filesystem::copy_file(results_path_, working_path_, std::filesystem::copy_options::overwrite_existing, error);
    if (error) {
      throw OutputFailure("cannot copy " + results_path_.string() + " to continue it (" + error.message() + ")");
    }
  }
  file_ = H5File::open_read_write(working_path_);
  open_series();
  // Rows written after the checkpoint (results published later than it) are dropped: the
  // resumed run writes them again, bitwise the same.
  const auto short_of = [&](std::uint64_t rows, std::uint64_t wanted, const std::string& what) {
    if (rows < wanted) {
      throw std::runtime_error(what + " holds " + std::to_string(rows) + " rows, the checkpoint counts " +
                               std::to_string(wanted));
    }
  };
  for (const SeriesAppender& series : scalar_series_) short_of(series.rows(), resume_from.series_rows, series.dataset_path());
  short_of(stored_by_term_->rows(), resume_from.series_rows, stored_by_term_->dataset_path());
  short_of(binding_mechanism_->rows(), resume_from.series_rows, binding_mechanism_->dataset_path());
  for (const SeriesAppender& series : measure_series_) short_of(series.rows(), resume_from.measure_rows, series.dataset_path());
  short_of(extent_->rows(), resume_from.measure_rows, extent_->dataset_path());
  short_of(centroid_->rows(), resume_from.measure_rows, centroid_->dataset_path());
  const std::size_t kept = resume_from.snapshot_times.size();
  std::size_t present = 0;
  if (file_.kind("/snapshots") == ObjectKind::group) {
    for (const std::string& name : file_.children("/snapshots")) {
      char* end = nullptr;
      const unsigned long index = std::strtoul(name.c_str(), &end, 10);
      if (name.empty() || *end != '\0') throw std::runtime_error("/snapshots/" + name + ": not a snapshot");
      if (index < kept) ++present;
    }
  }
  if (present != kept) {
    throw std::runtime_error("/snapshots holds " + std::to_string(present) + " of the checkpoint's " +
                             std::to_string(kept) + " snapshots");
  }

  for (std::size_t i = 0; i < kept; ++i) {
    for (const SnapshotField& field : snapshot_fields_) {
      const std::string dataset = snapshot_group(static_cast<int>(i)) + "/" + state.bodies.at(field.body).name + "/" + field.name;
      if (file_.kind(dataset) != ObjectKind::dataset) {
        throw std::runtime_error(dataset + " is missing: these results were begun without the snapshot field " +
                                 field.name + ", which this run writes");
      }
    }
  }

  file_.write_attribute("/provenance", "status", "running");
  for (SeriesAppender& series : scalar_series_) series.truncate(resume_from.series_rows);
  stored_by_term_->truncate(resume_from.series_rows);
  binding_mechanism_->truncate(resume_from.series_rows);
  for (SeriesAppender& series : measure_series_) series.truncate(resume_from.measure_rows);
  extent_->truncate(resume_from.measure_rows);
  centroid_->truncate(resume_from.measure_rows);
  binding_names_ = resume_from.binding_names;
  if (file_.kind("/snapshots") == ObjectKind::group) {
    for (const std::string& name : file_.children("/snapshots")) {
      if (std::stoul(name) >= kept) file_.remove("/snapshots/" + name);
    }
  }
  revolved_ = dim == 2 && read_study_metadata(file_).parameters.mesh.axisymmetric();
  for (std::size_t i = 0; i < kept; ++i) {
    if (revolved_) add_missing_space_copies(static_cast<int>(i), state);
    snapshots_.push_back(xdmf_entry(static_cast<int>(i), resume_from.snapshot_times[i], state, snapshot_fields_, revolved_));
  }
}

template <int dim>
void RunOutput<dim>::add_missing_space_copies(int index, const SystemState<dim>& state) {
  // Results begun by a version that stored the (r, z) rows alone: the index of the continued
  // run points every snapshot at its 3D copy, so the kept ones get theirs from their own rows.
  const std::string group = snapshot_group(index);
  const auto add = [&](const std::string& path, std::string_view unit) {
    if (file_.kind(path + kSpaceSuffix) != ObjectKind::missing || file_.kind(path) != ObjectKind::dataset) return;
    write_in_space(file_, path, std::span<const double>(file_.read_dataset<double>(path).data), unit);
  };
  for (const BodyState<dim>& body : state.bodies) {
    add(group + "/" + body.name + "/coordinates", "m");
    add(group + "/" + body.name + "/velocity", "m/s");
  }
  for (const SnapshotField& field : snapshot_fields_) {
    if (meridional_vector(field)) add(group + "/" + state.bodies.at(field.body).name + "/" + field.name, field.unit);
  }
}

template <int dim>
OutputCounters RunOutput<dim>::counters() const {
  OutputCounters counters;
  counters.series_rows = scalar_series_.front().rows();
  counters.measure_rows = measure_series_.front().rows();
  for (const XdmfSnapshot& snapshot : snapshots_) counters.snapshot_times.push_back(snapshot.time);
  counters.binding_names = binding_names_;
  return counters;
}

template <int dim>
void RunOutput<dim>::write_contact_line(const ContactLineMeasures<dim>& measures) {
  if (snapshots_.empty()) return;
  const std::string group = snapshot_group(static_cast<int>(snapshots_.size()) - 1) + "/cell";
  std::vector<std::int64_t> nodes(measures.mcl_nodes.begin(), measures.mcl_nodes.end());
  guarded("write", [&] { file_.write_dataset(group + "/mcl_nodes", std::span<const std::int64_t>(nodes), {nodes.size()}); });
}

template <int dim>
void RunOutput<dim>::write_traction_summary(const SurfaceTraction<dim>& view) {
  if (snapshots_.empty()) return;
  const std::string group = snapshot_group(static_cast<int>(snapshots_.size()) - 1) + "/substrate";
  const double energy = view.strain_energy;
  guarded("write", [&] {
    file_.write_dataset(group + "/traction_energy_J", std::span<const double>(&energy, 1), {1});
    file_.write_attribute(group + "/traction_energy_J", "units", revolved_ || dim == 3 ? "J" : "J/m");
    file_.write_dataset(group + "/net_traction_N", std::span<const double>(view.net_force.data(), dim),
                        {static_cast<std::uint64_t>(dim)});
    file_.write_attribute(group + "/net_traction_N", "units", revolved_ || dim == 3 ? "N" : "N/m");
  });
}

template <int dim>
void RunOutput<dim>::write_run_cost(double wall_seconds, long long steps, double peak_rss_mib,
                                    std::optional<double> implicit_iterations_per_kick,
                                    const std::vector<std::pair<std::string, double>>& per_kick_by_body) {
  guarded("write", [&] {
    file_.write_attribute("/provenance", "wall_seconds", wall_seconds);
    file_.write_attribute("/provenance", "steps", static_cast<std::int64_t>(steps));
    file_.write_attribute("/provenance", "peak_rss_MiB", peak_rss_mib);
    if (implicit_iterations_per_kick) {
      file_.write_attribute("/provenance", "implicit_iterations_per_kick", *implicit_iterations_per_kick);
    }
    for (const auto& [body, per_kick] : per_kick_by_body) {
      file_.write_attribute("/provenance", "implicit_iterations_per_kick_" + body, per_kick);
    }
  });
}

template <int dim>
void RunOutput<dim>::finish(const std::string& status, const std::filesystem::path& elsewhere) {
  guarded("finish", [&] {
    file_.write_attribute("/provenance", "status", std::string_view(status));
    file_.write_attribute("/provenance", "snapshots", static_cast<std::int64_t>(snapshots_.size()));
    std::string names;
    for (const std::string& name : binding_names_) names += (names.empty() ? "" : ",") + name;
    // Which term set the critical step at each row: /series/dt_binding_mechanism indexes this list.
    file_.write_attribute("/series/dt_binding_mechanism", "mechanisms", std::string_view(names));
    close_series();
    file_.close();
    detail::fsync_path(working_path_, false);
    atomic_rename(working_path_, elsewhere.empty() ? results_path_ : elsewhere);
    working_path_.clear();
    if (elsewhere.empty()) write_index();
  });
  published_ = true;
}

template <int dim>
void RunOutput<dim>::append_code_version(const std::string& version) {
  guarded("write", [&] {
    std::string versions;
    if (file_.has_attribute("/provenance", "code_versions")) {
      versions = file_.read_attribute<std::string>("/provenance", "code_versions");
    } else {
      versions = file_.read_attribute<std::string>("/provenance", "version") + " (git " +
                 file_.read_attribute<std::string>("/provenance", "git_hash") + ")";
    }
    file_.write_attribute("/provenance", "code_versions", std::string_view(versions + "\n" + version));
  });
}

template <int dim>
bool RunOutput<dim>::abandon(const std::string& why) noexcept {
  discard_working_file();
  if (!published_) return false;
  try {
    AtomicOutput marked(results_path_);
    std::filesystem::copy_file(results_path_, marked.temporary(), std::filesystem::copy_options::overwrite_existing);
    {
      H5File file = H5File::open_read_write(marked.temporary());
      file.write_attribute("/provenance", "status", std::string_view(kOutputFailureStatus + why));
      file.close();
    }
    marked.commit();
    return true;
  } catch (const std::exception&) {
    return false;  // no room even for that: the published file stays as it was ("running")
  }
}

template class RunOutput<2>;
template class RunOutput<3>;

}  // namespace cellspread::io
