#include "scene/run.hpp"

#include "io/atomic_file.hpp"
#include "io/checkpoint.hpp"
#include "io/hdf5.hpp"
#include "io/results.hpp"
#include "io/xdmf.hpp"
#include "params/derived.hpp"
#include "params/schema.hpp"
#include "scene/dynamics.hpp"
#include "scene/initial_geometry.hpp"
#include "util/errors.hpp"
#include "util/fpe.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>

namespace cellspread {

namespace {

namespace fs = std::filesystem;

/// Refuses an output folder that cannot be created or written, before anything is written.
void check_output_folder(const fs::path& folder) {
  std::error_code error;
  fs::path existing = fs::absolute(folder, error);
  while (!existing.empty() && !fs::exists(existing, error)) {
    if (existing == existing.parent_path()) break;
    existing = existing.parent_path();
  }
  if (!fs::is_directory(existing, error)) {
    throw InputError(folder.string() + ": cannot create output folder (" + existing.string() +
                     " is not a folder)");
  }
  if (::access(existing.c_str(), W_OK | X_OK) != 0) {
    throw InputError(folder.string() + ": output folder is not writable (no write permission on " +
                     existing.string() + ")");
  }
}

template <int dim>
io::XdmfBody xdmf_body(const std::string& name, const Mesh<dim>& mesh) {
  io::XdmfBody body;
  body.name = name;
  body.dim = dim;
  body.node_count = mesh.node_count();
  body.element_count = mesh.element_count();
  body.coordinates_dataset = "/mesh/" + name + "/coordinates";
  body.topology_dataset = "/mesh/" + name + "/topology";
  return body;
}

template <int dim>
void write_initial_state(const Study& study, const DerivedPhysics& derived, const fs::path& folder) {
  const InitialBodies<dim> bodies = build_initial_bodies<dim>(study.parameters);
  const fs::path results = folder / "results.h5";
  io::AtomicOutput output(results);
  {
    io::H5File file = io::H5File::create(output.temporary());
    io::write_study_metadata(file, study, derived);
    io::write_mesh(file, "/mesh/cell", bodies.cell);
    if (bodies.substrate) io::write_mesh(file, "/mesh/substrate", *bodies.substrate);
    const double initial_time = 0.0;
    file.write_dataset("/series/time", std::span<const double>(&initial_time, 1), {1});
    file.close();
  }
  output.commit();

  io::XdmfSnapshot snapshot;
  snapshot.time = 0.0;
  snapshot.bodies.push_back(xdmf_body("cell", bodies.cell));
  if (bodies.substrate) snapshot.bodies.push_back(xdmf_body("substrate", *bodies.substrate));
  io::write_xdmf(folder / "results.xdmf", "results.h5", {snapshot});
}

/// The first parameter whose value differs between two studies, as "key = A there, B here".
std::optional<std::string> first_difference(const Study& stored, const Study& given) {
  for (const ParameterInfo& info : parameter_schema()) {
    const ParameterValue a = info.get(stored.parameters);
    const ParameterValue b = info.get(given.parameters);
    if (!(a == b)) return info.name + " = " + format_value(a) + " in the checkpoint, " + format_value(b) + " in " + given.source;
  }
  return std::nullopt;
}


/// Temporary files of a process killed while replacing the checkpoint or the XDMF index.
void remove_stale_temporaries(const fs::path& folder) {
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(folder, error)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(".checkpoint.h5.tmp.", 0) == 0 || name.rfind(".results.xdmf.tmp.", 0) == 0) {
      fs::remove(entry.path(), error);
    }
  }
}

}  // namespace

/// results.h5's /provenance/status, or "" when there is none to read.
std::string results_status(const std::filesystem::path& results) {
  std::error_code error;
  if (!fs::is_regular_file(results, error)) return "";
  try {
    const io::H5File file = io::H5File::open_read_only(results);
    return file.has_attribute("/provenance", "status") ? file.read_attribute<std::string>("/provenance", "status") : "";
  } catch (const std::runtime_error&) {
    return "";
  }
}

