#include "scene/run.hpp"

#include "io/atomic_file.hpp"
#include "io/checkpoint.hpp"
#include "io/folder_lock.hpp"
#include "io/hdf5.hpp"
#include "io/results.hpp"
#include "io/run_output.hpp"
#include "io/xdmf.hpp"
#include "scene/derived_physics.hpp"
#include "params/schema.hpp"
#include "scene/dynamics.hpp"
#include "scene/initial_geometry.hpp"
#include "scene/interrupt.hpp"
#include "scene/report.hpp"
#include "util/errors.hpp"
#include "util/fpe.hpp"
#include "util/version.hpp"

#include <signal.h>
#include <sys/resource.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace cellspread {

namespace {

namespace fs = std::filesystem;

/// The nearest existing folder at or above `folder` (what will hold it once it is created).
fs::path existing_ancestor(const fs::path& folder) {
  std::error_code error;
  fs::path existing = fs::absolute(folder, error);
  while (!existing.empty() && !fs::exists(existing, error)) {
    if (existing == existing.parent_path()) break;
    existing = existing.parent_path();
  }
  return existing;
}

/// Creates `folder` and the parents it lacks; returns those it created, outermost first, so
/// that a refused run can remove them again.
std::vector<fs::path> create_folder(const fs::path& folder) {
  std::vector<fs::path> missing;
  std::error_code error;
  for (fs::path at = fs::absolute(folder, error); !at.empty() && !fs::exists(at, error); at = at.parent_path()) {
    missing.insert(missing.begin(), at);
    if (at == at.parent_path()) break;
  }
  fs::create_directories(folder, error);
  if (error) throw InputError(folder.string() + ": cannot create output folder (" + error.message() + ")");
  return missing;
}

/// Removes the folders a refused or interrupted run created, innermost first, each only if it
/// is empty.
void remove_created_folders(const std::vector<fs::path>& created) {
  std::error_code error;
  for (auto at = created.rbegin(); at != created.rend(); ++at) {
    if (!fs::remove(*at, error)) break;
  }
}

/// The machine's memory, bytes: physical memory, or the address-space limit if lower.
double machine_memory_bytes() {
  double bytes = static_cast<double>(::sysconf(_SC_PHYS_PAGES)) * static_cast<double>(::sysconf(_SC_PAGESIZE));
  rlimit limit{};
  if (::getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    bytes = std::min(bytes, static_cast<double>(limit.rlim_cur));
  }
  return bytes;
}

std::string mib(double bytes) {
  char text[48];
  std::snprintf(text, sizeof text, "%.4g MiB", bytes / (1024.0 * 1024.0));
  return text;
}

/// Element counts of the meshes the parameters describe, from the generators' formulas
/// (mesh/generators.hpp): the cube-sphere n^d + 2d n^(d-1) L, the O-grid disc T (m^(d-1) +
/// 2(d-1) m^(d-2) K). As doubles: the counts a hostile input asks for overflow an int.
struct MeshCounts {
  double cell = 0.0;
  double substrate = 0.0;
};

MeshCounts mesh_counts(const Parameters& p) {
  const double d = p.mesh.dim;
  const double k = p.mesh.refinement;
  const double n = k * p.mesh.cell_core_cells, layers = k * p.mesh.cell_shell_layers;
  const double m = k * p.mesh.substrate_core_cells, rings = k * p.mesh.substrate_ring_layers;
  MeshCounts counts;
  counts.cell = std::pow(n, d) + 2.0 * d * std::pow(n, d - 1.0) * layers;
  if (p.substrate.enabled) {
    counts.substrate = k * p.mesh.substrate_layers * (std::pow(m, d - 1.0) + 2.0 * (d - 1.0) * std::pow(m, d - 2.0) * rings);
  }
  return counts;
}

/// Resident memory a run needs, bytes: 16 MiB of program and 6 KiB per element (measured: the
/// paper's meshes, 6,916 elements, peak 48 MiB; n = 14, 17,888 elements, 103 MiB; BENCHMARKS.md).
double run_memory_bytes(const MeshCounts& counts) {
  return 16.0 * 1024 * 1024 + 6.0 * 1024 * (counts.cell + counts.substrate);
}

/// Temporary files of processes that are no longer alive: a killed run's checkpoint or index
/// temporary (".name.tmp.<pid>") or working results file (".results.h5.work.<pid>"). Called
/// by the folder's owner only (under its lock), so no live writer of this folder can be
/// missed; a pid that is alive (another program's, after pid reuse) keeps its file.
void remove_stale_temporaries(const fs::path& folder) {
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(folder, error)) {
    const std::string name = entry.path().filename().string();
    for (const char* infix : {".tmp.", ".work."}) {
      const std::size_t at = name.rfind(infix);
      if (name.empty() || name[0] != '.' || at == std::string::npos) continue;
      const std::string digits = name.substr(at + std::char_traits<char>::length(infix));
      if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
      const long pid = std::strtol(digits.c_str(), nullptr, 10);
      const bool alive = pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM);
      if (!alive || pid == ::getpid()) fs::remove(entry.path(), error);
    }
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
  const bool revolved = dim == 2 && study.parameters.mesh.axisymmetric();
  std::vector<std::pair<std::string, const Mesh<dim>*>> named_meshes = {{"cell", &bodies.cell}};
  if (bodies.substrate) named_meshes.emplace_back("substrate", &*bodies.substrate);
  try {
    io::AtomicOutput output(results);
    {
      io::H5File file = io::H5File::create(output.temporary());
      io::write_study_metadata(file, study, derived_record(study, derived));
      io::write_mesh(file, "/mesh/cell", bodies.cell);
      if (bodies.substrate) io::write_mesh(file, "/mesh/substrate", *bodies.substrate);
      if (revolved) {  // the meridian in 3D space for the index, as every snapshot of a run has it
        for (const auto& [name, mesh] : named_meshes) {
          std::vector<double> rz;
          for (const Vec<dim>& x : mesh->nodes) rz.insert(rz.end(), x.data(), x.data() + dim);
          io::write_in_space(file, "/mesh/" + name + "/coordinates", rz, "m");
        }
      }
      const double initial_time = 0.0;
      file.write_dataset("/series/time", std::span<const double>(&initial_time, 1), {1});
      file.close();
    }
    output.commit();

    io::XdmfSnapshot snapshot;
    snapshot.time = 0.0;
    for (const auto& [name, mesh] : named_meshes) {
      io::XdmfBody body = xdmf_body(name, *mesh);
      if (revolved) {
        body.coordinates_dataset += "_xyz";
        body.space_dim = 3;
      }
      snapshot.bodies.push_back(body);
    }
    io::write_xdmf(folder / "results.xdmf", "results.h5", {snapshot});
  } catch (const InputError&) {
    throw;
  } catch (const std::runtime_error& error) {
    throw OutputFailure(std::string("cannot write ") + results.string() + ": " + error.what());
  }
}

