#include "scene/scene.hpp"

#include "adhesion/adhesion_term.hpp"
#include "adhesion/local_gap_adhesion.hpp"
#include "cell/fluid_term.hpp"
#include "cell/nematic_term.hpp"
#include "fem/q1.hpp"
#include "mesh/quality.hpp"
#include "scene/initial_geometry.hpp"
#include "solver/explicit_integrator.hpp"
#include "substrate/elastic_term.hpp"
#include "substrate/surface_elasticity_term.hpp"
#include "substrate/substrate_laws.hpp"
#include "util/errors.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <type_traits>

namespace cellspread {

namespace {

template <int dim>
BodyState<dim> make_body(std::string name, Mesh<dim> mesh) {
  BodyState<dim> body;
  body.name = std::move(name);
  body.x = mesh.nodes;
  body.v.assign(mesh.nodes.size(), Vec<dim>::Zero());
  body.fixed.assign(mesh.nodes.size(), 0);
  body.reference = std::move(mesh);
  return body;
}

}  // namespace

IntegratorOptions integrator_options(const Parameters& p) {
  IntegratorOptions options;
  options.fixed_dt = p.time.dt;
  options.safety = p.time.safety;
  options.allow_unstable = p.time.allow_unstable;
  options.implicit_viscosity = p.time.implicit_viscosity;
  options.implicit_tolerance = p.time.implicit_tolerance;
  options.implicit_bulk = p.time.implicit_bulk;
  options.implicit_substrate_bulk = p.time.implicit_substrate_bulk;
  options.implicit_extrapolation = p.time.implicit_extrapolation;
  options.implicit_block_preconditioner = p.time.implicit_preconditioner == "nodal_block";
  return options;
}

template <int dim>
Scene<dim> build_scene(const Parameters& p) {
  InitialBodies<dim> bodies = build_initial_bodies<dim>(p);
  Scene<dim> scene;

  // The cell, with the optional initial shear flow v_x = U sin(pi (z - z_c) / c).
  const auto [horizontal, vertical] = initial_semi_axes<dim>(p.cell);
  (void)horizontal;
  Vec<dim> center = Vec<dim>::Zero();
  for (const Vec<dim>& x : bodies.cell.nodes) center += x;
  center /= static_cast<double>(bodies.cell.nodes.size());
  scene.state.bodies.push_back(make_body<dim>("cell", std::move(bodies.cell)));
  {
    BodyState<dim>& cell = scene.state.bodies.back();
    for (std::size_t i = 0; i < cell.x.size(); ++i) {
      cell.v[i][0] = p.cell.initial_shear_velocity *
                     std::sin(std::numbers::pi * (cell.x[i][dim - 1] - center[dim - 1]) / vertical);
    }
    auto fluid = std::make_unique<CellFluidTerm<dim>>(
        0, cell.reference, CellFluid{p.cell.bulk_modulus, p.cell.viscosity}, p.cell.density,
        p.cell.hourglass_coefficient);
    cell.mass = fluid->lumped_masses();
    scene.fluid = fluid.get();
    scene.terms.push_back(std::move(fluid));
    // The director (Eq. 25-29): radial at t = 0, held to the outward normal on the surface.
    if (p.nematic.enabled) {
      auto nematic = std::make_unique<NematicTerm<dim>>(0, cell.reference, cell.reference.face_sets.at("outer"),
                                                        p.nematic, NematicTerm<dim>::radial_director(cell.x, center));
      scene.nematic = nematic.get();
      scene.terms.push_back(std::move(nematic));
    }
  }

  // The substrate, bottom fixed, its side on rollers unless asked free (SubstrateParams::side_support),
  // optionally released from a compression u_z = -c z.
  if (bodies.substrate) {
    scene.state.bodies.push_back(make_body<dim>("substrate", std::move(*bodies.substrate)));
    BodyState<dim>& substrate = scene.state.bodies.back();
    if (p.substrate.side_support == "roller") {
      constexpr auto horizontal_components = static_cast<std::uint8_t>((1u << (dim - 1)) - 1u);  // x (and y in 3D)
      for (const int node : substrate.reference.node_sets.at("side")) substrate.fixed[node] |= horizontal_components;
    }
    for (const int node : substrate.reference.node_sets.at("bottom")) substrate.fixed[node] = kAllComponents;
    for (Vec<dim>& x : substrate.x) x[dim - 1] *= 1.0 - p.substrate.initial_compression;
    const int body = static_cast<int>(scene.state.bodies.size()) - 1;
    SvkMaterial material = svk_from_young_poisson(p.substrate.youngs_modulus, p.substrate.poisson_ratio);
    material.law = substrate_law_index(p.substrate.material);
    auto elastic = std::make_unique<SubstrateElasticTerm<dim>>(body, substrate.reference, material, p.substrate.density);
    substrate.mass = elastic->lumped_masses();
    scene.terms.push_back(std::move(elastic));
  }

  const int substrate_body = scene.state.bodies.size() > 1 ? 1 : -1;
  const auto& cell_faces = scene.state.bodies[0].reference.face_sets.at("outer");
  using Faces = std::vector<typename Mesh<dim>::Face>;
  const Faces top_faces = substrate_body >= 0 ? scene.state.bodies[1].reference.face_sets.at("top") : Faces{};
  const double sigma0 = p.adhesion.sigma0;
  if (p.interface.enabled) {
    TensionParams tension;
    tension.gamma_cm = p.interface.gamma_cm;
    tension.gamma_cs = p.interface.gamma_cs;
    tension.gamma_ms = p.interface.gamma_ms;
    tension.gamma_actin = p.interface.gamma_actin;
    tension.actin_on_time = p.interface.gamma_actin > 0.0 ? p.interface.actin_on_time
                                                          : std::numeric_limits<double>::infinity();
    tension.contact_gap = p.interface.contact_gap_sigma0 * sigma0;
    tension.contact_transition = p.interface.contact_transition_sigma0 * sigma0;
    tension.quadrature_order = p.interface.quadrature_order;
    const double capillary_damping = p.time.damped_capillary_limit ? p.cell.viscosity : 0.0;
    auto term = std::make_unique<TensionTerm<dim>>(0, cell_faces, substrate_body, top_faces, tension, p.cell.density,
                                                   capillary_damping);
    scene.tension = term.get();
    scene.terms.push_back(std::move(term));
    // The director is held to the normal of the FREE surface only (cell/nematic_term.hpp):
    // the tension term's faces are the same "outer" set, in the same order, as the director's.
    if (scene.nematic && substrate_body >= 0) {
      const TensionTerm<dim>* contact = scene.tension;
      scene.nematic->anchor_free_surface_only(
          [contact](const SystemState<dim>& state, std::span<double> weights) { contact->contact_weights(state, weights); });
    }
  }
  // Eq. 33-37's optional surface elasticity (with a substrate) and viscosity (with the
  // interfaces): no term at all while both are 0, so default runs stay bit for bit the same.
  const SurfaceElasticityParams surface{substrate_body >= 0 ? p.substrate.surface_lame_lambda : 0.0,
                                        substrate_body >= 0 ? p.substrate.surface_lame_mu : 0.0,
                                        p.interface.enabled ? p.interface.surface_viscosity : 0.0,
                                        p.interface.quadrature_order};
  if (surface.lame_lambda > 0.0 || surface.lame_mu > 0.0 || surface.viscosity > 0.0) {
    scene.terms.push_back(std::make_unique<SurfaceElasticityTerm<dim>>(
        surface, substrate_body, substrate_body >= 0 ? scene.state.bodies[1].reference : Mesh<dim>{}, 0, cell_faces));
  }
  if (substrate_body >= 0 && p.adhesion.enabled) {
    const FlatGapLaw law{p.adhesion.beta_cell, p.adhesion.beta_substrate,
                         LennardJones{p.adhesion.epsilon, p.adhesion.sigma0}};
    if (p.adhesion.local_gap) {
      scene.terms.push_back(std::make_unique<LocalGapAdhesionTerm<dim>>(
          0, substrate_body, cell_faces, top_faces, law, p.adhesion.cutoff_sigma0 * sigma0, p.adhesion.quadrature_order));
    } else {
      scene.terms.push_back(std::make_unique<AdhesionTerm<dim>>(0, substrate_body, cell_faces, top_faces, law,
                                                                p.adhesion.cutoff_sigma0 * sigma0,
                                                                p.adhesion.skin_sigma0 * sigma0,
                                                                p.adhesion.quadrature_order,
                                                                p.adhesion.far_field_sigma0 * sigma0));
    }
  }
  return scene;
}

void check_time_step(const Study& study) {
  const Parameters& p = study.parameters;
  if (!(p.time.dt > 0.0) || p.time.allow_unstable || !(p.time.t_end > 0.0)) return;
  const auto check = [&](auto dimension) {
    constexpr int dim = decltype(dimension)::value;
    Scene<dim> scene = build_scene<dim>(p);
    ExplicitIntegrator<dim> integrator(scene.state, scene.terms, integrator_options(p));
    try {
      integrator.prepare();
    } catch (const UnstableStepError& error) {
      throw InputError(study.source + ": " + error.what());
    }
  };
  if (p.mesh.dim == 2) {
    check(std::integral_constant<int, 2>{});
  } else {
    check(std::integral_constant<int, 3>{});
  }
}

template Scene<2> build_scene<2>(const Parameters&);
template Scene<3> build_scene<3>(const Parameters&);

}  // namespace cellspread
