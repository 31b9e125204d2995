#include "io/checkpoint.hpp"

#include "io/atomic_file.hpp"
#include "io/results.hpp"
#include "params/schema.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace cellspread::io {

namespace {

/// FNV-1a 64 over typed values; every value is preceded by its size, so no two different
/// sequences of values feed the same bytes. Any one changed byte changes the digest.
class Digest {
 public:
  void bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      hash_ ^= p[i];
      hash_ *= 1099511628211ull;
    }
  }
  void add(double value) { bytes(&value, sizeof value); }
  void add(std::int64_t value) { bytes(&value, sizeof value); }
  void add(const std::string& text) {
    add(static_cast<std::int64_t>(text.size()));
    bytes(text.data(), text.size());
  }
  void add(const std::vector<double>& values) {
    add(static_cast<std::int64_t>(values.size()));
    bytes(values.data(), values.size() * sizeof(double));
  }
  void add(const StepLimit& limit) {
    add(limit.mechanism);
    add(limit.dt);
    add(static_cast<std::int64_t>(limit.body));
    add(static_cast<std::int64_t>(limit.element));
  }
  std::uint64_t value() const { return hash_; }

 private:
  std::uint64_t hash_ = 14695981039346656037ull;
};

// Names are joined with newlines: mechanism and term names contain no newline (nor commas,
// but a newline keeps any future name safe).
std::string join_lines(const std::vector<std::string>& names) {
  std::string text;
  for (std::size_t i = 0; i < names.size(); ++i) text += (i ? "\n" : "") + names[i];
  return text;
}