/// The first parameter whose value differs between two studies, as "key = A in X, B in Y".
std::optional<std::string> first_difference(const Study& a, const std::string& a_name, const Study& b,
                                            const std::string& b_name) {
  for (const ParameterInfo& info : parameter_schema()) {
    const ParameterValue va = info.get(a.parameters);
    const ParameterValue vb = info.get(b.parameters);
    if (!(va == vb)) return info.name + " = " + format_value(va) + " in " + a_name + ", " + format_value(vb) + " in " + b_name;
  }
  return std::nullopt;
}

std::string provenance_or(const io::H5File& file, const char* name) {
  return file.has_attribute("/provenance", name) ? file.read_attribute<std::string>("/provenance", name) : "(none)";
}

/// "0.1.0 (git 1a2b3c)": the code version a file's provenance names.
std::string stored_code_version(const io::H5File& file) {
  return provenance_or(file, "version") + " (git " + provenance_or(file, "git_hash") + ")";
}

/// The code version that wrote a results file last: the last of /provenance code_versions (a
/// run resumed across versions), else the version that started it.
std::string last_code_version(const io::H5File& file) {
  if (!file.has_attribute("/provenance", "code_versions")) return stored_code_version(file);
  const std::string versions = file.read_attribute<std::string>("/provenance", "code_versions");
  return versions.substr(versions.rfind('\n') + 1);
}

std::string running_code_version() {
  const BuildInfo& build = build_info();
  return build.version + " (git " + build.git_hash + ")";
}

/// What a folder already holds that a fresh run would replace, as a refusal; "" when nothing.
std::string reuse_refusal(const fs::path& folder) {
  std::error_code error;
  if (results_status(folder / "results.h5") == "complete") {
    return folder.string() + ": holds a complete run (results.h5); --overwrite replaces it, or choose another folder";
  }
  if (fs::exists(folder / io::kCheckpointFileName, error)) {
    return folder.string() + ": holds an interrupted run (checkpoint.h5); continue it with cellspread run --resume " +
           folder.string() + ", or --overwrite starts afresh";
  }
  return "";
}

