#pragma once
// The axisymmetric sessile drop as a verification case: studies/droplet2d.toml (the copy
// compiled into the program) run as the meridional half-plane (r, z) revolved about r = 0
// (mesh.geometry = "axisymmetric": a sphere on a disc) by the same code as `cellspread run`,
// with the Young settings of droplet_case.hpp (stiff substrate 22 MPa, gamma_cs = gamma_cm,
// kappa 2e7 Pa, w = 0.1 gamma_cm; their reasons there) and what the axisymmetric scene needs or
// makes affordable:
// - adhesion.local_gap = true: each cell ring sees the flat substrate's law U_c(g) per projected
//   area, which makes the continuum model the one sessile_profile.hpp solves exactly (the ring
//   against ring surface-surface form reads within 0.1 deg of it on the settings below).
// - beta_c = beta_s derived from the axisymmetric study itself: its adhesion work is the 3D flat
//   work with the pair cutoff (MeshParams::physical_dim() = 3), 0.01456 J/m^2 at the study's
//   beta against 0.01468 in plane strain; gamma_ms is derived with it.
// - time.scheme = "imex_bulk" (the cell's viscosity and bulk implicit), time.implicit_tolerance
//   = 1e-6: the cell's acoustic step, which shrinks with the contact line's flattened elements,
//   no longer binds; the substrate's P wave does (3.2e-9 s; imex_bulk keeps the substrate
//   explicit). Measured at 90 deg on core 12 to 12 us: 3720 steps and 1.1 s
//   against 31932 steps and 5.2 s with "imex"; the angles agree to 0.004 deg; the study's
//   tolerance 1e-9 moves neither angle in the fourth decimal (with imex: 6.1 s against 5.2 s).
//
// What is read back: the run's /series/contact_angle_deg (the circle fitted to the free surface
// above 2 sigma0, observe/contact_line.hpp), averaged over the last 1 us as droplet_case.hpp
// does, and, from the last snapshot, the same circle with its centre held on the axis
// (fit_cap_on_axis below): on the meridional half the free fit's centre leaves the axis (by
// 1.5e-8 to 1.1e-7 m, most of it from the protruding top pole) and reads 0.4 to 1.0 deg lower on core
// 16, up to 2.4 deg on core 6.

#include "droplet_case.hpp"
#include "sessile_profile.hpp"
#include "io/hdf5.hpp"
#include "mesh/mesh.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace verification {

/// The axisymmetric Young overrides (above) with w = work_over_gamma_cm gamma_cm and t_end;
/// `more` are applied after them, before beta is derived (so w counts them).
inline std::vector<std::string> axisymmetric_young_overrides(double t_end_s,
                                                             double work_over_gamma_cm = kWorkOverGammaCm,
                                                             const std::vector<std::string>& more = {}) {
  char text[96], times[96];
  std::snprintf(text, sizeof text, "time.t_end=%.17g", t_end_s);
  std::snprintf(times, sizeof times, "output.snapshot_times=[%.17g]", t_end_s - 2e-6);
  std::vector<std::string> overrides = {
      "mesh.geometry=axisymmetric",
      "adhesion.local_gap=true",
      "interface.gamma_cs=0.0728",
      "substrate.youngs_modulus=22e6",
      "substrate.poisson_ratio=0.3",
      "cell.bulk_modulus=2e7",
      "time.scheme=imex_bulk",
      "time.implicit_tolerance=1e-6",
      text,
      "output.snapshot_interval=1",  // s: the initial and the final state, and 2 us before the end:
      times,                         // the cap's drift
  };
  overrides.insert(overrides.end(), more.begin(), more.end());
  const double beta = beta_for_work(overrides, work_over_gamma_cm * kGammaCm);
  std::snprintf(text, sizeof text, "adhesion.beta_cell=%.17g", beta);
  overrides.emplace_back(text);
  std::snprintf(text, sizeof text, "adhesion.beta_substrate=%.17g", beta);
  overrides.emplace_back(text);
  return overrides;
}

/// A spherical cap fitted to a meridian with its centre on the axis.
struct CapFit {
  double angle_deg = NAN;    ///< acos((z_plane - z_c) / R)
  double radius_m = NAN;     ///< R
  double plane_m = NAN;      ///< z_plane: the flat contact patch's height
  double pole_offset_m = NAN;  ///< the top axis node's distance from the sphere, + outside
  int points = 0;
  std::vector<double> heights_m;  ///< the fitted points' heights above the plane
};

