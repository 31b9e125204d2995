#pragma once
// The model's parameters, one struct per concern, SI units throughout. Defaults are the
// values printed in Fan & Li, Sec. 3.1 (see studies/presets/paper-as-printed.toml); where the
// paper prints none, the default says so. Every field is bound to the study file and to
// `--set section.key=value` in exactly one place: params/schema.cpp, which also holds the
// unit, range and equation number shown by `cellspread params --describe`.

#include "params/time_scheme.hpp"

#include <string>
#include <vector>

namespace cellspread {

/// [cell] The cell: an active nematic droplet (Eq. 25-29), initially a sphere (Sec. 3.1).
struct CellParams {
  double density = 1.0e3;            ///< rho_c, kg/m^3 (Eq. 4, 16)
  double viscosity = 1.0e-2;         ///< mu, Pa s (Eq. 25, 2 mu d)
  double bulk_modulus = 2.2e8;       ///< kappa, Pa (Eq. 25, kappa ln J)
  double radius = 5.0e-6;            ///< r, m (Sec. 3.1); A0 = pi r^2 is the paper's area unit
  double initial_gap = 1.0e-6;       ///< gap between the cell's lowest point and the substrate top, m
  double initial_aspect_ratio = 1.0; ///< vertical over horizontal semi-axis of the initial shape
  double initial_shear_velocity = 0.0; ///< amplitude U of v_x = U sin(pi (z - z_c) / c), m/s
  double hourglass_coefficient = 0.1;  ///< viscous hourglass control c_hg of the one-point cell element, -
};

/// [nematic] The director field h of the cell (Eq. 25-29). The paper prints these without
/// units; they are read as SI with h dimensionless (see reference/calibration.md).
struct NematicParams {
  bool enabled = true;       ///< evolve the director field (Eq. 26) and its stresses (Eq. 25)
  double eta = 5.0e-8;       ///< eta, N: molecular field s = -eta lap(h) (Eq. 25)
  double nu1 = 2.0;          ///< nu_1, -: coupling to the rate of deformation (Eq. 26)
  double nu2 = 2.0;          ///< nu_2, -: coupling to the volume rate tr(l) (Eq. 26)
  double epsilon = 1.0e-4;   ///< epsilon, m: Landau-Ginzburg length (Eq. 28)
  double gamma = 1.0e-4;     ///< gamma, m^2/s: director elastic constant (Eq. 26)
  double xi = 1.0e-5;        ///< xi, Pa: active stress -xi h(x)h (Eq. 25)
  double lambda = 1.0;       ///< lambda, -: flow-alignment coupling (Eq. 25); not printed
  /// Most director substeps per mechanical step (1: none). Above 1 the director's explicit
  /// diffusion limit no longer binds dt: each step takes as many substeps as that limit asks
  /// (cell/nematic_term.hpp), at most this many while dt stays below the limit it reports.
  int max_substeps = 1;
  /// The director's diffusion backward Euler, one linear solve per step (nematic_term.hpp):
  /// no diffusion limit on dt and no substeps (needs max_substeps = 1). Off: explicit.
  bool implicit_diffusion = false;
  /// r_c, m: the initial director h0 = (x - c) / max(|x - c|, r_c) about the cell's centre c, a
  /// linear core of radius r_c inside the paper's unit hedgehog (Sec. 2.4). 0: the hedgehog as
  /// printed, whose molecular field s0 = -(dim - 1) eta h0 / r^2 (Eq. 45) grows at the nodes
  /// nearest the centre as the mesh is refined (~2e7 Pa at r = 0.07 um against the bulk modulus
  /// 1.7e6 Pa); inside the core s0 = 0 (a linear field has no Laplacian), outside it is Eq. 45
  /// unchanged, so |s0| <= (dim - 1) eta / r_c^2 on every mesh.
  double core_radius = 0.0;
};

/// [substrate] The extracellular matrix: a St. Venant-Kirchhoff cylinder, bottom fixed.
struct SubstrateParams {
  bool enabled = true;            ///< false: a free drop with no substrate
  double density = 1.0e3;         ///< rho_s, kg/m^3 (Eq. 4, 16)
  double youngs_modulus = 2.2e5;  ///< E, Pa (Eq. 47-48)
  double poisson_ratio = 0.493;   ///< nu, - (Eq. 47-48)
  double radius = 20.0e-6;        ///< R, m (Sec. 3.1)
  double thickness = 4.75e-6;     ///< H, m (Sec. 3.1)
  double initial_compression = 0.0;  ///< initial vertical displacement -c z (released at t = 0), -
  /// The truncated substrate's side wall (r = R; x = +-R in 2D): "roller" holds its horizontal
  /// displacement (the layer goes on beyond R: the top's tension gamma_ms, pulling inward at a
  /// free rim with the line force gamma_ms, is carried by the layer beyond), "free" leaves it
  /// free (the rim then moves inward by ~ gamma_ms / E x R / H: 3.4 um at E = 40 kPa).
  std::string side_support = "roller";
  /// Strain energy law: "st_venant_kirchhoff" (Eq. 30-31, the paper's) or "neo_hookean" (the
  /// same lambda, mu; no compressive limit point, see substrate/svk_law.hpp).
  std::string material = "st_venant_kirchhoff";
  /// Surface Lame constants lambda^S, mu^S of the top's Gurtin-Murdoch elasticity, N/m
  /// (Eq. 35-37); not printed, so 0 (off). Non-zero adds substrate/surface_elasticity_term.hpp.
  double surface_lame_lambda = 0.0;
  double surface_lame_mu = 0.0;
  /// Young's modulus as a field along one horizontal axis (substrate/modulus_profile.hpp; not in
  /// the paper): "uniform" (E everywhere), "linear" (E + G (x_a - x_0)), "step" (E for x_a < x_0,
  /// modulus_step_youngs beyond). nu stays uniform. Plane strain and 3D only.
  std::string modulus_profile = "uniform";
  double modulus_gradient = 0.0;     ///< G of the linear profile, Pa/m
  double modulus_step_youngs = 0.0;  ///< E beyond the step, Pa (0: the step needs it set)
  double modulus_origin = 0.0;       ///< x_0: where the linear profile is E and the step lies, m
  std::string modulus_axis = "x";    ///< the profile's axis: "x", or "y" (3D)
  /// The profile scales the bulk's stiffness (true). false: the bulk stays at youngs_modulus and
  /// the profile shapes the adhesion's eps alone (adhesion.epsilon_follows_modulus): the
  /// adhesion-alone factor of a durotaxis split.
  bool modulus_profile_stiffness = true;
};

/// [interface] Surface and interface tensions (Eq. 1-3, 13, 24, 32-42).
struct InterfaceParams {
  bool enabled = true;           ///< include surface and interface tensions
  double gamma_cm = 7.28e-2;     ///< cell / medium tension, N/m
  double gamma_cs = 1.35e-2;     ///< cell / substrate tension, N/m
  double gamma_ms = 9.85e-1;     ///< medium / substrate tension, N/m (as printed)
  double gamma_actin = 6.3e-2;   ///< actin tension at the moving contact line, N/m (Eq. 2-3)
  double actin_on_time = 8.0e-6; ///< time the actin tension turns on, s (0.40 t0, Fig. 9)
  /// If > 0: derive gamma_ms so that the model's effective equilibrium angle (adhesion work
  /// counted, reference/calibration.md) is this one, deg; 0: take gamma_ms as given.
  double theta_young_deg = 0.0;
  double contact_gap_sigma0 = 0.8;        ///< faces closer than this x sigma0 to the substrate are in contact, -
  /// Width of the smooth contact-to-free transition, x sigma0, -. 1.5: on the 2D droplet a band
  /// of 0.4 or 1.0 sigma0 inverts the contact-line element (at 0.5 and 4.9 us), 1.5 does not.
  double contact_transition_sigma0 = 1.5;
  int quadrature_order = 2;               ///< Gauss points per face direction for the tensions
  /// Surface viscosity mu_S of the cell's outer surface, Pa s m = N s/m (Eq. 33); not printed,
  /// so 0 (off). Non-zero adds substrate/surface_elasticity_term.hpp.
  double surface_viscosity = 0.0;
  /// Front-rear asymmetry a of the actin tension, in [0, 1] (not in the paper; 0: uniform):
  /// gamma_actin (1 + a cos(phi - phi_p)) on the contact line, a field on the substrate's material
  /// whose frame follows the cell's footprint (interfaces/tension_term.hpp).
  double actin_asymmetry = 0.0;
  double actin_polarity_deg = 0.0;  ///< phi_p, the front's direction, deg from +x toward +y (2D: 0 or 180)
  /// A turning cell: from this time, s, the front points along actin_turn_polarity_deg; 0 = never.
  double actin_turn_time = 0.0;
  double actin_turn_polarity_deg = 0.0;  ///< the front's direction after the turn, deg, as actin_polarity_deg
  /// Tangential friction between the cell's contact faces and the substrate's top, Pa s/m
  /// (interfaces/contact_friction_term.hpp; not in the paper, whose contact is frictionless);
  /// 0 = off.
  double contact_friction = 0.0;
};

/// [adhesion] Coarse-grained Lennard-Jones adhesion in surface-surface form (Eq. 6-12).
struct AdhesionParams {
  double beta_cell = 3.3e28;       ///< beta_c, particle density of the cell, 1/m^3 (Eq. 7-12)
  double beta_substrate = 3.3e28;  ///< beta_s, particle density of the substrate, 1/m^3
  double epsilon = 5.0e-16;        ///< epsilon, potential well, J (Eq. 6, 11)
  double sigma0 = 1.0e-6;          ///< sigma_0, steady-state distance, m (Eq. 6, 11)
  bool enabled = true;             ///< include the cell-substrate adhesion
  double cutoff_sigma0 = 5.0;      ///< pair cutoff, x sigma0 (the flat work of adhesion then lacks 7.0 percent in 3D), -
  double skin_sigma0 = 0.5;        ///< neighbour-list skin, x sigma0, -
  int quadrature_order = 2;        ///< Gauss points per face direction for the adhesion
  /// The substrate as a local flat half-space below each cell point (one foot search per
  /// point, core/adhesion/local_gap_adhesion.hpp) instead of the surface-surface double
  /// integral over all point pairs within the cutoff (core/adhesion/adhesion_term.hpp).
  bool local_gap = false;
  /// Far field of the surface-surface form: face pairs whose centres are more than 1.25 x this
  /// apart (x sigma0) interact through their centres and total area vectors, one kernel
  /// evaluation instead of order^4, blended smoothly from 1 x (core/adhesion/adhesion_term.hpp);
  /// 0 = off, -
  double far_field_sigma0 = 0.0;
  /// The well depth follows the substrate's modulus profile, eps(x) = epsilon E(x) /
  /// substrate.youngs_modulus per substrate face (the paper's assumption behind Eq. 49-51: eps
  /// proportional to E, 2e-16 / 5e-16 / 1e-15 J on 40 / 100 / 200 kPa); false: uniform epsilon.
  /// The surface-surface adhesion only.
  bool epsilon_follows_modulus = false;
};

/// [time] Explicit time integration.
struct TimeParams {
  double dt = 1.25e-10;          ///< fixed step, s; 0 = automatic (safety x smallest critical step)
  double t_end = 2.0e-5;         ///< end time, s (t0 = 20 us as printed); 0 = write the initial state only
  double safety = 0.5;           ///< fraction of the smallest critical step used when dt = 0
  bool allow_unstable = false;   ///< accept a fixed dt above a critical step (stability studies)
  /// Which parts leave the explicit leapfrog for the implicit kick: one of the tested schemes
  /// of params/time_scheme.hpp ("explicit", "imex", ..., "fast").
  std::string scheme = "explicit";
  double implicit_tolerance = 1e-9;  ///< relative residual at which the implicit kick's iterations stop, -
  /// The implicit kick's preconditioner: "diagonal" (Jacobi: the diagonal of M + k (C + w_K K))
  /// or "nodal_block" (each node's dim x dim block of it inverted: fem/nodal_block.hpp). The
  /// same solution to the tolerance; results move within implicit_tolerance.
  std::string implicit_preconditioner = "diagonal";

