#include "params/schema.hpp"

#include "fem/face.hpp"
#include "substrate/substrate_laws.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace cellspread {

bool Range::contains(double value) const {
  if (std::isnan(value)) return false;
  const bool above = lower_open ? value > lower : value >= lower;
  const bool below = upper_open ? value < upper : value <= upper;
  return above && below;
}

namespace {

std::string format_number(double value) {
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", value);
  return buffer;
}

// Binders: one per value kind, each taking the section member and the field member, so the
// table below names every parameter once and cannot get its storage wrong.
template <class Section, class Field>
ParameterInfo bind_parameter(std::string name, ValueKind kind, Section Parameters::*section,
                   Field Section::*field, std::string unit, std::string equation,
                   Range range, std::string help) {
  ParameterInfo info;
  info.name = std::move(name);
  info.kind = kind;
  info.unit = std::move(unit);
  info.equation = std::move(equation);
  info.help = std::move(help);
  info.range = range;
  info.get = [section, field](const Parameters& p) -> ParameterValue {
    if constexpr (std::is_same_v<Field, int>) {
      return static_cast<long long>(p.*section.*field);
    } else {
      return p.*section.*field;
    }
  };
  info.set = [section, field](Parameters& p, const ParameterValue& value) {
    if constexpr (std::is_same_v<Field, int>) {
      p.*section.*field = static_cast<int>(std::get<long long>(value));
    } else {
      p.*section.*field = std::get<Field>(value);
    }
  };
  return info;
}

template <class Section>
ParameterInfo real(std::string name, double Section::*field, Section Parameters::*section,
                   std::string unit, std::string equation, Range range, std::string help) {
  return bind_parameter(std::move(name), ValueKind::Real, section, field, std::move(unit),
              std::move(equation), range, std::move(help));
}

template <class Section>
ParameterInfo integer(std::string name, int Section::*field, Section Parameters::*section,
                      Range range, std::string help) {
  return bind_parameter(std::move(name), ValueKind::Integer, section, field, "-", "", range,
              std::move(help));
}

template <class Section>
ParameterInfo boolean(std::string name, bool Section::*field, Section Parameters::*section,
                      std::string help) {
  return bind_parameter(std::move(name), ValueKind::Boolean, section, field, "-", "", Range::any(),
              std::move(help));
}

/// A string field restricted to `choices` (its default must be one of them).
template <class Section>
ParameterInfo text(std::string name, std::string Section::*field, Section Parameters::*section,
                   std::vector<std::string> choices, std::string help) {
  ParameterInfo info = bind_parameter(std::move(name), ValueKind::Text, section, field, "-", "", Range::any(),
                                      std::move(help));
  info.choices = std::move(choices);
  return info;
}

std::vector<ParameterInfo> build_schema() {
  using P = Parameters;
  const Range positive = Range::positive();
  const Range non_negative = Range::non_negative();
  // Lengths of a scene: from a nanometre to a metre. Beyond, the meshes' and the time steps'
  // arithmetic degenerates (a radius of 1e-300 m has no critical step; 1e300 m overflows its
  // volume), so such values are refused as input, not met as failures inside a run.
  const Range body_length = Range::closed(1e-9, 1.0);
  std::vector<ParameterInfo> s;

  // [cell]
  s.push_back(real("cell.density", &CellParams::density, &P::cell, "kg/m^3", "Eq. 4, 16", positive,
                   "cell mass density rho_c"));
  s.push_back(real("cell.viscosity", &CellParams::viscosity, &P::cell, "Pa s", "Eq. 25", positive,
                   "cell shear viscosity mu (stress 2 mu d)"));
  s.push_back(real("cell.bulk_modulus", &CellParams::bulk_modulus, &P::cell, "Pa", "Eq. 25",
                   positive, "cell bulk modulus kappa (stress kappa ln J)"));
  s.push_back(real("cell.radius", &CellParams::radius, &P::cell, "m", "Sec. 3.1", body_length,
                   "initial cell radius r; the paper's area unit is A0 = pi r^2"));
  s.push_back(real("cell.initial_gap", &CellParams::initial_gap, &P::cell, "m", "", Range::closed(0.0, 1.0),
                   "initial gap between the cell's lowest point and the substrate top"));
  s.push_back(real("cell.initial_aspect_ratio", &CellParams::initial_aspect_ratio, &P::cell, "-",
                   "", Range::closed(0.2, 5.0),
                   "initial vertical over horizontal semi-axis (1 = sphere or circle)"));
  s.push_back(real("cell.initial_shear_velocity", &CellParams::initial_shear_velocity, &P::cell, "m/s", "",
                   Range::any(), "initial shear flow v_x = U sin(pi (z - z_c) / c) that viscosity damps"));
  s.push_back(real("cell.hourglass_coefficient", &CellParams::hourglass_coefficient, &P::cell, "-", "",
                   Range::closed(0.0, 10.0), "viscous hourglass control of the one-point cell element"));

  // [nematic]
  s.push_back(boolean("nematic.enabled", &NematicParams::enabled, &P::nematic,
                      "evolve the director field and its stresses (Eq. 25-29)"));
  s.push_back(real("nematic.eta", &NematicParams::eta, &P::nematic, "N", "Eq. 25", non_negative,
                   "molecular-field constant eta, s = -eta lap(h)"));
  s.push_back(real("nematic.nu1", &NematicParams::nu1, &P::nematic, "-", "Eq. 26", non_negative,
                   "director coupling to the rate of deformation, -nu1 d h"));
  s.push_back(real("nematic.nu2", &NematicParams::nu2, &P::nematic, "-", "Eq. 26", non_negative,
                   "director coupling to the volume rate, -nu2 tr(l) h"));
  s.push_back(real("nematic.epsilon", &NematicParams::epsilon, &P::nematic, "m", "Eq. 28",
                   positive, "Landau-Ginzburg length epsilon of R(h) = (|h|^2 - 1)^2 / (4 eps^2)"));
  s.push_back(real("nematic.gamma", &NematicParams::gamma, &P::nematic, "m^2/s", "Eq. 26",
                   positive, "director elastic constant gamma (a diffusivity in SI)"));
  s.push_back(real("nematic.xi", &NematicParams::xi, &P::nematic, "Pa", "Eq. 25", Range::any(),
                   "active stress -xi h(x)h (positive: contractile sign as printed)"));
  s.push_back(real("nematic.lambda", &NematicParams::lambda, &P::nematic, "-", "Eq. 25",
                   non_negative, "flow-alignment coupling lambda/2 (h(x)s + s(x)h); not printed"));
  s.push_back(integer("nematic.max_substeps", &NematicParams::max_substeps, &P::nematic, Range::closed(1, 1024),
                      "most director substeps per step (1: the director diffusion limit binds dt)"));
  s.push_back(boolean("nematic.implicit_diffusion", &NematicParams::implicit_diffusion, &P::nematic,
                      "the director's diffusion backward Euler in one linear solve per step: no diffusion "
                      "limit on dt (needs nematic.max_substeps = 1)"));
  s.push_back(real("nematic.core_radius", &NematicParams::core_radius, &P::nematic, "m", "Eq. 45", non_negative,
                   "initial director (x - c) / max(|x - c|, r_c): a linear core of radius r_c in the radial "
                   "hedgehog (0: the unit hedgehog as printed, s0 = -eta h0 / r^2 unbounded at the centre)"));

  // [substrate]
  s.push_back(boolean("substrate.enabled", &SubstrateParams::enabled, &P::substrate,
                      "include the elastic substrate (false: a free drop)"));
  s.push_back(real("substrate.density", &SubstrateParams::density, &P::substrate, "kg/m^3",
                   "Eq. 4, 16", positive, "substrate mass density rho_s"));
  s.push_back(real("substrate.youngs_modulus", &SubstrateParams::youngs_modulus, &P::substrate,
                   "Pa", "Eq. 47-48", positive, "substrate Young's modulus E"));
  s.push_back(real("substrate.poisson_ratio", &SubstrateParams::poisson_ratio, &P::substrate, "-",
                   "Eq. 47-48", Range::open(-1.0, 0.5), "substrate Poisson's ratio nu"));
  s.push_back(real("substrate.radius", &SubstrateParams::radius, &P::substrate, "m", "Sec. 3.1",
                   body_length, "substrate cylinder radius R (2D: half-width)"));
  s.push_back(real("substrate.thickness", &SubstrateParams::thickness, &P::substrate, "m",
                   "Sec. 3.1", body_length, "substrate thickness H; its bottom is fixed"));
  s.push_back(real("substrate.initial_compression", &SubstrateParams::initial_compression, &P::substrate,
                   "-", "", Range{-0.5, 0.5, false, false},
                   "initial vertical displacement -c z, released at t = 0 (a vibration demo)"));
  s.push_back(text("substrate.side_support", &SubstrateParams::side_support, &P::substrate, {"roller", "free"},
                   "side wall r = R: roller (horizontal displacement held, the layer continues beyond R) or "
                   "free (a free rim, which the top's tension pulls inward)"));
  // The substrate's laws, their names and help from their one table (substrate/substrate_laws.hpp).
  std::vector<std::string> laws;
  std::string law_help = "strain energy law:";
  for (std::size_t i = 0; i < kSubstrateLawCount; ++i) {
    laws.emplace_back(substrate_law_names()[i]);
    law_help += std::string(i == 0 ? " " : "; ") + laws.back() + ", " + std::string(substrate_law_descriptions()[i]);
  }
  s.push_back(text("substrate.material", &SubstrateParams::material, &P::substrate, laws, law_help));
  s.push_back(real("substrate.surface_lame_lambda", &SubstrateParams::surface_lame_lambda, &P::substrate, "N/m",
                   "Eq. 35-37", non_negative,
                   "surface Lame constant lambda^S of the top's Gurtin-Murdoch elasticity, N/m (not printed; 0 = off)"));
  s.push_back(real("substrate.surface_lame_mu", &SubstrateParams::surface_lame_mu, &P::substrate, "N/m",
                   "Eq. 35-37", non_negative,
                   "surface Lame constant mu^S of the top's Gurtin-Murdoch elasticity, N/m (not printed; 0 = off)"));
  s.push_back(text("substrate.modulus_profile", &SubstrateParams::modulus_profile, &P::substrate,
                   {"uniform", "linear", "step"},
                   "Young's modulus along modulus_axis (not in the paper): uniform E; linear E + G (x - x_0); step E "
                   "below x_0, modulus_step_youngs from it (nu uniform; plane strain and 3D)"));
  s.push_back(real("substrate.modulus_gradient", &SubstrateParams::modulus_gradient, &P::substrate, "Pa/m", "",
                   Range::any(), "G = dE/dx of the linear modulus profile (E must stay > 0 over the substrate)"));
  s.push_back(real("substrate.modulus_step_youngs", &SubstrateParams::modulus_step_youngs, &P::substrate, "Pa", "",
                   non_negative, "Young's modulus beyond the step of the step profile, x >= x_0 (> 0 with it)"));
  s.push_back(real("substrate.modulus_origin", &SubstrateParams::modulus_origin, &P::substrate, "m", "",
                   Range::closed(-1.0, 1.0), "x_0: where the linear profile equals youngs_modulus and where the step lies "
                   "(the cell's axis is at 0)"));
  s.push_back(text("substrate.modulus_axis", &SubstrateParams::modulus_axis, &P::substrate, {"x", "y"},
                   "the modulus profile's horizontal axis (y: 3D only)"));
  s.push_back(boolean("substrate.modulus_profile_stiffness", &SubstrateParams::modulus_profile_stiffness,
                      &P::substrate, "the modulus profile scales the bulk's stiffness; false: the bulk stays at "
                      "youngs_modulus and the profile shapes the adhesion's eps alone (adhesion.epsilon_follows_modulus)"));

  // [interface]
  s.push_back(boolean("interface.enabled", &InterfaceParams::enabled, &P::interface,
                      "include the surface and interface tensions (Eq. 13, 24, 32-42)"));
  s.push_back(real("interface.gamma_cm", &InterfaceParams::gamma_cm, &P::interface, "N/m",
                   "Eq. 1-3, 24", positive, "cell / extracellular medium tension"));
  s.push_back(real("interface.gamma_cs", &InterfaceParams::gamma_cs, &P::interface, "N/m",
                   "Eq. 1-3, 24", positive, "cell / substrate tension"));
  s.push_back(real("interface.gamma_ms", &InterfaceParams::gamma_ms, &P::interface, "N/m",
                   "Eq. 1-3, 24, 37", positive, "medium / substrate tension"));
  s.push_back(real("interface.gamma_actin", &InterfaceParams::gamma_actin, &P::interface, "N/m",
                   "Eq. 2-3", non_negative, "actin tension at the moving contact line"));
  s.push_back(real("interface.actin_on_time", &InterfaceParams::actin_on_time, &P::interface,
                   "s", "Sec. 3.1", non_negative, "time the actin tension turns on (0.40 t0)"));
  s.push_back(real("interface.theta_young_deg", &InterfaceParams::theta_young_deg, &P::interface, "deg",
                   "Eq. 1", Range{0.0, 180.0, false, true},
                   "if > 0, derive gamma_ms for this effective angle (adhesion work counted)"));
  s.push_back(real("interface.contact_gap_sigma0", &InterfaceParams::contact_gap_sigma0, &P::interface, "-", "",
                   positive, "faces within this many sigma0 of the substrate are in contact"));
  s.push_back(real("interface.contact_transition_sigma0", &InterfaceParams::contact_transition_sigma0,
                   &P::interface, "-", "", positive, "width of the smooth contact-to-free transition, x sigma0"));
  s.push_back(integer("interface.quadrature_order", &InterfaceParams::quadrature_order, &P::interface,
                      Range::closed(1, 4), "Gauss points per face direction for the tensions"));
  s.push_back(real("interface.surface_viscosity", &InterfaceParams::surface_viscosity, &P::interface, "Pa s m",
                   "Eq. 33", non_negative,
                   "surface viscosity mu_S of the cell's outer surface, Pa s m = N s/m (not printed; 0 = off)"));
  s.push_back(real("interface.actin_asymmetry", &InterfaceParams::actin_asymmetry, &P::interface, "-", "Eq. 2-3",
                   Range::closed(0.0, 1.0), "front-rear asymmetry a of the actin tension, gamma_actin (1 + a cos(phi - "
                   "phi_p)) on the contact line, its frame following the cell's footprint (not in the paper; 0 = uniform)"));
  s.push_back(real("interface.actin_polarity_deg", &InterfaceParams::actin_polarity_deg, &P::interface, "deg", "",
                   Range::closed(-360.0, 360.0), "phi_p: the direction of the actin tension's front, from +x toward +y "
                   "(plane strain: cos phi_p counts, 0 puts the front at +x)"));
  s.push_back(real("interface.actin_turn_time", &InterfaceParams::actin_turn_time, &P::interface, "s", "",
                   non_negative, "a turning cell: from this time the actin tension's front points along "
                   "actin_turn_polarity_deg (not in the paper; 0 = never)"));
  s.push_back(real("interface.actin_turn_polarity_deg", &InterfaceParams::actin_turn_polarity_deg, &P::interface,
                   "deg", "", Range::closed(-360.0, 360.0),
                   "the direction of the actin tension's front after actin_turn_time, from +x toward +y"));
  s.push_back(real("interface.contact_friction", &InterfaceParams::contact_friction, &P::interface, "Pa s/m", "",
                   non_negative, "tangential friction zeta between the cell's contact faces and the substrate's top, "
                   "traction -zeta w (v_cell - v_substrate) (not in the paper: frictionless; 0 = off)"));

  // [adhesion]
  s.push_back(real("adhesion.beta_cell", &AdhesionParams::beta_cell, &P::adhesion, "1/m^3",
                   "Eq. 7-12", positive, "particle density beta_c of the cell"));
  s.push_back(real("adhesion.beta_substrate", &AdhesionParams::beta_substrate, &P::adhesion,
                   "1/m^3", "Eq. 7-12", positive, "particle density beta_s of the substrate"));
  s.push_back(real("adhesion.epsilon", &AdhesionParams::epsilon, &P::adhesion, "J", "Eq. 6, 11",
                   positive, "Lennard-Jones potential well epsilon"));
  s.push_back(real("adhesion.sigma0", &AdhesionParams::sigma0, &P::adhesion, "m", "Eq. 6, 11",
                   Range::closed(1e-12, 1e-3), "Lennard-Jones steady-state distance sigma_0"));
  s.push_back(boolean("adhesion.enabled", &AdhesionParams::enabled, &P::adhesion,
                      "include the cell-substrate adhesion (Eq. 9-12)"));
  s.push_back(real("adhesion.cutoff_sigma0", &AdhesionParams::cutoff_sigma0, &P::adhesion, "-", "",
                   Range{1.0, 50.0, false, false}, "pair cutoff in multiples of sigma0"));
  s.push_back(real("adhesion.skin_sigma0", &AdhesionParams::skin_sigma0, &P::adhesion, "-", "",
                   Range{0.0, 10.0, true, false}, "neighbour-list skin in multiples of sigma0"));
  s.push_back(integer("adhesion.quadrature_order", &AdhesionParams::quadrature_order, &P::adhesion,
                      Range::closed(1, kMaxFaceQuadratureOrder),
                      "Gauss points per face direction for the adhesion (higher orders lower its sliding corrugation)"));
  s.push_back(boolean("adhesion.local_gap", &AdhesionParams::local_gap, &P::adhesion,
                      "the substrate as a flat half-space below each cell point (one foot per point) instead of "
                      "the surface-surface double integral over point pairs (Eq. 9-12); for substrates flat to sigma0"));
  s.push_back(real("adhesion.far_field_sigma0", &AdhesionParams::far_field_sigma0, &P::adhesion, "-", "",
                   non_negative, "face pairs whose centres are farther apart than 1.25 x this (x sigma0) interact "
                   "through centres and total area vectors (blended from 1 x); 0 = off"));
  s.push_back(boolean("adhesion.epsilon_follows_modulus", &AdhesionParams::epsilon_follows_modulus, &P::adhesion,
                      "the well depth follows substrate.modulus_profile, eps(x) = epsilon E(x) / substrate.youngs_modulus "
                      "per substrate face (Eq. 49-51's eps proportional to E; not in the paper as a field)"));

  // [time]
  s.push_back(real("time.dt", &TimeParams::dt, &P::time, "s", "Sec. 3.1", non_negative,
                   "fixed time step; 0 = safety x smallest critical step"));
  s.push_back(real("time.t_end", &TimeParams::t_end, &P::time, "s", "Sec. 3.1", non_negative,
                   "end time (the paper runs t0 = 20 us); 0 = write the initial state only"));
  s.push_back(real("time.safety", &TimeParams::safety, &P::time, "-", "", Range{0.0, 1.0, true, false},
                   "fraction of the smallest critical step used when time.dt = 0"));
  s.push_back(boolean("time.allow_unstable", &TimeParams::allow_unstable, &P::time,
                      "accept a fixed dt above a critical step (for stability studies)"));
  // The time schemes, their names and help from their one table (params/time_scheme.hpp).
  std::vector<std::string> schemes;
  std::string scheme_help = "which parts leave the explicit leapfrog for the implicit kick (conjugate gradients):";
  for (const TimeScheme& scheme : kTimeSchemes) {
    schemes.emplace_back(scheme.name);
    scheme_help += std::string(schemes.size() == 1 ? " " : "; ") + schemes.back() + ", " + std::string(scheme.help);
  }
  s.push_back(text("time.scheme", &TimeParams::scheme, &P::time, schemes, scheme_help));
  s.push_back(real("time.implicit_tolerance", &TimeParams::implicit_tolerance, &P::time, "-", "",
                   Range{0.0, 1e-2, true, false},
                   "relative residual at which the implicit kick's conjugate gradients stop"));
  s.push_back(text("time.implicit_preconditioner", &TimeParams::implicit_preconditioner, &P::time,
                   {"diagonal", "nodal_block"},
                   "with an imex scheme: the implicit kick's preconditioner, diagonal (Jacobi) or "
                   "nodal_block (each node's dim x dim block inverted; fewer iterations where elements are turned "
                   "against the axes)"));

  // [output]
  s.push_back(real("output.snapshot_interval", &OutputParams::snapshot_interval, &P::output, "s",
                   "", positive, "time between snapshots"));
  {
    ParameterInfo times = bind_parameter("output.snapshot_times", ValueKind::RealList, &P::output,
                               &OutputParams::snapshot_times, "s", "Fig. 7", non_negative,
                               "extra snapshot instants, e.g. [0.8e-6, 1.6e-6]");
    s.push_back(std::move(times));
  }
  s.push_back(integer("output.series_every_steps", &OutputParams::series_every_steps, &P::output,
                      Range::closed(1, 1e9), "steps between rows of the time series"));
  s.push_back(integer("output.checkpoint_every_steps", &OutputParams::checkpoint_every_steps, &P::output,
                      Range::closed(0, 1e9),
                      "steps between checkpoints (DIR/checkpoint.h5, cellspread run --resume DIR); 0 = off"));
  s.push_back(real("output.checkpoint_interval_s", &OutputParams::checkpoint_interval_s, &P::output, "s", "",
                   non_negative, "wall-clock time between checkpoints; 0 = off (SIGINT/SIGTERM always write one)"));

  // [mesh]
  s.push_back(integer("mesh.dim", &MeshParams::dim, &P::mesh, Range::closed(2, 3),
                      "2 = quad4 plane strain, 3 = hex8"));
  s.push_back(text("mesh.geometry", &MeshParams::geometry, &P::mesh, {"cartesian", "axisymmetric"},
                   "cartesian: the bodies as meshed (2D: plane strain per metre of depth); axisymmetric (mesh.dim = 2): "
                   "the 2D mesh is the meridional half-plane (r, z), r >= 0, revolved about r = 0"));
  s.push_back(integer("mesh.refinement", &MeshParams::refinement, &P::mesh, Range::closed(1, 16),
                      "k: every element count of [mesh] times k (each element cut into k^dim; h / k everywhere)"));
  s.push_back(integer("mesh.cell_core_cells", &MeshParams::cell_core_cells, &P::mesh,
                      Range::closed(1, 200), "n: the cell's inner block is n^dim elements (paper: 10)"));
  s.push_back(integer("mesh.cell_shell_layers", &MeshParams::cell_shell_layers, &P::mesh,
                      Range::closed(1, 100), "L: shell layers around the inner block (paper: 5)"));
  s.push_back(real("mesh.cell_core_fraction", &MeshParams::cell_core_fraction, &P::mesh, "-", "",
                   Range::open(0.05, 0.57),
                   "inner block half-width over the cell radius (sets the smallest element)"));
  s.push_back(real("mesh.cell_shell_grading", &MeshParams::cell_shell_grading, &P::mesh, "-", "",
                   Range::closed(0.1, 10.0), "outermost over innermost shell layer thickness"));
  s.push_back(integer("mesh.substrate_core_cells", &MeshParams::substrate_core_cells, &P::mesh,
                      Range::closed(1, 400), "m: substrate core square m x m per layer (paper: 18)"));
  s.push_back(integer("mesh.substrate_ring_layers", &MeshParams::substrate_ring_layers, &P::mesh,
                      Range::closed(1, 200), "K: substrate ring layers (paper: 9)"));
  s.push_back(integer("mesh.substrate_layers", &MeshParams::substrate_layers, &P::mesh,
                      Range::closed(1, 100), "T: substrate element layers through the thickness (paper: 3)"));
  s.push_back(real("mesh.substrate_core_fraction", &MeshParams::substrate_core_fraction, &P::mesh,
                   "-", "", Range::open(0.05, 0.7), "substrate core square half-width over its radius"));
  s.push_back(real("mesh.substrate_ring_grading", &MeshParams::substrate_ring_grading, &P::mesh,
                   "-", "", Range::closed(0.1, 10.0), "outermost over innermost ring thickness"));
  s.push_back(integer("mesh.cell_smoothing_every_steps", &MeshParams::cell_smoothing_every_steps, &P::mesh,
                      Range::closed(0, 1e9),
                      "steps between rezones (smoothing) of the cell's interior nodes; 0 = off, Lagrangian"));
  s.push_back(real("mesh.cell_smoothing_interval", &MeshParams::cell_smoothing_interval, &P::mesh, "s", "",
                   Range::closed(0.0, 1.0),
                   "time between rezones of the cell's interior nodes (a rezone after each step crossing a multiple); "
                   "0 = count steps (mesh.cell_smoothing_every_steps) instead"));
  s.push_back(real("mesh.cell_smoothing_weight", &MeshParams::cell_smoothing_weight, &P::mesh, "-", "",
                   Range::closed(0.0, 1.0),
                   "fraction of the way each interior cell node moves to its smoothing target per rezone"));
  s.push_back(text("mesh.cell_smoothing_target", &MeshParams::cell_smoothing_target, &P::mesh,
                   {"neighbour_mean", "reference_shape", "reference_shape_repair"},
                   "rezone target: neighbour_mean (Laplacian, undoes the mesh grading) or reference_shape "
                   "(keeps the graded reference and affine maps of it) or reference_shape_repair (reference_shape, "
                   "neighbour_mean at nodes of elements with scaled Jacobian < 0.35)"));
  s.push_back(boolean("mesh.cell_smoothing_contact_patch", &MeshParams::cell_smoothing_contact_patch, &P::mesh,
                      "the rezone also evens out the nodes of the flat contact patch, within its plane"));
  return s;
}

// Levenshtein distance: small strings, so the plain two-row dynamic programme is enough.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> previous(b.size() + 1), current(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) previous[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    current[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t substitution = previous[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      current[j] = std::min({previous[j] + 1, current[j - 1] + 1, substitution});
    }
    std::swap(previous, current);
  }
  return previous[b.size()];
}

}  // namespace