std::vector<std::string> split_lines(const std::string& text, std::size_t count) {
  std::vector<std::string> names;
  if (count == 0) return names;
  std::size_t start = 0;
  for (std::size_t end = text.find('\n'); end != std::string::npos; end = text.find('\n', start)) {
    names.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  names.push_back(text.substr(start));
  return names;
}

// A list of names as one attribute plus its length (so that a list of one empty name survives).
void write_names(H5File& file, const std::string& object, const std::string& attribute,
                 const std::vector<std::string>& names) {
  file.write_attribute(object, attribute, std::string_view(join_lines(names)));
  file.write_attribute(object, attribute + "_count", static_cast<std::int64_t>(names.size()));
}

std::vector<std::string> read_names(const H5File& file, const std::string& object, const std::string& attribute) {
  const auto count = static_cast<std::size_t>(file.read_attribute<std::int64_t>(object, attribute + "_count"));
  std::vector<std::string> names = split_lines(file.read_attribute<std::string>(object, attribute), count);
  if (names.size() != count) {
    throw std::runtime_error(file.path().string() + ": " + object + ": attribute " + attribute + " holds " +
                             std::to_string(names.size()) + " names, expected " + std::to_string(count));
  }
  return names;
}

// An empty array is not written (a zero-length dataset is not portable across HDF5 versions);
// reading treats a listed but missing dataset as empty.
void write_array(H5File& file, const std::string& path, const std::vector<double>& values) {
  if (!values.empty()) file.write_dataset(path, std::span<const double>(values), {values.size()});
}

std::vector<double> read_array(const H5File& file, const std::string& path) {
  if (!file.exists(path)) return {};
  return file.read_dataset<double>(path).data;
}

void write_limit(H5File& file, const std::string& group, const StepLimit& limit) {
  file.create_group(group);
  file.write_attribute(group, "mechanism", std::string_view(limit.mechanism));
  file.write_attribute(group, "dt", limit.dt);
  file.write_attribute(group, "body", static_cast<std::int64_t>(limit.body));
  file.write_attribute(group, "element", static_cast<std::int64_t>(limit.element));
}

StepLimit read_limit(const H5File& file, const std::string& group) {
  StepLimit limit;
  limit.mechanism = file.read_attribute<std::string>(group, "mechanism");
  limit.dt = file.read_attribute<double>(group, "dt");
  limit.body = static_cast<int>(file.read_attribute<std::int64_t>(group, "body"));
  limit.element = static_cast<int>(file.read_attribute<std::int64_t>(group, "element"));
  return limit;
}

void write_integrator(H5File& file, const IntegratorState& state) {
  const std::string group = "/checkpoint/integrator";
  file.create_group(group);
  const EnergyLedger& e = state.ledger;
  file.write_attribute(group, "kinetic", e.kinetic);
  file.write_attribute(group, "stored", e.stored);
  file.write_attribute(group, "dissipated", e.dissipated);
  file.write_attribute(group, "external_work", e.external_work);
  file.write_attribute(group, "initial_total", e.initial_total);
  file.write_attribute(group, "residual", e.residual);
  file.write_attribute(group, "scale", e.scale);
  file.write_attribute(group, "term_count", static_cast<std::int64_t>(e.stored_by_term.size()));
  write_array(file, group + "/stored_by_term", e.stored_by_term);
  file.write_attribute(group, "initial_scale", state.initial_scale);
  file.write_attribute(group, "previous_dissipation_rate", state.previous_dissipation_rate);
  file.write_attribute(group, "steps_since_limits", static_cast<std::int64_t>(state.steps_since_limits));
  file.write_attribute(group, "initial_binding_dt", state.initial_binding_dt);
  file.write_attribute(group, "pending_implicit_dissipation", state.pending_implicit_dissipation);
  file.write_attribute(group, "previous_kick", state.previous_kick);
  file.write_attribute(group, "implicit_kicks", static_cast<std::int64_t>(state.implicit_kicks));
  file.write_attribute(group, "implicit_iterations_total", static_cast<std::int64_t>(state.implicit_iterations_total));
  if (!state.implicit_kicks_by_body.empty()) {
    // Counts below 2^53, so doubles hold them exactly.
    const auto as_doubles = [](const std::vector<long long>& counts) { return std::vector<double>(counts.begin(), counts.end()); };
    write_array(file, group + "/implicit_kicks_by_body", as_doubles(state.implicit_kicks_by_body));
    write_array(file, group + "/implicit_iterations_by_body", as_doubles(state.implicit_iterations_by_body));
  }
  file.write_attribute(group, "previous_velocity_bodies", static_cast<std::int64_t>(state.previous_velocities.size()));
  for (std::size_t b = 0; b < state.previous_velocities.size(); ++b) {
    write_array(file, group + "/previous_velocity/" + std::to_string(b), state.previous_velocities[b]);
  }
  write_limit(file, group + "/binding", state.binding);
  file.write_attribute(group, "limit_count", static_cast<std::int64_t>(state.limits.size()));
  for (std::size_t i = 0; i < state.limits.size(); ++i) {
    write_limit(file, group + "/limits/" + std::to_string(i), state.limits[i]);
  }
}

IntegratorState read_integrator(const H5File& file) {
  const std::string group = "/checkpoint/integrator";
  IntegratorState state;
  EnergyLedger& e = state.ledger;
  e.kinetic = file.read_attribute<double>(group, "kinetic");
  e.stored = file.read_attribute<double>(group, "stored");
  e.dissipated = file.read_attribute<double>(group, "dissipated");
  e.external_work = file.read_attribute<double>(group, "external_work");
  e.initial_total = file.read_attribute<double>(group, "initial_total");
  e.residual = file.read_attribute<double>(group, "residual");
  e.scale = file.read_attribute<double>(group, "scale");
  e.stored_by_term = read_array(file, group + "/stored_by_term");
  const auto term_count = file.read_attribute<std::int64_t>(group, "term_count");
  if (static_cast<std::int64_t>(e.stored_by_term.size()) != term_count) {
    throw std::runtime_error(file.path().string() + ": " + group + "/stored_by_term: expected " +
                             std::to_string(term_count) + " values");
  }
  state.initial_scale = file.read_attribute<double>(group, "initial_scale");
  state.previous_dissipation_rate = file.read_attribute<double>(group, "previous_dissipation_rate");
  state.steps_since_limits = file.read_attribute<std::int64_t>(group, "steps_since_limits");
  state.initial_binding_dt = file.read_attribute<double>(group, "initial_binding_dt");
  // Checkpoints written before implicit viscosity existed had none pending.
  state.pending_implicit_dissipation = file.has_attribute(group, "pending_implicit_dissipation")
                                           ? file.read_attribute<double>(group, "pending_implicit_dissipation")
                                           : 0.0;
  // Checkpoints written before implicit_extrapolation existed have no previous velocities: the
  // resumed run's next kick then starts from v (ImplicitKick::resume).
  if (file.has_attribute(group, "previous_kick")) {
    state.previous_kick = file.read_attribute<double>(group, "previous_kick");
    const auto bodies = file.read_attribute<std::int64_t>(group, "previous_velocity_bodies");
    if (bodies < 0 || bodies > 64) {
      throw std::runtime_error(file.path().string() + ": " + group + ": previous_velocity_bodies = " +
                               std::to_string(bodies) + " is not a body count");
    }
    for (std::int64_t b = 0; b < bodies; ++b) {
      state.previous_velocities.push_back(read_array(file, group + "/previous_velocity/" + std::to_string(b)));
    }
  }
  // Checkpoints written before the kicks were counted: the count starts at the resume.
  if (file.has_attribute(group, "implicit_kicks")) {
    state.implicit_kicks = file.read_attribute<std::int64_t>(group, "implicit_kicks");
    state.implicit_iterations_total = file.read_attribute<std::int64_t>(group, "implicit_iterations_total");
    if (state.implicit_kicks < 0 || state.implicit_iterations_total < 0) {
      throw std::runtime_error(file.path().string() + ": " + group + ": negative implicit kick or iteration count");
    }
  }
  // Checkpoints written before the per-body counts: the resumed run reports only the totals.
  {
    const auto as_counts = [&](const std::string& name) {
      std::vector<long long> counts;
      for (const double value : read_array(file, group + "/" + name)) {
        if (!(value >= 0.0 && value < 9.007199254740992e15 && value == std::floor(value)) || std::signbit(value)) {
          throw std::runtime_error(file.path().string() + ": " + group + "/" + name + ": not a count");
        }
        counts.push_back(static_cast<long long>(value));
      }
      return counts;
    };
    state.implicit_kicks_by_body = as_counts("implicit_kicks_by_body");
    state.implicit_iterations_by_body = as_counts("implicit_iterations_by_body");
    if (state.implicit_kicks_by_body.size() != state.implicit_iterations_by_body.size()) {
      throw std::runtime_error(file.path().string() + ": " + group + ": per-body kick and iteration counts differ in length");
    }
  }
  state.binding = read_limit(file, group + "/binding");
  const auto limit_count = file.read_attribute<std::int64_t>(group, "limit_count");
  for (std::int64_t i = 0; i < limit_count; ++i) {
    state.limits.push_back(read_limit(file, group + "/limits/" + std::to_string(i)));
  }
  return state;
}

void write_contents(H5File& file, const Checkpoint& c, const Parameters& parameters) {
  const std::string root = "/checkpoint";
  file.create_group(root);
  file.write_attribute(root, "format_version", static_cast<std::int64_t>(kCheckpointFormatVersion));
  file.write_attribute(root, "digest", std::string_view(hash_hex(checkpoint_digest(c, parameters))));
  file.write_attribute(root, "dim", static_cast<std::int64_t>(c.dim));
  file.write_attribute(root, "step", static_cast<std::int64_t>(c.step));
  file.write_attribute(root, "time", c.time);
  file.write_attribute(root, "dt", c.dt);
  file.write_attribute(root, "next_snapshot", static_cast<std::int64_t>(c.next_snapshot));
  file.write_attribute(root, "series_rows", static_cast<std::int64_t>(c.output.series_rows));
  file.write_attribute(root, "measure_rows", static_cast<std::int64_t>(c.output.measure_rows));
  file.write_attribute(root, "wall_seconds", c.wall_seconds);

  std::vector<std::string> body_names;
  file.create_group(root + "/bodies");
  for (const CheckpointBody& body : c.bodies) {
    body_names.push_back(body.name);
    const std::string group = root + "/bodies/" + body.name;
    const std::uint64_t nodes = body.mass.size();
    const std::uint64_t dim = static_cast<std::uint64_t>(c.dim);
    file.write_dataset(group + "/x", std::span<const double>(body.x), {nodes, dim});
    file.write_dataset(group + "/v", std::span<const double>(body.v), {nodes, dim});
    file.write_dataset(group + "/mass", std::span<const double>(body.mass), {nodes});
  }
  write_names(file, root + "/bodies", "names", body_names);

  write_integrator(file, c.integrator);

  file.create_group(root + "/terms");
  file.write_attribute(root + "/terms", "count", static_cast<std::int64_t>(c.terms.size()));
  for (std::size_t t = 0; t < c.terms.size(); ++t) {
    const std::string group = root + "/terms/" + std::to_string(t);
    file.create_group(group);
    file.write_attribute(group, "term", std::string_view(c.terms[t].name));
    std::vector<std::string> array_names;
    for (const auto& [name, values] : c.terms[t].arrays) {
      array_names.push_back(name);
      write_array(file, group + "/" + name, values);
    }
    write_names(file, group, "arrays", array_names);
  }

  file.create_group(root + "/output");
  write_array(file, root + "/output/snapshot_times", c.output.snapshot_times);
  write_names(file, root + "/output", "binding_names", c.output.binding_names);
}

}  // namespace

