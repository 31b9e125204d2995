#pragma once
// What a parameter set implies physically, and every way it cannot hold: contact angles
// (Eq. 1-3, with and without the adhesion's own work), the flat-gap equilibrium of the
// surface-surface law (Eq. 9-11), time scales, and the explicit critical step of each
// mechanism, asked of the terms on the scene a run builds (the run's own limits at t = 0).
// `cellspread params` prints this report.

#include "mesh/quality.hpp"
#include "params/parameters.hpp"
#include "params/study.hpp"

#include <optional>
#include <string>
#include <vector>

namespace cellspread {

/// The explicit stability limit of one mechanism at t = 0, as its term computes it.
struct CriticalStep {
  std::string mechanism;  ///< "cell_acoustic", "adhesion", ...
  double dt;              ///< s
  std::string formula;    ///< how it was computed, for the report
};

struct BodySummary {
  int elements = 0;
  int nodes = 0;
  MeshQuality quality{};
};

/// A contact angle: its cosine, and the angle when |cos| <= 1.
struct ContactAngle {
  double cosine = 0.0;
  std::optional<double> degrees;  ///< absent: complete wetting (cos > 1) or non-wetting (cos < -1)
};

struct DerivedPhysics {
  // Contact angles. Young (Eq. 1) and modified Young (Eq. 2) use the tensions alone, as the
  // paper writes them; the effective angles add the adhesion's work per unit contact area w
  // at the flat-gap equilibrium: cos = (gamma_ms (+ gamma_actin) - gamma_cs + w) / gamma_cm.
  ContactAngle young;
  ContactAngle modified;
  ContactAngle effective;
  ContactAngle effective_modified;

  // The surface-surface law between flat surfaces (Eq. 9-11).
  double flat_gap_m = 0.0;                   ///< equilibrium gap g* = 15^(-1/6) sigma0
  double adhesion_work_J_per_m2 = 0.0;       ///< w = -U(g*), the law's closed form (no cutoff)
  /// The work the discrete model holds: the flat law with the pair cutoff adhesion.cutoff_sigma0
  /// (7 percent below w at 5 sigma0 in 3D). The effective angles use it.
  double adhesion_work_cutoff_J_per_m2 = 0.0;
  double peak_traction_Pa = 0.0;             ///< largest attractive traction
  double adhesion_stiffness_Pa_per_m = 0.0;  ///< dT/dg at g*

  // Scales of the cell.
  double laplace_pressure_Pa = 0.0;          ///< (dim - 1) gamma_cm / r
  double volumetric_strain = 0.0;            ///< Laplace pressure / kappa
  double ohnesorge = 0.0;                    ///< mu / sqrt(rho gamma_cm r)
  double capillary_viscous_time_s = 0.0;     ///< r mu / gamma_cm
  double inertial_time_s = 0.0;              ///< sqrt(rho r^3 / gamma_cm)
  double sound_speed_cell_m_per_s = 0.0;     ///< sqrt(kappa / rho_c)
  double active_over_capillary = 0.0;        ///< xi / Laplace pressure
  double area_unit_A0_m2 = 0.0;              ///< pi r^2, the paper's A0

  // The substrate (Eq. 47-48).
  double lame_lambda_Pa = 0.0;
  double lame_mu_Pa = 0.0;
  double substrate_p_wave_m_per_s = 0.0;
  double substrate_s_wave_m_per_s = 0.0;

  // Meshes and time steps.
  BodySummary cell_mesh;
  std::optional<BodySummary> substrate_mesh;
  std::vector<CriticalStep> critical_steps;
  std::string binding_mechanism;  ///< the mechanism with the smallest critical step
  double dt_used_s = 0.0;         ///< time.dt, or safety x smallest critical step when it is 0
  double steps_to_end = 0.0;      ///< t_end / dt_used

  std::vector<std::string> warnings;  ///< values that cannot hold together or make a run unstable
  /// What a run of these parameters will not show although nothing is wrong: the actin tension
  /// switching on after t_end (a shortened run), printed as "note:" by params and run.
  std::vector<std::string> notes;
};

/// Builds the meshes the parameters describe and derives the report. Throws InputError for
/// parameters that together describe no scene (a modulus profile reaching E <= 0, ...).
DerivedPhysics derive_physics(const Parameters& parameters);
/// The same for a study: its InputError messages begin with the study's source (file or embedded name).
DerivedPhysics derive_physics(const Study& study);

}  // namespace cellspread
