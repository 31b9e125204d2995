#include "scene/derived_physics.hpp"

#include "adhesion/lennard_jones.hpp"
#include "adhesion/surface_energy_kernel.hpp"
#include "mesh/quality.hpp"
#include "scene/scene.hpp"
#include "solver/leapfrog_integrator.hpp"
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

/// The meshes' sizes and quality, and every term's critical step at t = 0, asked of the terms
/// themselves on the scene a run would build: the limits are the run's, computed by one formula
/// each (the term's). The integrator is made first: it tells each term which of its parts the
/// time scheme takes implicitly, whose limits then no longer bind.
template <int dim>
void summarise_scene(const Parameters& p, DerivedPhysics& d) {
  Scene<dim> scene = build_scene<dim>(p);
  const Mesh<dim>& cell = scene.state.bodies[0].reference;
  d.cell_mesh = {cell.element_count(), cell.node_count(), mesh_quality(cell)};
  if (scene.state.bodies.size() > 1) {
    const Mesh<dim>& substrate = scene.state.bodies[1].reference;
    d.substrate_mesh = BodySummary{substrate.element_count(), substrate.node_count(), mesh_quality(substrate)};
  }
  const LeapfrogIntegrator<dim> integrator(scene.state, scene.terms, integrator_options(p));
  std::vector<StepLimit> limits;
  for (const auto& term : scene.terms) {
    for (const StepLimit& limit : term->step_limits(scene.state)) {
      d.critical_steps.push_back({limit.mechanism, limit.dt, limit.formula});
      limits.push_back(limit);
    }
  }
  // A body's additive limits also as their sum, as the run counts them (binding_limit).
  std::vector<StepLimit> additive;
  for (const StepLimit& limit : limits) {
    if (limit.additive) additive.push_back(limit);
  }
  const StepLimit sum = binding_limit(additive);
  if (sum.mechanism.find('+') != std::string::npos) d.critical_steps.push_back({sum.mechanism, sum.dt, sum.formula});
}

}  // namespace