std::uint64_t checkpoint_digest(const Checkpoint& c, const Parameters& parameters) {
  Digest digest;
  digest.add(static_cast<std::int64_t>(c.dim));
  digest.add(static_cast<std::int64_t>(c.step));
  digest.add(c.time);
  digest.add(c.dt);
  digest.add(static_cast<std::int64_t>(c.next_snapshot));
  digest.add(c.wall_seconds);
  digest.add(static_cast<std::int64_t>(c.bodies.size()));
  for (const CheckpointBody& body : c.bodies) {
    digest.add(body.name);
    digest.add(body.x);
    digest.add(body.v);
    digest.add(body.mass);
  }
  const IntegratorState& s = c.integrator;
  for (const double value : {s.ledger.kinetic, s.ledger.stored, s.ledger.dissipated, s.ledger.external_work,
                             s.ledger.initial_total, s.ledger.residual, s.ledger.scale, s.initial_scale,
                             s.previous_dissipation_rate, s.initial_binding_dt, s.pending_implicit_dissipation,
                             s.previous_kick}) {
    digest.add(value);
  }
  digest.add(s.ledger.stored_by_term);
  digest.add(static_cast<std::int64_t>(s.steps_since_limits));
  digest.add(static_cast<std::int64_t>(s.implicit_kicks));
  digest.add(static_cast<std::int64_t>(s.implicit_iterations_total));
  digest.add(std::vector<double>(s.implicit_kicks_by_body.begin(), s.implicit_kicks_by_body.end()));
  digest.add(std::vector<double>(s.implicit_iterations_by_body.begin(), s.implicit_iterations_by_body.end()));
  digest.add(static_cast<std::int64_t>(s.previous_velocities.size()));
  for (const std::vector<double>& velocities : s.previous_velocities) digest.add(velocities);
  digest.add(s.binding);
  digest.add(static_cast<std::int64_t>(s.limits.size()));
  for (const StepLimit& limit : s.limits) digest.add(limit);
  digest.add(static_cast<std::int64_t>(c.terms.size()));
  for (const CheckpointTerm& term : c.terms) {
    digest.add(term.name);
    digest.add(static_cast<std::int64_t>(term.arrays.size()));
    for (const auto& [name, values] : term.arrays) {
      digest.add(name);
      digest.add(values);
    }
  }
  digest.add(static_cast<std::int64_t>(c.output.series_rows));
  digest.add(static_cast<std::int64_t>(c.output.measure_rows));
  digest.add(c.output.snapshot_times);
  digest.add(static_cast<std::int64_t>(c.output.binding_names.size()));
  for (const std::string& name : c.output.binding_names) digest.add(name);
  for (const ParameterInfo& info : parameter_schema()) {
    digest.add(info.name);
    std::visit(
        [&](const auto& value) {
          using T = std::decay_t<decltype(value)>;
          if constexpr (std::is_same_v<T, double> || std::is_same_v<T, std::string> ||
                        std::is_same_v<T, std::vector<double>>) {
            digest.add(value);
          } else {
            digest.add(static_cast<std::int64_t>(value));  // long long, bool
          }
        },
        info.get(parameters));
  }
  return digest.value();
}

