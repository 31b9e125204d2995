#include "scene/run.hpp"

#include "io/atomic_file.hpp"
#include "io/hdf5.hpp"
#include "io/results.hpp"
#include "io/xdmf.hpp"
#include "params/derived.hpp"
#include "scene/dynamics.hpp"
#include "scene/initial_geometry.hpp"
#include "util/errors.hpp"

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

}  // namespace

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

}  // namespace cellspread