/// The cap through meridian points (r, z above the plane), least squares in the algebraic form
/// r^2 + z^2 = 2 z_c z + (R^2 - z_c^2), linear in z_c and R^2 - z_c^2.
inline CapFit fit_cap_to_points(const std::vector<std::array<double, 2>>& points) {
  double a00 = 0.0, a01 = 0.0, a11 = 0.0, b0 = 0.0, b1 = 0.0;
  CapFit fit;
  for (const auto& [r, z] : points) {
    const double y = r * r + z * z;
    a00 += 4.0 * z * z;
    a01 += 2.0 * z;
    a11 += 1.0;
    b0 += 2.0 * z * y;
    b1 += y;
    fit.heights_m.push_back(z);
  }
  fit.points = static_cast<int>(points.size());
  const double det = a00 * a11 - a01 * a01;
  if (fit.points < 3 || !(det > 0.0)) return fit;
  const double center = (b0 * a11 - a01 * b1) / det;  // z_c - z_plane
  const double c = (a00 * b1 - a01 * b0) / det;
  fit.radius_m = std::sqrt(c + center * center);
  fit.angle_deg = std::acos(std::clamp(-center / fit.radius_m, -1.0, 1.0)) * 180.0 / std::numbers::pi;
  fit.plane_m = 0.0;
  return fit;
}

/// The cap through the outer surface's nodes more than `exclusion` above the contact patch
/// (the run loop's 2 sigma0). Left out: the nodes on the axis, whose ring has no radius: the
/// frustum tension's force on them is short of the Laplace pressure's by a quarter on a sphere
/// (their discrete curvature is 3 / (2 R), not 2 / R), so the pole stands out of the cap by
/// O(h^2) (pole_offset_m: 2.3e-8 m on core 10). The contact patch: the outer nodes within
/// 0.02 sigma0 of the lowest one (flat to 6 nm on the stiff substrate; the band above it starts
/// at 0.8 sigma0).
inline CapFit fit_cap_on_axis(const cellspread::Mesh<2>& mesh, const std::vector<cellspread::Vec<2>>& x,
                              double exclusion, double sigma0) {
  std::vector<int> surface;
  for (const auto& face : mesh.face_sets.at("outer")) surface.insert(surface.end(), face.begin(), face.end());
  std::sort(surface.begin(), surface.end());
  surface.erase(std::unique(surface.begin(), surface.end()), surface.end());
  double lowest = INFINITY;
  for (const int n : surface) lowest = std::min(lowest, x[n][1]);
  double sum = 0.0;
  int count = 0;
  for (const int n : surface) {
    if (x[n][1] <= lowest + 0.02 * sigma0) {
      sum += x[n][1];
      ++count;
    }
  }
  const double plane = sum / count;
  std::vector<std::array<double, 2>> points;
  int top = -1;
  for (const int n : surface) {
    if (x[n][0] == 0.0) {
      if (top < 0 || x[n][1] > x[top][1]) top = n;
      continue;
    }
    const double z = x[n][1] - plane;
    if (z > exclusion) points.push_back({x[n][0], z});
  }
  CapFit fit = fit_cap_to_points(points);
  fit.plane_m = plane;
  if (top >= 0 && std::isfinite(fit.radius_m)) {
    const double center = -fit.radius_m * std::cos(fit.angle_deg * std::numbers::pi / 180.0);
    fit.pole_offset_m = std::fabs(x[top][1] - plane - center) - fit.radius_m;
  }
  return fit;
}

/// The volume of the revolved outer boundary, m^3: sum over its segments of pi (z2 - z1)
/// (r1^2 + r1 r2 + r2^2) / 3 (Pappus per frustum; the axis contributes nothing).
inline double revolved_volume(const cellspread::Mesh<2>& mesh, const std::vector<cellspread::Vec<2>>& x) {
  double volume = 0.0;
  for (const auto& face : mesh.face_sets.at("outer")) {
    const cellspread::Vec<2>& a = x[face[0]];
    const cellspread::Vec<2>& b = x[face[1]];
    volume += std::numbers::pi * (b[1] - a[1]) * (a[0] * a[0] + a[0] * b[0] + b[0] * b[0]) / 3.0;
  }
  return std::fabs(volume);
}

