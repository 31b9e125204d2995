#include "scene/scene.hpp"

#include "adhesion/adhesion_term.hpp"
#include "adhesion/axisymmetric_adhesion_term.hpp"
#include "adhesion/local_gap_adhesion.hpp"
#include "cell/axisymmetric_fluid_term.hpp"
#include "cell/axisymmetric_nematic_term.hpp"
#include "cell/fluid_term.hpp"
#include "cell/nematic_term.hpp"
#include "interfaces/contact_friction_term.hpp"
#include "fem/q1.hpp"
#include "mesh/quality.hpp"
#include "scene/initial_geometry.hpp"
#include "solver/leapfrog_integrator.hpp"
#include "substrate/axisymmetric_elastic_term.hpp"
#include "substrate/elastic_term.hpp"
#include "substrate/modulus_profile.hpp"
#include "substrate/surface_elasticity_term.hpp"
#include "substrate/substrate_laws.hpp"
#include "util/errors.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <stdexcept>
#include <string_view>
#include <type_traits>

namespace cellspread {

namespace {

/// The [substrate] modulus profile as the substrate's terms take it (substrate/modulus_profile.hpp).
ModulusProfile modulus_profile_of(const SubstrateParams& s) {
  return {modulus_profile_kind(s.modulus_profile), s.youngs_modulus, s.modulus_gradient, s.modulus_step_youngs,
          s.modulus_origin, s.modulus_axis == "y" ? 1 : 0};
}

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
  const TimeSchemeSwitches scheme = p.time.switches();
  options.implicit_viscosity = scheme.implicit_viscosity;
  options.implicit_tolerance = p.time.implicit_tolerance;
  options.implicit_bulk = scheme.implicit_bulk;
  options.implicit_substrate_bulk = scheme.implicit_substrate_bulk;
  options.implicit_extrapolation = scheme.implicit_extrapolation;
  options.implicit_block_preconditioner = p.time.implicit_preconditioner == "nodal_block";
  return options;
}

namespace {

/// What the term recipes see while a scene is built: the parameters, the scene so far (its
/// bodies all made, its terms those of the recipes before), and what several terms share.
template <int dim>
struct SceneContext {
  using Faces = std::vector<typename Mesh<dim>::Face>;
  const Parameters& p;
  Scene<dim>& scene;
  Vec<dim> cell_center;    ///< the cell's node centroid at t = 0, m
  double cell_vertical_semi_axis;  ///< the initial cell's vertical semi-axis c, m
  int substrate_body;      ///< 1, or -1 without a substrate
  Faces cell_faces;        ///< the cell's "outer" faces
  Faces top_faces;         ///< the substrate's "top" faces (empty without a substrate)
  /// planar, or revolved about r = 0 in an axisymmetric scene (mesh.geometry): the interface
  /// terms' surfaces (fem/face.hpp); the bulk terms switch to their axisymmetric forms.
  SurfaceGeometry geometry = SurfaceGeometry::planar;
};

/// One force term of a scene: its name, whether the study asks for it, and how it is made from
/// the study's sections (it may also set up its body: masses, held nodes, initial velocities).
template <int dim>
struct TermRecipe {
  std::string_view name;
  bool (*wanted)(const SceneContext<dim>& context);
  void (*make)(SceneContext<dim>& context);
};

/// The terms a scene can hold, in the order they are made and summed (the order is part of the
/// results' last bits). A new term is one row here (and its recipe functions above it).
template <int dim>
std::span<const TermRecipe<dim>> term_recipes() {
  using Context = SceneContext<dim>;
  static constexpr auto recipes = std::to_array<TermRecipe<dim>>({
      // The cell's fluid (Eq. 25, 27), with the optional initial shear flow v_x = U sin(pi (z - z_c) / c).
      {"cell_fluid", [](const Context&) { return true; },
       [](Context& c) {
         const Parameters& p = c.p;
         BodyState<dim>& cell = c.scene.state.bodies[0];
         for (std::size_t i = 0; i < cell.x.size(); ++i) {
           cell.v[i][0] = p.cell.initial_shear_velocity *
                          std::sin(std::numbers::pi * (cell.x[i][dim - 1] - c.cell_center[dim - 1]) /
                                   c.cell_vertical_semi_axis);
         }
         const CellFluid fluid_law{p.cell.bulk_modulus, p.cell.viscosity};
         if constexpr (dim == 2) {
           if (c.geometry == SurfaceGeometry::revolved) {
             auto fluid = std::make_unique<AxisymmetricCellFluidTerm>(0, cell.reference, fluid_law, p.cell.density);
             cell.mass = fluid->lumped_masses();
             c.scene.fluid = fluid.get();
             c.scene.terms.push_back(std::move(fluid));
             return;
           }
         }
         auto fluid = std::make_unique<CellFluidTerm<dim>>(0, cell.reference, fluid_law, p.cell.density,
                                                           p.cell.hourglass_coefficient);
         cell.mass = fluid->lumped_masses();
         c.scene.fluid = fluid.get();
         c.scene.terms.push_back(std::move(fluid));
       }},
      // The director (Eq. 25-29): radial at t = 0, held to the outward normal on the surface.
      {"nematic", [](const Context& c) { return c.p.nematic.enabled; },
       [](Context& c) {
         const BodyState<dim>& cell = c.scene.state.bodies[0];
         if constexpr (dim == 2) {
           if (c.geometry == SurfaceGeometry::revolved) {
             // The hedgehog's core on the axis, at the cell's centre height (no swirl).
             const Vec<2> on_axis(0.0, c.cell_center[1]);
             auto nematic = std::make_unique<AxisymmetricNematicTerm>(
                 0, cell.reference, cell.reference.face_sets.at("outer"), c.p.nematic,
                 AxisymmetricNematicTerm::radial_director(cell.x, on_axis, c.p.nematic.core_radius));
             c.scene.nematic = nematic.get();
             c.scene.terms.push_back(std::move(nematic));
             return;
           }
         }
         auto nematic = std::make_unique<NematicTerm<dim>>(0, cell.reference, cell.reference.face_sets.at("outer"),
                                                           c.p.nematic,
                                                           NematicTerm<dim>::radial_director(cell.x, c.cell_center,
                                                                                             c.p.nematic.core_radius));
         c.scene.nematic = nematic.get();
         c.scene.terms.push_back(std::move(nematic));
       }},
      // The substrate (Eq. 30-31): bottom fixed, its side on rollers unless asked free
      // (SubstrateParams::side_support), optionally released from a compression u_z = -c z.
      {"substrate_elastic", [](const Context& c) { return c.substrate_body >= 0; },
       [](Context& c) {
         const Parameters& p = c.p;
         BodyState<dim>& substrate = c.scene.state.bodies[static_cast<std::size_t>(c.substrate_body)];
         if (p.substrate.side_support == "roller") {
           constexpr auto horizontal_components = static_cast<std::uint8_t>((1u << (dim - 1)) - 1u);  // x (and y in 3D)
           for (const int node : substrate.reference.node_sets.at("side")) substrate.fixed[node] |= horizontal_components;
         }
         for (const int node : substrate.reference.node_sets.at("bottom")) substrate.fixed[node] = kAllComponents;
         for (Vec<dim>& x : substrate.x) x[dim - 1] *= 1.0 - p.substrate.initial_compression;
         SvkMaterial material = svk_from_young_poisson(p.substrate.youngs_modulus, p.substrate.poisson_ratio);
         material.law = substrate_law_index(p.substrate.material);
         if constexpr (dim == 2) {
           // Axisymmetric: the revolved element; with the substrate's bulk in the scheme its lambda
           // part joins the implicit kick (St. Venant-Kirchhoff), as the plane and hex substrate's.
           if (c.geometry == SurfaceGeometry::revolved) {
             auto elastic = std::make_unique<AxisymmetricSubstrateTerm>(c.substrate_body, substrate.reference, material,
                                                                        p.substrate.density);
             substrate.mass = elastic->lumped_masses();
             c.scene.terms.push_back(std::move(elastic));
             return;
           }
         }
         // A modulus profile (checked to hold over the substrate by derive_physics): a scale per element.
         const ModulusProfile profile = modulus_profile_of(p.substrate);
         const std::vector<double> scales = profile.kind == ModulusProfile::Kind::uniform ||
                                                    !p.substrate.modulus_profile_stiffness
                                                ? std::vector<double>{}
                                                : element_stiffness_scales<dim>(substrate.reference, profile);
         auto elastic = std::make_unique<SubstrateElasticTerm<dim>>(c.substrate_body, substrate.reference, material,
                                                                    p.substrate.density, scales);
         substrate.mass = elastic->lumped_masses();
         c.scene.terms.push_back(std::move(elastic));
       }},
      // Surface and interface tensions, the contact band and the actin tension (Eq. 1-3, 24, 32).
      {"interface_tension", [](const Context& c) { return c.p.interface.enabled; },
       [](Context& c) {
         const Parameters& p = c.p;
         const double sigma0 = p.adhesion.sigma0;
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
         tension.actin_asymmetry = p.interface.actin_asymmetry;
         tension.actin_polarity = p.interface.actin_polarity_deg * std::numbers::pi / 180.0;
         if (p.interface.actin_turn_time > 0.0) tension.actin_turn_time = p.interface.actin_turn_time;
         tension.actin_turn_polarity = p.interface.actin_turn_polarity_deg * std::numbers::pi / 180.0;
         const double capillary_damping = p.time.switches().damped_capillary_limit ? p.cell.viscosity : 0.0;
         auto term = std::make_unique<TensionTerm<dim>>(0, c.cell_faces, c.substrate_body, c.top_faces, tension,
                                                        p.cell.density, capillary_damping, c.geometry);
         // The polarised actin's frame until the cell touches: about its axis, its radius.
         ActinFrame<dim> frame;
         frame.centre = c.cell_center;
         frame.centre[dim - 1] = 0.0;
         frame.radius = p.cell.radius;
         term->set_actin_frame(frame);
         c.scene.tension = term.get();
         if (c.substrate_body >= 0) c.scene.substrate_loads.push_back(term.get());
         c.scene.terms.push_back(std::move(term));
         // The director is held to the normal of the FREE surface only (cell/nematic_term.hpp):
         // the tension term's faces are the same "outer" set, in the same order, as the director's.
         if (c.scene.nematic && c.substrate_body >= 0) {
           const TensionTerm<dim>* contact = c.scene.tension;
           c.scene.nematic->anchor_free_surface_only([contact](const SystemState<dim>& state, std::span<double> weights) {
             contact->contact_weights(state, weights);
           });
         }
       }},
      // Eq. 33-37's optional surface elasticity (with a substrate) and viscosity (with the
      // interfaces): no term at all while both are 0, so default runs stay bit for bit the same.
      {"surface_elasticity",
       [](const Context& c) {
         const Parameters& p = c.p;
         return (c.substrate_body >= 0 && (p.substrate.surface_lame_lambda > 0.0 || p.substrate.surface_lame_mu > 0.0)) ||
                (p.interface.enabled && p.interface.surface_viscosity > 0.0);
       },
       [](Context& c) {
         const Parameters& p = c.p;
         const SurfaceElasticityParams surface{c.substrate_body >= 0 ? p.substrate.surface_lame_lambda : 0.0,
                                               c.substrate_body >= 0 ? p.substrate.surface_lame_mu : 0.0,
                                               p.interface.enabled ? p.interface.surface_viscosity : 0.0,
                                               p.interface.quadrature_order};
         c.scene.terms.push_back(std::make_unique<SurfaceElasticityTerm<dim>>(
             surface, c.substrate_body, c.substrate_body >= 0 ? c.scene.state.bodies[1].reference : Mesh<dim>{}, 0,
             c.cell_faces));
         if (c.substrate_body >= 0) c.scene.substrate_loads.push_back(c.scene.terms.back().get());
       }},
      // The cell-substrate adhesion (Eq. 9-12), surface-surface or by the local gap.
      {"adhesion", [](const Context& c) { return c.substrate_body >= 0 && c.p.adhesion.enabled; },
       [](Context& c) {
         const Parameters& p = c.p;
         const double sigma0 = p.adhesion.sigma0;
         const FlatGapLaw law{p.adhesion.beta_cell, p.adhesion.beta_substrate,
                              LennardJones{p.adhesion.epsilon, p.adhesion.sigma0}};
         if (p.adhesion.local_gap) {
           c.scene.terms.push_back(std::make_unique<LocalGapAdhesionTerm<dim>>(
               0, c.substrate_body, c.cell_faces, c.top_faces, law, p.adhesion.cutoff_sigma0 * sigma0,
               p.adhesion.quadrature_order, c.geometry));
         } else if (c.geometry == SurfaceGeometry::revolved) {
           if constexpr (dim == 2) {
             // Ring against ring: the surface-surface form reduced over the azimuth (no far field).
             c.scene.terms.push_back(std::make_unique<AxisymmetricAdhesionTerm>(
                 0, c.substrate_body, c.cell_faces, c.top_faces, law, p.adhesion.cutoff_sigma0 * sigma0,
                 p.adhesion.skin_sigma0 * sigma0, p.adhesion.quadrature_order));
           }
         } else {
           // eps following the modulus (Eq. 49-51's eps ~ E): each top face's strength E(face) / E.
           std::vector<double> strength;
           const ModulusProfile profile = modulus_profile_of(p.substrate);
           if (p.adhesion.epsilon_follows_modulus && profile.kind != ModulusProfile::Kind::uniform) {
             const BodyState<dim>& substrate = c.scene.state.bodies[static_cast<std::size_t>(c.substrate_body)];
             for (const auto& face : c.top_faces) {
               double centroid = 0.0;
               for (const int node : face) centroid += substrate.reference.nodes[node][profile.axis];
               strength.push_back(youngs_modulus_at(profile, centroid / Mesh<dim>::nodes_per_face) /
                                  profile.youngs_modulus);
             }
           }
           c.scene.terms.push_back(std::make_unique<AdhesionTerm<dim>>(
               0, c.substrate_body, c.cell_faces, c.top_faces, law, p.adhesion.cutoff_sigma0 * sigma0,
               p.adhesion.skin_sigma0 * sigma0, p.adhesion.quadrature_order, p.adhesion.far_field_sigma0 * sigma0,
               std::move(strength)));
         }
         c.scene.substrate_loads.push_back(c.scene.terms.back().get());
       }},
      // Tangential contact friction (not in the paper): with a substrate and the tensions' band.
      {"contact_friction",
       [](const Context& c) { return c.substrate_body >= 0 && c.p.interface.enabled && c.p.interface.contact_friction > 0.0; },
       [](Context& c) {
         const Parameters& p = c.p;
         const ContactFrictionParams friction{p.interface.contact_friction,
                                              p.interface.contact_gap_sigma0 * p.adhesion.sigma0,
                                              p.interface.contact_transition_sigma0 * p.adhesion.sigma0,
                                              p.interface.quadrature_order};
         c.scene.terms.push_back(
             std::make_unique<ContactFrictionTerm<dim>>(0, c.cell_faces, c.substrate_body, c.top_faces, friction));
         c.scene.substrate_loads.push_back(c.scene.terms.back().get());
       }},
  });
  return recipes;
}

}  // namespace

template <int dim>
Scene<dim> build_scene(const Parameters& p) {
  InitialBodies<dim> bodies = build_initial_bodies<dim>(p);
  Scene<dim> scene;
  Vec<dim> center = Vec<dim>::Zero();
  for (const Vec<dim>& x : bodies.cell.nodes) center += x;
  center /= static_cast<double>(bodies.cell.nodes.size());
  scene.state.bodies.push_back(make_body<dim>("cell", std::move(bodies.cell)));
  if (bodies.substrate) scene.state.bodies.push_back(make_body<dim>("substrate", std::move(*bodies.substrate)));
  // An axisymmetric body's nodes on the axis stay there: held radially (their ring has no radius).
  for (BodyState<dim>& body : scene.state.bodies) {
    const auto axis = body.reference.node_sets.find("axis");
    if (axis == body.reference.node_sets.end()) continue;
    for (const int node : axis->second) body.fixed[node] |= 1u;
  }

  const double vertical_semi_axis =
      p.mesh.axisymmetric() ? initial_semi_axes<3>(p.cell).second : initial_semi_axes<dim>(p.cell).second;
  SceneContext<dim> context{p, scene, center, vertical_semi_axis, bodies.substrate ? 1 : -1, {}, {}};
  context.geometry = p.mesh.axisymmetric() ? SurfaceGeometry::revolved : SurfaceGeometry::planar;
  scene.geometry = context.geometry;
  context.cell_faces = scene.state.bodies[0].reference.face_sets.at("outer");
  if (context.substrate_body >= 0) context.top_faces = scene.state.bodies[1].reference.face_sets.at("top");
  for (const TermRecipe<dim>& recipe : term_recipes<dim>()) {
    if (recipe.wanted(context)) recipe.make(context);
  }
  return scene;
}

template <int dim>
SurfaceTraction<dim> substrate_traction(Scene<dim>& scene) {
  const int substrate = scene.state.body_index("substrate");
  if (substrate < 0) throw std::logic_error("substrate_traction: the scene has no substrate");
  BodyForces<dim> forces(scene.state.bodies.size());
  for (std::size_t b = 0; b < forces.size(); ++b) forces[b].assign(scene.state.bodies[b].x.size(), Vec<dim>::Zero());
  for (ForceTerm<dim>* term : scene.substrate_loads) term->add_forces(scene.state, forces);
  const BodyState<dim>& body = scene.state.bodies[static_cast<std::size_t>(substrate)];
  return surface_traction<dim>(body, body.reference.face_sets.at("top"), forces[static_cast<std::size_t>(substrate)],
                               scene.geometry);
}

void check_time_step(const Study& study) {
  const Parameters& p = study.parameters;
  if (!(p.time.dt > 0.0) || p.time.allow_unstable || !(p.time.t_end > 0.0)) return;
  const auto check = [&](auto dimension) {
    constexpr int dim = decltype(dimension)::value;
    Scene<dim> scene = build_scene<dim>(p);
    LeapfrogIntegrator<dim> integrator(scene.state, scene.terms, integrator_options(p));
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
template SurfaceTraction<2> substrate_traction<2>(Scene<2>&);
template SurfaceTraction<3> substrate_traction<3>(Scene<3>&);

}  // namespace cellspread