/// Checks the values a checkpoint restores against its study: finite, in range, consistent.
void check_restored_values(const io::Checkpoint& c, const Parameters& p, const std::string& where) {
  const auto refuse = [&](const std::string& what) { throw InputError(where + ": " + what); };
  const double t_end = p.time.t_end;
  if (!std::isfinite(c.time) || c.time < 0.0 || c.time > t_end * (1.0 + 1e-9)) {
    refuse("restored time " + std::to_string(c.time) + " s is not in [0, time.t_end]");
  }
  if (!std::isfinite(c.dt) || !(c.dt > 0.0) || c.dt > t_end) refuse("restored step dt is not in (0, time.t_end]");
  if (c.step < 0) refuse("restored step count " + std::to_string(c.step) + " is negative");
  if (c.next_snapshot < 1 || static_cast<std::size_t>(c.next_snapshot) != c.output.snapshot_times.size()) {
    refuse("restored snapshot counters do not agree (" + std::to_string(c.next_snapshot) + " next, " +
           std::to_string(c.output.snapshot_times.size()) + " written)");
  }
  if (c.output.series_rows < 1 || c.output.measure_rows != c.output.series_rows) {
    refuse("restored series row counts do not agree");
  }
  if (!std::isfinite(c.wall_seconds) || c.wall_seconds < 0.0) refuse("restored wall time is not a duration");
  for (const io::CheckpointBody& body : c.bodies) {
    const auto finite = [](const std::vector<double>& values) {
      for (const double value : values) {
        if (!std::isfinite(value)) return false;
      }
      return true;
    };
    if (!finite(body.x) || !finite(body.v)) refuse("restored " + body.name + " positions or velocities are not finite");
    for (const double mass : body.mass) {
      if (!(mass > 0.0) || !std::isfinite(mass)) refuse("restored " + body.name + " masses are not positive");
    }
  }
  for (const double t : c.output.snapshot_times) {
    if (!std::isfinite(t) || t < 0.0 || t > c.time * (1.0 + 1e-9) + 1e-300) refuse("restored snapshot times are not before the restored time");
  }
}


}  // namespace

void check_output_folder(const fs::path& folder) {
  std::error_code error;
  const fs::file_status link = fs::symlink_status(folder, error);
  if (fs::is_symlink(link) && !fs::exists(folder, error)) {
    throw InputError(folder.string() + ": is a dangling symbolic link (to " + fs::read_symlink(folder, error).string() +
                     ", which does not exist); remove it or choose another output folder");
  }
  if (fs::exists(folder, error) && !fs::is_directory(folder, error)) {
    throw InputError(folder.string() + ": exists and is not a folder; choose another output folder");
  }
  const fs::path existing = existing_ancestor(folder);
  if (!fs::is_directory(existing, error)) {
    throw InputError(folder.string() + ": cannot create output folder (" + existing.string() + " is not a folder)");
  }
  if (::access(existing.c_str(), W_OK | X_OK) != 0) {
    throw InputError(folder.string() + ": output folder is not writable (no write permission on " +
                     existing.string() + ")");
  }
  for (const char* name : {"results.h5", "results.xdmf", io::kCheckpointFileName}) {
    const fs::path file = folder / name;
    if (fs::exists(fs::symlink_status(file, error)) && !fs::is_regular_file(fs::symlink_status(file, error))) {
      throw InputError(file.string() + ": exists and is not a regular file; move it away or choose another folder");
    }
  }
  for (const auto& part : fs::absolute(folder, error)) {
    if (part.string().size() > 255) {
      throw InputError(folder.string() + ": a folder name longer than 255 characters (" +
                       std::to_string(part.string().size()) + ")");
    }
  }
}

void check_mesh_memory(const Study& study, bool force) {
  const MeshCounts counts = mesh_counts(study.parameters);
  const double need = run_memory_bytes(counts);
  const double have = machine_memory_bytes();
  if (need > 0.8 * have && !force) {
    char text[96];
    std::snprintf(text, sizeof text, "%.4g cell and %.4g substrate elements", counts.cell, counts.substrate);
    throw InputError(study.source + ": the meshes (" + text + ", mesh.*) need about " + mib(need) + ", more than the " +
                     mib(0.8 * have) + " this machine can give a run (80 % of its memory); --force runs it anyway");
  }
}