namespace {

/// The options beyond the paper fit the scene: the substrate's modulus profile (substrate/
/// modulus_profile.hpp) holds over the whole substrate, the contact friction is planar; InputError
/// naming the key otherwise.
void check_beyond_paper_options(const Parameters& p) {
  const SubstrateParams& s = p.substrate;
  if (p.adhesion.epsilon_follows_modulus && p.adhesion.local_gap && s.modulus_profile != "uniform") {
    throw InputError("adhesion.epsilon_follows_modulus: needs the surface-surface adhesion (adhesion.local_gap = false)");
  }
  if (p.interface.actin_asymmetry > 0.0 && p.mesh.axisymmetric()) {
    throw InputError("interface.actin_asymmetry: a polarised cell breaks the axisymmetric twin's symmetry; use "
                     "mesh.dim = 2 plane strain or 3");
  }
  if (p.interface.actin_turn_time > 0.0 && !(p.interface.actin_asymmetry > 0.0)) {
    throw InputError("interface.actin_turn_time: a turn changes the front of a polarised actin tension; set "
                     "interface.actin_asymmetry > 0 (or the turn time to 0, never)");
  }
  if (p.interface.contact_friction > 0.0 && p.mesh.axisymmetric()) {
    throw InputError("interface.contact_friction: not in the axisymmetric twin (the friction term's faces are planar, "
                     "not rings); use mesh.dim = 2 plane strain or 3");
  }
  if (!s.enabled || s.modulus_profile == "uniform") return;
  if (!s.modulus_profile_stiffness && !p.adhesion.epsilon_follows_modulus) {
    throw InputError("substrate.modulus_profile_stiffness = false: with adhesion.epsilon_follows_modulus = false too, "
                     "the profile " + s.modulus_profile + " changes nothing");
  }
  if (p.mesh.axisymmetric()) {
    throw InputError("substrate.modulus_profile = " + s.modulus_profile +
                     ": a profile along x breaks the axisymmetric scene's symmetry; use mesh.dim = 2 plane strain or 3");
  }
  if (s.modulus_axis == "y" && p.mesh.dim != 3) {
    throw InputError("substrate.modulus_axis = y: a plane-strain substrate has one horizontal axis, x");
  }
  if (s.modulus_profile == "step" && !(s.modulus_step_youngs > 0.0)) {
    throw InputError("substrate.modulus_step_youngs must be > 0 Pa with substrate.modulus_profile = step");
  }
  if (s.modulus_profile == "linear") {
    // The substrate reaches -R ... R along either horizontal axis (2D half-width, 3D radius).
    for (const double edge : {-s.radius, s.radius}) {
      const double modulus = s.youngs_modulus + s.modulus_gradient * (edge - s.modulus_origin);
      if (!(modulus > 0.0)) {
        throw InputError("substrate.modulus_gradient = " + format("%.4g", s.modulus_gradient) + " Pa/m makes E = " +
                         format("%.4g", modulus) + " Pa at the substrate's edge " + format("%.4g", edge) +
                         " m: E must stay > 0 over -substrate.radius ... substrate.radius");
      }
    }
  }
}

DerivedPhysics derive_physics_of(const Parameters& p) {
  check_beyond_paper_options(p);
  DerivedPhysics d;
  const InterfaceParams& tension = p.interface;
  const bool actin = tension.gamma_actin > 0.0;
  const int dim = p.mesh.dim;
  const int physical_dim = p.mesh.physical_dim();  // 3 in an axisymmetric scene

  // Adhesion between flat surfaces (Eq. 9-11).
  const FlatGapLaw law{p.adhesion.beta_cell, p.adhesion.beta_substrate,
                       LennardJones{p.adhesion.epsilon, p.adhesion.sigma0}};
  d.flat_gap_m = flat_equilibrium_gap(law);
  d.adhesion_work_J_per_m2 = flat_adhesion_work(law);
  d.peak_traction_Pa = flat_peak_traction(law);
  d.adhesion_stiffness_Pa_per_m = flat_stiffness_at_equilibrium(law);
  d.adhesion_work_cutoff_J_per_m2 =
      flat_adhesion_work_with_cutoff(law, p.adhesion.cutoff_sigma0 * p.adhesion.sigma0, physical_dim);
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
  d.laplace_pressure_Pa = (physical_dim - 1) * tension.gamma_cm / cell.radius;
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

  // Meshes and the terms' critical steps at t = 0.
  if (dim == 2) {
    summarise_scene<2>(p, d);
  } else {
    summarise_scene<3>(p, d);
  }
  auto& steps = d.critical_steps;
  const auto smallest = std::min_element(steps.begin(), steps.end(),
                                         [](const CriticalStep& a, const CriticalStep& b) { return a.dt < b.dt; });
  const double critical = smallest == steps.end() ? std::numeric_limits<double>::infinity() : smallest->dt;
  d.binding_mechanism = smallest == steps.end() || !std::isfinite(critical) ? "none" : smallest->mechanism;
  d.dt_used_s = p.time.dt > 0.0 ? p.time.dt : p.time.safety * critical;
  // A step that underflows to 0 (a density of 1e-300 kg/m^3) takes forever: the run refuses it.
  d.steps_to_end = d.dt_used_s > 0.0 ? p.time.t_end / d.dt_used_s : std::numeric_limits<double>::infinity();

  // Every way the set cannot hold.
  auto& warnings = d.warnings;
  if (!(p.time.dt > 0.0) && !std::isfinite(critical)) {
    warnings.push_back("no term limits the time step under time.scheme = \"" + p.time.scheme +
                       "\": set time.dt (a run refuses to start without it)");
  }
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

DerivedPhysics derive_physics(const Study& study) {
  try {
    return derive_physics(study.parameters);
  } catch (const InputError& error) {
    throw InputError(study.source + ": " + error.what());
  }
}

}  // namespace cellspread