  /// The scheme's switches (all off for a name outside the table, which the schema refuses).
  TimeSchemeSwitches switches() const {
    const TimeScheme* found = find_time_scheme(scheme);
    return found ? found->switches : TimeSchemeSwitches{};
  }
};

/// [output] What a run writes.
struct OutputParams {
  double snapshot_interval = 1.6e-6;  ///< time between snapshots, s
  std::vector<double> snapshot_times; ///< extra snapshot instants, s (e.g. the Fig. 7 instants)
  int series_every_steps = 100;       ///< steps between rows of the time series
  /// A checkpoint (DIR/checkpoint.h5, for `cellspread run --resume DIR`) every N steps; 0 = off.
  int checkpoint_every_steps = 0;
  /// A checkpoint after this much wall-clock time since the last one, s; 0 = off.
  double checkpoint_interval_s = 600.0;
};

/// [mesh] The paper's meshes (Sec. 3.1): a cube-sphere cell and an O-grid cylinder substrate.
struct MeshParams {
  int dim = 3;                        ///< 2 (quad4 plane strain) or 3 (hex8)
  /// "cartesian": the bodies as meshed (3D, or a 2D plane-strain section per metre of depth);
  /// "axisymmetric" (dim = 2 only): the 2D mesh is the meridional half-plane (r, z), r >= 0, of
  /// the cell and substrate revolved about the axis r = 0 (a sphere on a disc, no swirl).
  std::string geometry = "cartesian";
  bool axisymmetric() const { return geometry == "axisymmetric"; }
  /// The dimension of the physics: 3 for an axisymmetric 2D mesh (its kernels, flat-gap law and
  /// Laplace pressure are those of 3D), else dim.
  int physical_dim() const { return axisymmetric() ? 3 : dim; }
  /// k: every element count below multiplied by k (cell core cells and shell layers, substrate
  /// core cells, ring layers and layers), each element cut into k^dim: the refinement series of
  /// a mesh convergence study (h / k everywhere, the contact zone with it).
  int refinement = 1;
  int cell_core_cells = 10;           ///< n: the cell's inner block is n^dim elements
  int cell_shell_layers = 5;          ///< L: shell layers from the inner block to the sphere
  double cell_core_fraction = 0.358;  ///< inner block half-width over the cell radius (0.358 maximises the smallest element)
  double cell_shell_grading = 1.0;    ///< outermost over innermost shell layer thickness
  int substrate_core_cells = 18;      ///< m: the substrate's core square is m x m per layer
  int substrate_ring_layers = 9;      ///< K: ring layers from the core square to the rim
  int substrate_layers = 3;           ///< T: element layers through the thickness
  double substrate_core_fraction = 0.428;  ///< core square half-width over the substrate radius (0.428 maximises the smallest element)
  double substrate_ring_grading = 1.0;   ///< outermost over innermost ring thickness
  /// ALE rezone of the cell's interior nodes (cell/rezone.hpp): every N steps each
  /// node off the outer surface moves `cell_smoothing_weight` of the way to its target
  /// (`cell_smoothing_target`), each element keeping its J_bar. 0 = off (purely Lagrangian).
  int cell_smoothing_every_steps = 0;
  /// The rezone interval in time instead, s: a rezone after each step that crosses a multiple of
  /// it (0 = use cell_smoothing_every_steps; not both). A step count ties the rezones to the step
  /// length: longer steps rezone less often in time, and the contact line's elements then invert
  /// at touch-down (BENCHMARKS.md, "The implicit substrate bulk"); an interval in time does not.
  double cell_smoothing_interval = 0.0;
  double cell_smoothing_weight = 0.5;    ///< fraction of the way to the smoothing target, 0..1
  /// Where the smoothing moves a node: "neighbour_mean" (plain Laplacian, pulls the mesh towards
  /// uniform spacing) or "reference_shape" (the neighbour mean plus the node's reference offset
  /// from its neighbours' mean, mapped by the local deformation gradient: keeps the graded
  /// reference mesh and any affine map of it).
  std::string cell_smoothing_target = "neighbour_mean";
  /// Let the rezone also even out the flat contact patch's surface nodes, in its plane
  /// (cell/rezone.hpp); the contact line's nodes stay Lagrangian.
  bool cell_smoothing_contact_patch = false;
};

/// Every parameter of a study.
struct Parameters {
  CellParams cell;
  NematicParams nematic;
  SubstrateParams substrate;
  InterfaceParams interface;
  AdhesionParams adhesion;
  TimeParams time;
  OutputParams output;
  MeshParams mesh;
};

}  // namespace cellspread
