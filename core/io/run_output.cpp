#include "io/run_output.hpp"

#include "io/results.hpp"

#include <algorithm>
#include <cstdio>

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

// The cell's measures, in the order append_measures writes them.
const std::vector<std::pair<std::string, std::string>>& measure_series_names() {
  static const std::vector<std::pair<std::string, std::string>> names = {
      {"contact_radius_m", "m"},
      {"spreading_area_m2", "m^2 (m in 2D: the contact width)"},
      {"contact_face_area_m2", "m^2 (m in 2D)"},
      {"contact_angle_deg", "deg (NaN: no contact)"},
      {"min_scaled_jacobian", "-"},
  };
  return names;
}

std::string snapshot_group(int index) {
  char name[32];
  std::snprintf(name, sizeof name, "/snapshots/%06d", index);
  return name;
}

template <int dim>
std::span<const double> flat(const std::vector<Vec<dim>>& vectors) {
  return {vectors.empty() ? nullptr : vectors.front().data(), vectors.size() * dim};
}

}  // namespace

template <int dim>
RunOutput<dim>::RunOutput(const std::filesystem::path& folder, const Study& study,
                          const DerivedPhysics& derived, const SystemState<dim>& state,
                          const std::vector<std::string>& term_names)
    : folder_(folder), results_path_(folder / "results.h5"), file_(H5File::create(results_path_)) {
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
  for (const auto& [name, unit] : measure_series_names()) {
    measure_series_.emplace_back(file_, "/series/" + name);
    file_.write_attribute("/series/" + name, "units", std::string_view(unit));
  }
  extent_ = std::make_unique<SeriesAppender>(file_, "/series/cell_extent_m", dim);
  file_.write_attribute("/series/cell_extent_m", "units", "m");
  file_.flush();
}

template <int dim>
void RunOutput<dim>::append_series(const SystemState<dim>& state, const EnergyLedger& energies,
                                   const StepLimit& binding) {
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
  file_.flush();
}

template <int dim>
void RunOutput<dim>::append_measures(const ContactLineMeasures<dim>& m, double min_scaled_jacobian) {
  const double row[] = {m.contact_radius_m, m.spreading_area_m2, m.contact_face_area_m2, m.contact_angle_deg,
                        min_scaled_jacobian};
  for (std::size_t i = 0; i < measure_series_.size(); ++i) measure_series_[i].append(row[i]);
  extent_->append(std::span<const double>(m.extent_m.data(), dim));
}

template <int dim>
void RunOutput<dim>::write_snapshot(const SystemState<dim>& state) {
  const int index = static_cast<int>(snapshots_.size());
  const std::string group = snapshot_group(index);
  file_.create_group(group);
  file_.write_attribute(group, "time", state.time);
  file_.write_attribute(group, "step", static_cast<std::int64_t>(state.step));
  XdmfSnapshot snapshot;
  snapshot.time = state.time;
  for (const BodyState<dim>& body : state.bodies) {
    const std::string body_group = group + "/" + body.name;
    const std::uint64_t nodes = body.x.size();
    file_.write_dataset(body_group + "/coordinates", flat(body.x), {nodes, static_cast<std::uint64_t>(dim)});
    file_.write_dataset(body_group + "/velocity", flat(body.v), {nodes, static_cast<std::uint64_t>(dim)});
    XdmfBody entry;
    entry.name = body.name;
    entry.dim = dim;
    entry.node_count = static_cast<long>(nodes);
    entry.element_count = static_cast<long>(body.reference.elements.size());
    entry.coordinates_dataset = body_group + "/coordinates";
    entry.topology_dataset = "/mesh/" + body.name + "/topology";
    entry.fields.push_back({"velocity", true, dim, body_group + "/velocity"});
    snapshot.bodies.push_back(entry);
  }
  file_.flush();
  snapshots_.push_back(snapshot);
  write_xdmf(folder_ / "results.xdmf", results_path_.filename().string(), snapshots_);
}

template <int dim>
void RunOutput<dim>::write_contact_line(const ContactLineMeasures<dim>& measures) {
  if (snapshots_.empty()) return;
  const std::string group = snapshot_group(static_cast<int>(snapshots_.size()) - 1) + "/cell";
  std::vector<std::int64_t> nodes(measures.mcl_nodes.begin(), measures.mcl_nodes.end());
  file_.write_dataset(group + "/mcl_nodes", std::span<const std::int64_t>(nodes), {nodes.size()});
}

template <int dim>
void RunOutput<dim>::finish(const std::string& status) {
  file_.write_attribute("/provenance", "status", std::string_view(status));
  file_.write_attribute("/provenance", "snapshots", static_cast<std::int64_t>(snapshots_.size()));
  std::string names;
  for (const std::string& name : binding_names_) names += (names.empty() ? "" : ",") + name;
  // Which term set the critical step at each row: /series/dt_binding_mechanism indexes this list.
  file_.write_attribute("/series/dt_binding_mechanism", "mechanisms", std::string_view(names));
  scalar_series_.clear();
  stored_by_term_.reset();
  binding_mechanism_.reset();
  measure_series_.clear();
  extent_.reset();
  file_.close();
}

template class RunOutput<2>;
template class RunOutput<3>;

}  // namespace cellspread::io
