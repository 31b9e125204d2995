#pragma once
// The 2D droplet of studies/droplet2d.toml run as a verification case: the shipped study (the
// copy compiled into the program) with overrides, run by the same code as `cellspread run`
// into a temporary folder, its /series/contact_angle_deg read back. Shared by the Young and
// modified-Young verification programs.
//
// The settings every Young case shares, and why (each an override of the shipped study):
// - gamma_cs = gamma_cm = 0.0728 N/m and an adhesion work w = 0.1 gamma_cm: then gamma_ms =
//   gamma_cs - w + gamma_cm cos(theta) stays positive for theta up to 120 deg and beyond (with
//   the calibrated preset's w = 0.2 gamma_cm and gamma_cs = 0.0135 N/m, 90 and 120 deg would
//   need gamma_ms < 0, which a study refuses). w is set through beta_c = beta_s (w ~ beta_c beta_s).
// - A stiff substrate, E = 22 MPa and nu = 0.3 instead of 220 kPa and 0.493: Young's law is the
//   balance on a rigid wall. On the paper's substrate the elastocapillary length gamma_cm / E is
//   0.33 um, a third of sigma0: the contact line pulls up a ridge, the apparent angle shifts and
//   the substrate rings (the 120 deg droplet read 117.4 deg with a +-0.5 deg oscillation there;
//   1e-3 deg oscillation on the stiff one). At 22 MPa gamma_cm / E = 3.3 nm.
// - Bulk modulus 2e7 Pa instead of 2.2e8 Pa: the angle is a static balance, independent of
//   kappa; the volume change p / kappa stays 7e-4 and the sound speed 141 m/s keeps the Mach
//   number of the spreading (~1 m/s) below 0.01, while the acoustic step grows 3.3-fold.
// - t_end = 20 us: the drop overshoots its angle while spreading (60 deg: down to 52 deg at
//   4 us) and creeps back with a time constant of about 3 us; at 20 us the creep left is below
//   0.05 deg (the drift over the last 2 us is printed with every result).

#include "io/hdf5.hpp"
#include "scene/derived_physics.hpp"
#include "params/study.hpp"
#include "scene/run.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace verification {

inline constexpr double kGammaCm = 0.0728;           ///< N/m, the paper's gamma_cm
inline constexpr double kWorkOverGammaCm = 0.1;      ///< w / gamma_cm of the Young cases

/// One mesh of the refinement series: disk core cells and shell layers (shell = core / 2 keeps
/// the element shape of the shipped mesh, 10 / 5).
struct DropletMesh {
  int core_cells;
  int shell_layers;
};

struct DropletResult {
  double measured_deg = 0.0;   ///< contact angle, mean over the last 1 us
  double drift_deg = 0.0;      ///< angle at t_end minus the angle 2 us before
  double expected_deg = 0.0;   ///< the study's effective angle (adhesion work counted)
  double contact_width_m = 0.0;
  double smallest_element_m = 0.0;
  double min_scaled_jacobian = 1.0;
  double wall_s = 0.0;
  int exit_code = 0;
};

/// beta_c = beta_s giving adhesion work `work` (J/m^2, the pair cutoff counted) for the study's
/// sigma0 and epsilon: w is proportional to beta_c beta_s.
inline double beta_for_work(const std::vector<std::string>& overrides, double work) {
  const cellspread::Study study = cellspread::load_study("embedded:droplet2d.toml", overrides);
  const cellspread::DerivedPhysics derived = cellspread::derive_physics(study.parameters);
  const double beta = study.parameters.adhesion.beta_cell;
  if (study.parameters.adhesion.beta_substrate != beta) throw std::runtime_error("beta_for_work: unequal betas");
  return beta * std::sqrt(work / derived.adhesion_work_cutoff_J_per_m2);
}

/// Overrides shared by every Young case (see the header), with w = work_over_gamma_cm gamma_cm.
inline std::vector<std::string> young_overrides(double work_over_gamma_cm = kWorkOverGammaCm) {
  std::vector<std::string> overrides = {
      "interface.gamma_cs=0.0728", "substrate.youngs_modulus=22e6", "substrate.poisson_ratio=0.3",
      "cell.bulk_modulus=2e7",     "time.t_end=20e-6",              "output.snapshot_interval=5e-6",
  };
  const double beta = beta_for_work(overrides, work_over_gamma_cm * kGammaCm);
  char text[96];
  std::snprintf(text, sizeof text, "adhesion.beta_cell=%.17g", beta);
  overrides.emplace_back(text);
  std::snprintf(text, sizeof text, "adhesion.beta_substrate=%.17g", beta);
  overrides.emplace_back(text);
  return overrides;
}

inline std::vector<std::string> with_mesh(std::vector<std::string> overrides, const DropletMesh& mesh) {
  overrides.push_back("mesh.cell_core_cells=" + std::to_string(mesh.core_cells));
  overrides.push_back("mesh.cell_shell_layers=" + std::to_string(mesh.shell_layers));
  return overrides;
}