std::string Range::describe() const {
  std::string text(1, lower_open ? '(' : '[');
  text.append(format_number(lower)).append(", ").append(format_number(upper));
  text.push_back(upper_open ? ')' : ']');
  return text;
}

std::string describe_choices(const std::vector<std::string>& choices) {
  std::string text = "{";
  for (std::size_t i = 0; i < choices.size(); ++i) text += (i ? ", " : "") + choices[i];
  return text + "}";
}

const std::vector<ParameterInfo>& parameter_schema() {
  static const std::vector<ParameterInfo> schema = build_schema();
  return schema;
}

const ParameterInfo* find_parameter(const std::string& name) {
  for (const ParameterInfo& info : parameter_schema()) {
    if (info.name == name) return &info;
  }
  return nullptr;
}

const std::vector<LegacySwitch>& legacy_switches() {
  static const std::vector<LegacySwitch> switches = {
      {"time.implicit_viscosity", &TimeSchemeSwitches::implicit_viscosity},
      {"time.implicit_bulk", &TimeSchemeSwitches::implicit_bulk},
      {"time.implicit_substrate_bulk", &TimeSchemeSwitches::implicit_substrate_bulk},
      {"time.implicit_extrapolation", &TimeSchemeSwitches::implicit_extrapolation},
      {"time.damped_capillary_limit", &TimeSchemeSwitches::damped_capillary_limit},
  };
  return switches;
}