/// The binding potential of a study's drop (sessile_profile.hpp): its adhesion law and cutoff,
/// its contact band and Gamma = gamma_ms (+ gamma_actin with `actin`).
inline BindingPotential binding_potential(const cellspread::Parameters& p, bool actin) {
  const double sigma0 = p.adhesion.sigma0;
  return BindingPotential{
      cellspread::FlatGapLaw{p.adhesion.beta_cell, p.adhesion.beta_substrate,
                             cellspread::LennardJones{p.adhesion.epsilon, sigma0}},
      p.adhesion.cutoff_sigma0 * sigma0, p.interface.contact_gap_sigma0 * sigma0,
      p.interface.contact_transition_sigma0 * sigma0, p.interface.gamma_ms + (actin ? p.interface.gamma_actin : 0.0),
      p.interface.gamma_cs - p.interface.gamma_cm};
}

/// The exact profile's cap read as the FE drop's: at the FE fit's heights above the film (those
/// the exact drop reaches: a coarse FE drop can stand taller).
inline CapFit cap_of_profile(const SessileProfile& profile, const std::vector<double>& heights_m) {
  std::vector<std::array<double, 2>> points;
  for (const double h : heights_m) {
    const double r = profile_radius_at(profile, profile.film_height_m + h);
    if (std::isfinite(r)) points.push_back({r, h});
  }
  return fit_cap_to_points(points);
}

struct AxisymmetricDropletResult {
  DropletResult series;  ///< the run's own contact angle, as droplet_case.hpp reads it
  CapFit cap;            ///< the final state's cap, centre on the axis
  double cap_drift_deg = NAN;  ///< its angle minus the angle 2 us before the end
  double volume_m3 = NAN;      ///< the final cell's revolved volume
  double area_between_nodes_m2 = NAN;  ///< the last /series/spreading_area_interpolated_m2 (the disc g_half encloses)
  long long steps = 0;
  cellspread::Parameters parameters;  ///< the run's resolved parameters
};

/// Runs embedded:droplet2d.toml with the overrides (mesh.geometry = "axisymmetric" among them)
/// and reads both angles. `late_stage`: the expected angle is the late stage's (gamma_actin on).
inline AxisymmetricDropletResult run_axisymmetric_droplet(const std::vector<std::string>& overrides,
                                                          bool late_stage = false) {
  const cellspread::Study study = cellspread::load_study("embedded:droplet2d.toml", overrides);
  if (!study.parameters.mesh.axisymmetric()) throw std::runtime_error("run_axisymmetric_droplet: not axisymmetric");
  AxisymmetricDropletResult result;
  result.parameters = study.parameters;
  const std::filesystem::path folder = run_droplet_study(study, late_stage, "axisymmetric-droplet", result.series);
  {
    const auto file = cellspread::io::H5File::open_read_only((folder / "results.h5").string());
    read_droplet_series(file, result.series);
    result.steps = static_cast<long long>(file.read_dataset<double>("/series/step").data.back());
    result.area_between_nodes_m2 = file.read_dataset<double>("/series/spreading_area_interpolated_m2").data.back();

    const cellspread::Mesh<2> mesh = cellspread::io::read_mesh<2>(file, "/mesh/cell");
    std::vector<std::string> snapshots = file.children("/snapshots");
    std::sort(snapshots.begin(), snapshots.end());  // "000000", "000001", ...: the last is the final state
    const auto meridian_of = [&](const std::string& snapshot) {
      const auto rz = file.read_dataset<double>("/snapshots/" + snapshot + "/cell/coordinates").data;
      std::vector<cellspread::Vec<2>> x(rz.size() / 2);
      for (std::size_t i = 0; i < x.size(); ++i) x[i] = cellspread::Vec<2>(rz[2 * i], rz[2 * i + 1]);
      return x;
    };
    const double sigma0 = study.parameters.adhesion.sigma0;
    const std::vector<cellspread::Vec<2>> final_state = meridian_of(snapshots.back());
    result.cap = fit_cap_on_axis(mesh, final_state, 2.0 * sigma0, sigma0);
    result.volume_m3 = revolved_volume(mesh, final_state);
    if (snapshots.size() >= 3) {
      result.cap_drift_deg =
          result.cap.angle_deg -
          fit_cap_on_axis(mesh, meridian_of(snapshots[snapshots.size() - 2]), 2.0 * sigma0, sigma0).angle_deg;
    }
  }
  std::filesystem::remove_all(folder);
  return result;
}

}  // namespace verification