void write_checkpoint(const std::filesystem::path& path, const Checkpoint& checkpoint, const Study& study,
                      const DerivedRecord& derived) {
  AtomicOutput output(path);
  {
    H5File file = H5File::create(output.temporary());
    write_study_metadata(file, study, derived);
    file.write_attribute("/provenance", "status", "checkpoint");
    write_contents(file, checkpoint, study.parameters);
    file.close();
  }
  output.commit();
}

Checkpoint read_checkpoint(const H5File& file) {
  const std::string root = "/checkpoint";
  if (file.kind(root) != ObjectKind::group) {
    throw std::runtime_error(file.path().string() + ": not a cellspread checkpoint (no /checkpoint group)");
  }
  Checkpoint c;
  c.dim = static_cast<int>(file.read_attribute<std::int64_t>(root, "dim"));
  c.step = file.read_attribute<std::int64_t>(root, "step");
  c.time = file.read_attribute<double>(root, "time");
  c.dt = file.read_attribute<double>(root, "dt");
  c.next_snapshot = file.read_attribute<std::int64_t>(root, "next_snapshot");
  c.output.series_rows = static_cast<std::uint64_t>(file.read_attribute<std::int64_t>(root, "series_rows"));
  c.output.measure_rows = static_cast<std::uint64_t>(file.read_attribute<std::int64_t>(root, "measure_rows"));
  // Checkpoints written before the wall-time record have none: their earlier segments count 0.
  c.wall_seconds = file.has_attribute(root, "wall_seconds") ? file.read_attribute<double>(root, "wall_seconds") : 0.0;

  for (const std::string& name : read_names(file, root + "/bodies", "names")) {
    const std::string group = root + "/bodies/" + name;
    CheckpointBody body;
    body.name = name;
    body.x = file.read_dataset<double>(group + "/x").data;
    body.v = file.read_dataset<double>(group + "/v").data;
    body.mass = file.read_dataset<double>(group + "/mass").data;
    if (body.x.size() != body.mass.size() * c.dim || body.v.size() != body.x.size()) {
      throw std::runtime_error(file.path().string() + ": " + group + ": x, v and mass sizes do not match");
    }
    c.bodies.push_back(std::move(body));
  }

  c.integrator = read_integrator(file);

  const auto term_count = file.read_attribute<std::int64_t>(root + "/terms", "count");
  for (std::int64_t t = 0; t < term_count; ++t) {
    const std::string group = root + "/terms/" + std::to_string(t);
    CheckpointTerm term;
    term.name = file.read_attribute<std::string>(group, "term");
    for (const std::string& name : read_names(file, group, "arrays")) {
      term.arrays.emplace_back(name, read_array(file, group + "/" + name));
    }
    c.terms.push_back(std::move(term));
  }

  c.output.snapshot_times = read_array(file, root + "/output/snapshot_times");
  c.output.binding_names = read_names(file, root + "/output", "binding_names");

  if (!file.has_attribute(root, "format_version")) {
    c.format_version = 1;
    return c;
  }
  const std::int64_t format = file.read_attribute<std::int64_t>(root, "format_version");
  if (format != kCheckpointFormatVersion) {
    throw std::runtime_error(file.path().string() + ": checkpoint format " + std::to_string(format) +
                             ", this cellspread reads format " + std::to_string(kCheckpointFormatVersion));
  }
  const std::string stored = file.read_attribute<std::string>(root, "digest");
  const std::string computed = hash_hex(checkpoint_digest(c, read_study_metadata(file).parameters));
  if (stored != computed) {
    throw std::runtime_error(file.path().string() + ": damaged: its digest " + stored + " does not match its contents (" +
                             computed + ")");
  }
  return c;
}

}  // namespace cellspread::io