const LegacySwitch* find_legacy_switch(const std::string& name) {
  for (const LegacySwitch& legacy : legacy_switches()) {
    if (legacy.name == name) return &legacy;
  }
  return nullptr;
}

const std::vector<std::string>& parameter_sections() {
  static const std::vector<std::string> sections = [] {
    std::vector<std::string> names;
    for (const ParameterInfo& info : parameter_schema()) {
      if (std::find(names.begin(), names.end(), info.section()) == names.end()) {
        names.push_back(info.section());
      }
    }
    return names;
  }();
  return sections;
}

std::optional<std::string> nearest_name(const std::string& name,
                                        const std::vector<std::string>& candidates) {
  std::optional<std::string> best;
  std::size_t best_distance = 0;
  for (const std::string& candidate : candidates) {
    const std::size_t distance = edit_distance(name, candidate);
    if (!best || distance < best_distance) {
      best = candidate;
      best_distance = distance;
    }
  }
  // A typo changes a few characters; beyond a third of the name it is another word.
  if (best && best_distance <= std::max<std::size_t>(2, name.size() / 3)) return best;
  return std::nullopt;
}

std::string format_value(const ParameterValue& value) {
  struct Formatter {
    std::string operator()(double v) const { return format_number(v); }
    std::string operator()(long long v) const { return std::to_string(v); }
    std::string operator()(bool v) const { return v ? "true" : "false"; }
    std::string operator()(const std::string& v) const { return "\"" + v + "\""; }
    std::string operator()(const std::vector<double>& v) const {
      std::string text = "[";
      for (std::size_t i = 0; i < v.size(); ++i) text += (i ? ", " : "") + format_number(v[i]);
      return text + "]";
    }
  };
  return std::visit(Formatter{}, value);
}

std::string kind_name(ValueKind kind) {
  switch (kind) {
    case ValueKind::Real: return "a real number";
    case ValueKind::Integer: return "an integer";
    case ValueKind::Boolean: return "true or false";
    case ValueKind::Text: return "a string";
    case ValueKind::RealList: return "a list of real numbers";
  }
  return "a value";
}

}  // namespace cellspread