void check_run_resources(const Study& study, const DerivedPhysics& derived, const fs::path& folder, bool force) {
  const Parameters& p = study.parameters;
  if (p.time.t_end <= 0.0) return;
  std::string problems;
  const auto add = [&](const std::string& problem) { problems += (problems.empty() ? "" : "; ") + problem; };
  char text[200];
  const double dt = derived.dt_used_s;
  if (!(dt > 0.0) || !std::isfinite(dt) || p.time.t_end + dt == p.time.t_end) {
    std::snprintf(text, sizeof text, "its step dt = %.4g s (%s) cannot advance time to time.t_end = %.4g s", dt,
                  p.time.dt > 0.0 ? "time.dt" : derived.binding_mechanism.c_str(), p.time.t_end);
    add(text);  // not forceable: the loop could never end
    throw InputError(study.source + ": the run cannot end: " + problems);
  }
  const double steps = p.time.t_end / dt;
  if (steps > kMaxRunSteps) {
    std::snprintf(text, sizeof text, "%.4g steps of %.4g s (%s) to time.t_end = %.4g s, more than the limit of %.0e", steps,
                  dt, p.time.dt > 0.0 ? "time.dt" : derived.binding_mechanism.c_str(), p.time.t_end, kMaxRunSteps);
    add(text);
  }
  double snapshots = 2.0 + static_cast<double>(p.output.snapshot_times.size());
  if (p.output.snapshot_interval > 0.0) snapshots += p.time.t_end / p.output.snapshot_interval;
  if (snapshots > kMaxRunSnapshots) {
    std::snprintf(text, sizeof text, "%.4g snapshots (output.snapshot_interval = %.4g s), more than the limit of %.0e",
                  snapshots, p.output.snapshot_interval, kMaxRunSnapshots);
    add(text);
  }
  // Disk: each snapshot's coordinates, velocities and fields (about 12 doubles a node) and each
  // series row (about 24 doubles), twice while the run goes (its working file and the published one).
  const double nodes = derived.cell_mesh.nodes + (derived.substrate_mesh ? derived.substrate_mesh->nodes : 0);
  const double rows = std::min(steps, kMaxRunSteps * 10.0) / std::max(1, p.output.series_every_steps);
  const double disk = 2.0 * (std::min(snapshots, kMaxRunSnapshots * 10.0) * nodes * 12.0 * 8.0 + rows * 24.0 * 8.0);
  struct statvfs space {};
  const fs::path existing = folder.empty() ? fs::path() : existing_ancestor(folder);
  if (!existing.empty() && ::statvfs(existing.c_str(), &space) == 0) {
    const double free_bytes = static_cast<double>(space.f_bavail) * static_cast<double>(space.f_frsize);
    if (disk > free_bytes) {
      add("its results need about " + mib(disk) + " of disk, " + existing.string() + " has " + mib(free_bytes) + " free");
    }
  }
  if (!problems.empty() && !force) {
    throw InputError(study.source + ": the run cannot end or fit: " + problems + "; --force runs it anyway");
  }
}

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
  check_mesh_memory(study, options.force);
  const DerivedPhysics derived = derive_physics(study);
  check_run_resources(study, derived, folder, options.force);
  if (const int signal_number = requested_interrupt()) return interrupted_before_start(signal_number, folder.c_str());

  const std::vector<fs::path> created = create_folder(folder);
  int code = 0;
  try {
    io::FolderLock lock(folder);
    if (!options.overwrite) {
      if (const std::string refusal = reuse_refusal(folder); !refusal.empty()) throw InputError(refusal);
    }
    if (p.time.t_end > 0.0) {
      DynamicsOptions dynamics;
      dynamics.quiet = options.quiet;
      dynamics.replaces_complete_run = results_status(folder / "results.h5") == "complete";
      dynamics.before_first_output = [&] {
        remove_stale_temporaries(folder);
      };
      dynamics.after_first_publish = [&] {
        // A checkpoint of an earlier run (--overwrite) must not be resumed into this run's results.
        std::error_code error;
        fs::remove(folder / io::kCheckpointFileName, error);
      };
      code = run_dynamics(study, derived, folder, dynamics);
    } else {
      remove_stale_temporaries(folder);
      if (p.mesh.dim == 2) {
        write_initial_state<2>(study, derived, folder);
      } else {
        write_initial_state<3>(study, derived, folder);
      }
    }
  } catch (...) {
    remove_created_folders(created);
    throw;
  }
  remove_created_folders(created);  // only if still empty: a run interrupted before it wrote anything
  if (p.time.t_end <= 0.0 && !options.quiet) {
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
  return code;
}