/// Runs `study` by the same code as `cellspread run` (quietly) into a fresh temporary folder named
/// with `tag`; returns the folder (the caller reads and removes it) with the exit code and the wall
/// time in seconds.
inline std::filesystem::path run_in_temporary_folder(const cellspread::Study& study, const std::string& tag,
                                                     int& exit_code, double& wall_s) {
  namespace fs = std::filesystem;
  const fs::path folder = fs::temp_directory_path() /
                          ("cellspread-" + tag + "-" + std::to_string(::getpid()) + "-" +
                           std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
  cellspread::RunOptions options;
  options.output_folder = folder.string();
  options.quiet = true;
  const auto start = std::chrono::steady_clock::now();
  exit_code = cellspread::run_study(study, options);
  wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return folder;
}

/// A run's centre of mass along x over time (/series/time, the first component of
/// /series/cell_centroid_m), with how the run ended.
struct CentroidTrack {
  int exit_code = -1;
  double wall_s = 0.0;
  std::vector<double> time_s;
  std::vector<double> x_m;
};

/// Runs `study` in a temporary folder (run_in_temporary_folder, removed after) and reads its
/// centre of mass's x series; both stay empty when the run failed.
inline CentroidTrack run_and_track_centroid(const cellspread::Study& study, const std::string& tag) {
  CentroidTrack track;
  const std::filesystem::path folder = run_in_temporary_folder(study, tag, track.exit_code, track.wall_s);
  if (track.exit_code == 0) {
    const auto file = cellspread::io::H5File::open_read_only((folder / "results.h5").string());
    track.time_s = file.read_dataset<double>("/series/time").data;
    const auto centroid = file.read_dataset<double>("/series/cell_centroid_m");
    const std::size_t components = centroid.dims.size() == 2 ? centroid.dims[1] : 1;
    for (std::size_t row = 0; row * components < centroid.data.size(); ++row) {
      track.x_m.push_back(centroid.data[row * components]);
    }
  }
  std::filesystem::remove_all(folder);
  return track;
}

/// Runs `study` by the same code as `cellspread run` into a fresh temporary folder named with
/// `tag`, fills the expected angle (the effective one; of the late stage with `late_stage`), the
/// smallest element, the exit code and the wall time, and returns the folder.
inline std::filesystem::path run_droplet_study(const cellspread::Study& study, bool late_stage, const std::string& tag,
                                               DropletResult& result) {
  namespace fs = std::filesystem;
  const cellspread::DerivedPhysics derived = cellspread::derive_physics(study.parameters);
  const auto& angle = late_stage ? derived.effective_modified : derived.effective;
  if (!angle.degrees) throw std::runtime_error(tag + ": the study's effective angle is undefined");
  result.expected_deg = *angle.degrees;
  result.smallest_element_m = derived.cell_mesh.quality.min_characteristic_length;

  return run_in_temporary_folder(study, tag, result.exit_code, result.wall_s);
}

/// From a run's series: the contact angle's mean over the last 1 us, its drift over the last
/// 2 us, the last contact width (an area pi a^2 in (r, z)) and the worst scaled Jacobian.
inline void read_droplet_series(const cellspread::io::H5File& file, DropletResult& result) {
  const auto time = file.read_dataset<double>("/series/time").data;
  const auto degrees = file.read_dataset<double>("/series/contact_angle_deg").data;
  const auto width = file.read_dataset<double>("/series/spreading_area_m2").data;
  const auto jacobian = file.read_dataset<double>("/series/min_scaled_jacobian").data;
  if (time.empty()) throw std::runtime_error("read_droplet_series: empty series");
  const double t_end = time.back();
  double sum = 0.0;
  int count = 0;
  double earlier = degrees.front();
  for (std::size_t i = 0; i < time.size(); ++i) {
    if (time[i] >= t_end - 1e-6 && std::isfinite(degrees[i])) {
      sum += degrees[i];
      ++count;
    }
    if (time[i] <= t_end - 2e-6) earlier = degrees[i];
    result.min_scaled_jacobian = std::min(result.min_scaled_jacobian, jacobian[i]);
  }
  result.measured_deg = count > 0 ? sum / count : std::nan("");
  result.drift_deg = degrees.back() - earlier;
  result.contact_width_m = width.back();
}

/// Runs embedded:droplet2d.toml with the overrides and reads its contact angle. `late_stage`:
/// compare with the effective angle of the late stage (gamma_actin on) instead.
inline DropletResult run_droplet(const std::vector<std::string>& overrides, bool late_stage = false) {
  const cellspread::Study study = cellspread::load_study("embedded:droplet2d.toml", overrides);
  DropletResult result;
  const std::filesystem::path folder = run_droplet_study(study, late_stage, "droplet", result);
  {
    const auto file = cellspread::io::H5File::open_read_only((folder / "results.h5").string());
    read_droplet_series(file, result);
  }
  std::filesystem::remove_all(folder);
  return result;
}

}  // namespace verification
