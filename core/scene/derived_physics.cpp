#include "scene/derived_physics.hpp"

#include "adhesion/lennard_jones.hpp"
#include "adhesion/surface_energy_kernel.hpp"
#include "interfaces/tension_term.hpp"
#include "scene/initial_geometry.hpp"
#include "util/errors.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

namespace cellspread {

namespace {

ContactAngle contact_angle(double cosine) {
  ContactAngle angle;
  angle.cosine = cosine;
  if (cosine >= -1.0 && cosine <= 1.0) angle.degrees = std::acos(cosine) * 180.0 / std::numbers::pi;
  return angle;
}

std::string format(const char* pattern, double value) {
  char text[160];
  std::snprintf(text, sizeof text, pattern, value);
  return text;
}

std::string no_angle_message(const std::string& which, const std::string& formula,
                             const ContactAngle& angle) {
  const bool wets = angle.cosine > 1.0;
  return which + " has no angle: cos = " + formula + " = " + format("%.4g", angle.cosine) +
         (wets ? " > 1 (complete wetting: the cell would spread without bound)"
               : " < -1 (non-wetting: the cell would not stay attached)");
}

template <int dim>
void summarise_meshes(const Parameters& p, DerivedPhysics& d) {
  const InitialBodies<dim> bodies = build_initial_bodies<dim>(p);
  d.cell_mesh = {bodies.cell.element_count(), bodies.cell.node_count(), mesh_quality(bodies.cell)};
  if (bodies.substrate) {
    d.substrate_mesh = BodySummary{bodies.substrate->element_count(), bodies.substrate->node_count(),
                                   mesh_quality(*bodies.substrate)};
  }
}

}  // namespace

namespace {

DerivedPhysics derive_physics_of(const Parameters& p) {
  DerivedPhysics d;
  const InterfaceParams& tension = p.interface;
  const bool actin = tension.gamma_actin > 0.0;
  const int dim = p.mesh.dim;

  // Adhesion between flat surfaces (Eq. 9-11).
  const FlatGapLaw law{p.adhesion.beta_cell, p.adhesion.beta_substrate,
                       LennardJones{p.adhesion.epsilon, p.adhesion.sigma0}};
  d.flat_gap_m = flat_equilibrium_gap(law);
  d.adhesion_work_J_per_m2 = flat_adhesion_work(law);
  d.peak_traction_Pa = flat_peak_traction(law);
  d.adhesion_stiffness_Pa_per_m = flat_stiffness_at_equilibrium(law);
  d.adhesion_work_cutoff_J_per_m2 =
      flat_adhesion_work_with_cutoff(law, p.adhesion.cutoff_sigma0 * p.adhesion.sigma0, p.mesh.dim);
  const bool adhesion = p.substrate.enabled && p.adhesion.enabled;
  const double w = adhesion ? d.adhesion_work_cutoff_J_per_m2 : 0.0;

  // Contact angles (Eq. 1-3; the effective ones count the adhesion's work, see the audit).
  d.young = contact_angle((tension.gamma_ms - tension.gamma_cs) / tension.gamma_cm);
  d.modified = contact_angle((tension.gamma_ms + tension.gamma_actin - tension.gamma_cs) / tension.gamma_cm);
  d.effective = contact_angle((tension.gamma_ms - tension.gamma_cs + w) / tension.gamma_cm);
  d.effective_modified =
      contact_angle((tension.gamma_ms + tension.gamma_actin - tension.gamma_cs + w) / tension.gamma_cm);

  // Scales of the cell.
  const CellParams& cell = p.cell;
  d.laplace_pressure_Pa = (dim - 1) * tension.gamma_cm / cell.radius;
  d.volumetric_strain = d.laplace_pressure_Pa / cell.bulk_modulus;
  d.ohnesorge = cell.viscosity / std::sqrt(cell.density * tension.gamma_cm * cell.radius);
  d.capillary_viscous_time_s = cell.radius * cell.viscosity / tension.gamma_cm;
  d.inertial_time_s = std::sqrt(cell.density * std::pow(cell.radius, 3) / tension.gamma_cm);
  d.sound_speed_cell_m_per_s = std::sqrt(cell.bulk_modulus / cell.density);
  d.active_over_capillary = std::fabs(p.nematic.xi) / d.laplace_pressure_Pa;
  d.area_unit_A0_m2 = std::numbers::pi * cell.radius * cell.radius;

  // The substrate's Lame constants (Eq. 47-48) and wave speeds.
  const SubstrateParams& sub = p.substrate;
  d.lame_lambda_Pa = sub.poisson_ratio * sub.youngs_modulus /
                     ((1.0 + sub.poisson_ratio) * (1.0 - 2.0 * sub.poisson_ratio));
  d.lame_mu_Pa = sub.youngs_modulus / (2.0 * (1.0 + sub.poisson_ratio));
  d.substrate_p_wave_m_per_s = std::sqrt((d.lame_lambda_Pa + 2.0 * d.lame_mu_Pa) / sub.density);
  d.substrate_s_wave_m_per_s = std::sqrt(d.lame_mu_Pa / sub.density);

  // Meshes.
  if (dim == 2) {
    summarise_meshes<2>(p, d);
  } else {
    summarise_meshes<3>(p, d);
  }

  // Critical explicit steps on the smallest element h of each body.
  const double h_cell = d.cell_mesh.quality.min_characteristic_length;
  const double nu_cell = cell.viscosity / cell.density;
  auto& steps = d.critical_steps;
  const TimeSchemeSwitches scheme = p.time.switches();
  if (!scheme.implicit_bulk) {  // the Newmark-corrected bulk has no limit
    steps.push_back({"cell_acoustic", h_cell / d.sound_speed_cell_m_per_s, "h / sqrt(kappa / rho_c)"});
  }
  if (!scheme.implicit_viscosity) {  // backward Euler in the viscosity (IMEX) has no limit
    steps.push_back({"cell_viscous", h_cell * h_cell / (2.0 * dim * nu_cell), "h^2 / (2 d mu / rho_c)"});
  }
  if (scheme.damped_capillary_limit) {
    steps.push_back({"capillary_wave",
                     capillary_wave_critical_step(cell.density, h_cell, tension.gamma_cm, cell.viscosity),
                     "damped: (r + sqrt(r^2 + 4 w^2)) / (2 w^2), w^2 = gamma_cm k^3 / rho_c, r = mu k^2 / rho_c, "
                     "k = (2 pi)^(1/3) / h"});
  } else {
    steps.push_back({"capillary_wave",
                     std::sqrt(cell.density * std::pow(h_cell, 3) / (2.0 * std::numbers::pi * tension.gamma_cm)),
                     "sqrt(rho_c h^3 / (2 pi gamma_cm))"});
  }
  if (p.nematic.enabled) {
    // A finite-difference estimate on the smallest characteristic length. The term itself
    // (nematic_term.hpp) computes each element's eigenvalue: higher on cubes (h^2 / (2 gamma)),
    // 1.90e-10 s against 1.267e-10 s here on the calibrated cell's flat corner elements.
    if (p.nematic.implicit_diffusion) {
      // Backward Euler: no diffusion limit (nematic_term.hpp).
    } else if (p.nematic.max_substeps > 1) {
      // With substeps the term reports max_substeps * 0.8 (kSubstepFraction) of its own limit.
      steps.push_back({"director_diffusion_substepped",
                       p.nematic.max_substeps * 0.8 * h_cell * h_cell / (2.0 * dim * p.nematic.gamma),
                       "0.8 K h^2 / (2 d gamma), K = nematic.max_substeps"});
    } else {
      steps.push_back({"director_diffusion", h_cell * h_cell / (2.0 * dim * p.nematic.gamma), "h^2 / (2 d gamma)"});
    }
    // Linearised about |h| = 1 the Landau-Ginzburg force relaxes |h| at rate 2 gamma / eps^2;
    // forward Euler is stable up to twice the inverse rate.
    steps.push_back({"landau_ginzburg", p.nematic.epsilon * p.nematic.epsilon / p.nematic.gamma,
                     "eps^2 / gamma"});
  }
  if (d.substrate_mesh) {
    const double h_sub = d.substrate_mesh->quality.min_characteristic_length;
    if (scheme.implicit_substrate_bulk) {  // the Newmark-corrected lambda part has no limit
      steps.push_back({"substrate_shear", h_sub / std::sqrt(2.0 * d.lame_mu_Pa / sub.density), "h / sqrt(2 mu / rho_s)"});
    } else {
      steps.push_back({"substrate_acoustic", h_sub / d.substrate_p_wave_m_per_s, "h / sqrt((lambda + 2 mu) / rho_s)"});
    }
  }
  if (d.substrate_mesh && adhesion) {
    const double h_sub = d.substrate_mesh->quality.min_characteristic_length;
    // Two surface nodes held by the adhesion's stiffness k per unit area at g*: each carries
    // the lumped mass of half its element layer per unit area, m = rho h / 2; the relative
    // mode has omega^2 = k (1/m_c + 1/m_s) and the central-difference limit is 2 / omega.
    const double areal_mass_cell = cell.density * h_cell / 2.0;
    const double areal_mass_sub = sub.density * h_sub / 2.0;
    const double omega = std::sqrt(d.adhesion_stiffness_Pa_per_m * (1.0 / areal_mass_cell + 1.0 / areal_mass_sub));
    steps.push_back({"adhesion", 2.0 / omega, "2 / sqrt(k (2/(rho_c h_c) + 2/(rho_s h_s)))"});
  }
  const auto smallest = std::min_element(steps.begin(), steps.end(),
                                         [](const CriticalStep& a, const CriticalStep& b) { return a.dt < b.dt; });
  d.binding_mechanism = smallest->mechanism;
  d.dt_used_s = p.time.dt > 0.0 ? p.time.dt : p.time.safety * smallest->dt;
  // A step that underflows to 0 (a density of 1e-300 kg/m^3) takes forever: the run refuses it.
  d.steps_to_end = d.dt_used_s > 0.0 ? p.time.t_end / d.dt_used_s : std::numeric_limits<double>::infinity();

  // Every way the set cannot hold.
  auto& warnings = d.warnings;
  if (!d.young.degrees) {
    warnings.push_back(no_angle_message("Young's equation (Eq. 1)", "(gamma_ms - gamma_cs) / gamma_cm", d.young));
  }
  if (actin && !d.modified.degrees) {
    warnings.push_back(no_angle_message("the modified Young equation (Eq. 2)",
                                        "(gamma_ms + gamma_actin - gamma_cs) / gamma_cm", d.modified));
  }
  if (adhesion) {
    if (!d.effective.degrees) {
      warnings.push_back(no_angle_message("the effective balance (adhesion work counted)",
                                          "(gamma_ms - gamma_cs + w) / gamma_cm", d.effective));
    }
    if (actin && !d.effective_modified.degrees) {
      warnings.push_back(no_angle_message("the effective late-stage balance",
                                          "(gamma_ms + gamma_actin - gamma_cs + w) / gamma_cm",
                                          d.effective_modified));
    }
    const double largest_tension = std::max({tension.gamma_cm, tension.gamma_cs, tension.gamma_ms});
    // Beyond ten times the largest tension the adhesion, not Eq. 1-3, decides the angle.
    if (d.adhesion_work_J_per_m2 > 10.0 * largest_tension) {
      warnings.push_back("adhesion work per unit area w = " + format("%.3g", d.adhesion_work_J_per_m2) +
                         " J/m^2 is " + format("%.2g", d.adhesion_work_J_per_m2 / largest_tension) +
                         " times the largest tension: the adhesion swamps the surface tensions");
    }
  }
  if (p.time.dt > 0.0) {
    for (const CriticalStep& step : steps) {
      if (p.time.dt > step.dt) {
        warnings.push_back("time.dt = " + format("%.3g", p.time.dt) + " s exceeds the critical step of " +
                           step.mechanism + " (" + format("%.3g", step.dt) + " s, " + step.formula +
                           "): an explicit run is unstable");
      }
    }
  }
  if (p.time.t_end > 0.0 && tension.gamma_actin > 0.0 && tension.actin_on_time >= p.time.t_end) {
    d.notes.push_back("the run ends at time.t_end = " + format("%.3g", p.time.t_end) +
                      " s, before the actin tension switches on at interface.actin_on_time = " +
                      format("%.3g", tension.actin_on_time) + " s: the late stage (Eq. 2-3) is not reached");
  }
  return d;
}

}  // namespace

DerivedPhysics derive_physics(const Parameters& p) {
  try {
    return derive_physics_of(p);
  } catch (const InputError&) {
    throw;
  } catch (const std::runtime_error& error) {
    // Every value was in range, yet together they describe nothing that can be built or solved.
    throw InputError(std::string("the parameters describe no scene that can be built: ") + error.what());
  }
}

}  // namespace cellspread