int resume_run(const std::string& folder_text, const std::optional<Study>& given, const RunOptions& options) {
  const fs::path folder(folder_text);
  std::error_code error;
  if (!fs::is_directory(folder, error)) throw InputError(folder_text + ": no such run folder to resume");
  check_output_folder(folder);
  io::FolderLock lock(folder);
  const fs::path checkpoint_path = folder / io::kCheckpointFileName;
  const fs::path results = folder / "results.h5";
  const std::string where = checkpoint_path.string();
  const auto report_complete = [&] {
    std::printf("cellspread: %s: the run is complete (results.h5 status \"complete\"); nothing to resume\n",
                folder_text.c_str());
    return 0;
  };
  const bool complete = results_status(results) == "complete";
  if (!fs::is_regular_file(checkpoint_path, error)) {
    if (complete) return report_complete();
    throw InputError(where +
                     ": no checkpoint to resume from (runs write one with output.checkpoint_every_steps, "
                     "output.checkpoint_interval_s or on SIGINT/SIGTERM)");
  }
  Study stored;
  io::Checkpoint checkpoint;
  std::string checkpoint_version, checkpoint_study_hash;
  try {
    const io::H5File file = io::H5File::open_read_only(checkpoint_path);
    stored = io::read_study_metadata(file);
    checkpoint = io::read_checkpoint(file);
    checkpoint_version = stored_code_version(file);
    checkpoint_study_hash = provenance_or(file, "study_hash");
  } catch (const std::runtime_error& problem) {
    throw InputError(where + ": not a readable checkpoint (" + problem.what() + ")");
  }
  check_stored_study(stored, where);
  if (given) {
    if (const auto difference = first_difference(stored, "the checkpoint", *given, given->source)) {
      throw InputError(where + ": checkpoint from a different study (" + *difference + ")");
    }
  }
  if (complete) return report_complete();
  if (!fs::is_regular_file(results, error)) {
    throw InputError(results.string() + ": missing; the checkpoint continues a results file");
  }
  // The checkpoint must continue this folder's results: the same study, the same code.
  try {
    const io::H5File file = io::H5File::open_read_only(results);
    const Study published = io::read_study_metadata(file);
    if (const auto difference = first_difference(stored, "checkpoint.h5", published, "results.h5")) {
      throw InputError(where + ": checkpoint of another run than results.h5 beside it (" + *difference + ")");
    }
    if (provenance_or(file, "study_hash") != checkpoint_study_hash) {
      throw InputError(where + ": checkpoint of another run than results.h5 beside it (study hash " +
                       checkpoint_study_hash + " against " + provenance_or(file, "study_hash") + ")");
    }
    if (last_code_version(file) != checkpoint_version && !options.allow_version_change) {
      throw InputError(where + ": written by cellspread " + checkpoint_version + ", results.h5 beside it by " +
                       last_code_version(file) + "; --allow-version-change resumes it");
    }
  } catch (const InputError&) {
    throw;
  } catch (const std::runtime_error& problem) {
    throw InputError(results.string() + ": not readable results (" + problem.what() + ")");
  }
  if (checkpoint.dim == 3 && checkpoint.format_version < 4) {
    // Before format 4 the 3D bodies' nodes were numbered layer by layer (now along x): its node
    // arrays would land on other nodes, also with --allow-version-change.
    throw InputError(where + ": checkpoint format " + std::to_string(checkpoint.format_version) +
                     " numbers the 3D bodies' nodes differently; resume it with the cellspread that wrote it (" +
                     checkpoint_version + ")");
  }
  const bool version_changed = checkpoint_version != running_code_version() || checkpoint.format_version != io::kCheckpointFormatVersion;
  if (version_changed && !options.allow_version_change) {
    throw InputError(where + ": written by cellspread " + checkpoint_version + " (checkpoint format " +
                     std::to_string(checkpoint.format_version) + "), this is " + running_code_version() +
                     " (format " + std::to_string(io::kCheckpointFormatVersion) +
                     "); --allow-version-change resumes it (recorded in the results' provenance)");
  }
  check_restored_values(checkpoint, stored.parameters, where);
  check_mesh_memory(stored, options.force);
  // As in a fresh run: a deliberately unstable run blows up into inf/NaN, which the integrator catches.
  if (stored.parameters.time.allow_unstable) disable_fpe_traps();
  const DerivedPhysics derived = derive_physics(stored);
  if (const int signal_number = requested_interrupt()) return interrupted_before_start(signal_number, folder.c_str());
  DynamicsOptions dynamics;
  dynamics.quiet = options.quiet;
  dynamics.resume = &checkpoint;
  dynamics.before_first_output = [&] { remove_stale_temporaries(folder); };
  if (version_changed) dynamics.code_version_change = running_code_version();
  return run_dynamics(stored, derived, folder, dynamics);
}

}  // namespace cellspread