std::string default_output_folder(const Study& study) {
  std::string name = study.source;
  const std::string prefix = "embedded:";
  if (name.rfind(prefix, 0) == 0) name = name.substr(prefix.size());
  return (fs::path("runs") / fs::path(name).stem()).string();
}

int run_study(const Study& study, const RunOptions& options) {
  const Parameters& p = study.parameters;
  const fs::path folder = options.output_folder.empty() ? default_output_folder(study) : options.output_folder;
  check_output_folder(folder);
  const DerivedPhysics derived = derive_physics(p);

  std::error_code error;
  const bool folder_existed = fs::exists(folder, error);
  fs::create_directories(folder, error);
  if (error) throw InputError(folder.string() + ": cannot create output folder (" + error.message() + ")");
  // A checkpoint of an earlier run in this folder must not be resumed into this run's results.
  fs::remove(folder / io::kCheckpointFileName, error);
  if (p.time.t_end > 0.0) {
    try {
      return run_dynamics(study, derived, folder, DynamicsOptions{options.quiet});
    } catch (const InputError&) {
      // Refused before any output: leave no folder behind that this run created.
      if (!folder_existed) fs::remove(folder, error);
      throw;
    }
  }
  if (p.mesh.dim == 2) {
    write_initial_state<2>(study, derived, folder);
  } else {
    write_initial_state<3>(study, derived, folder);
  }
  if (!options.quiet) {
    std::printf("cellspread: %s: cell %d elements / %d nodes", study.source.c_str(),
                derived.cell_mesh.elements, derived.cell_mesh.nodes);
    if (derived.substrate_mesh) {
      std::printf(", substrate %d elements / %d nodes", derived.substrate_mesh->elements,
                  derived.substrate_mesh->nodes);
    }
    std::printf("\ncellspread: %zu warnings; initial state written to %s/results.h5 (open results.xdmf in ParaView)\n",
                derived.warnings.size(), folder.string().c_str());
    for (const std::string& warning : derived.warnings) std::printf("  warning: %s\n", warning.c_str());
  }
  return 0;
}

int resume_run(const std::string& folder_text, const std::optional<Study>& given, const RunOptions& options) {
  const fs::path folder(folder_text);
  std::error_code error;
  if (!fs::is_directory(folder, error)) throw InputError(folder_text + ": no such run folder to resume");
  const fs::path checkpoint_path = folder / io::kCheckpointFileName;
  const fs::path results = folder / "results.h5";
  const auto report_complete = [&] {
    std::printf("cellspread: %s: the run is complete (results.h5 status \"complete\"); nothing to resume\n",
                folder_text.c_str());
    return 0;
  };
  const bool complete = results_status(results) == "complete";
  if (!fs::is_regular_file(checkpoint_path, error)) {
    if (complete) return report_complete();
    throw InputError(checkpoint_path.string() +
                     ": no checkpoint to resume from (runs write one with output.checkpoint_every_steps, "
                     "output.checkpoint_interval_s or on SIGINT/SIGTERM)");
  }
  Study stored;
  io::Checkpoint checkpoint;
  try {
    const io::H5File file = io::H5File::open_read_only(checkpoint_path);
    stored = io::read_study_metadata(file);
    checkpoint = io::read_checkpoint(file);
  } catch (const std::runtime_error& problem) {
    throw InputError(checkpoint_path.string() + ": not a readable checkpoint (" + problem.what() + ")");
  }
  if (given) {
    if (const auto difference = first_difference(stored, *given)) {
      throw InputError(checkpoint_path.string() + ": checkpoint from a different study (" + *difference + ")");
    }
  }
  if (complete) return report_complete();
  if (!fs::is_regular_file(results, error)) {
    throw InputError(results.string() + ": missing; the checkpoint continues a results file");
  }
  check_output_folder(folder);
  remove_stale_temporaries(folder);
  // As in a fresh run: a deliberately unstable run blows up into inf/NaN, which the integrator catches.
  if (stored.parameters.time.allow_unstable) disable_fpe_traps();
  const DerivedPhysics derived = derive_physics(stored.parameters);
  return run_dynamics(stored, derived, folder, DynamicsOptions{options.quiet, &checkpoint});
}

}  // namespace cellspread
