#pragma once
// A scene built from a study: the bodies at t = 0 as a SystemState (masses, the substrate's fixed
// bottom and side support, the prescribed initial velocity and deformation) and the force terms
// the study asks for, composed by a loop over one table of term recipes {name, wanted, make}
// (scene.cpp), each built from its own section of the parameters; the integrator's options from
// [time].

#include "cell/fluid_term.hpp"
#include "cell/nematic_term.hpp"
#include "interfaces/tension_term.hpp"
#include "observe/traction.hpp"
#include "params/study.hpp"
#include "solver/leapfrog_integrator.hpp"
#include "solver/system.hpp"
#include "substrate/elastic_term.hpp"

namespace cellspread {

/// The scene's bodies at t = 0 with masses, Dirichlet nodes (the substrate's bottom) and the
/// initial velocity and deformation the study prescribes, and the bulk force terms.
template <int dim>
struct Scene {
  SystemState<dim> state;
  ForceTerms<dim> terms;
  const TensionTerm<dim>* tension = nullptr;  ///< owned by terms; null without tensions
  RezonableFluid<dim>* fluid = nullptr;        ///< owned by terms: the cell's bulk term, as the rezone sees it
  DirectorField<dim>* nematic = nullptr;       ///< owned by terms; null without the director
  /// Owned by terms: the terms other than the substrate's bulk whose forces reach the substrate
  /// (the adhesion, the interface tensions, the surface elasticity), in the order of terms.
  std::vector<ForceTerm<dim>*> substrate_loads;
  SurfaceGeometry geometry = SurfaceGeometry::planar;  ///< revolved in an axisymmetric scene
};

/// The substrate's top as traction force microscopy sees it now (observe/traction.hpp): the
/// forces of scene.substrate_loads on it. A term's forces at a state do not depend on its caches
/// (pair lists, locator bins), so calling this between steps leaves the run's trajectory bitwise
/// the same. Throws std::logic_error for a scene without a substrate.
template <int dim>
SurfaceTraction<dim> substrate_traction(Scene<dim>& scene);

template <int dim>
Scene<dim> build_scene(const Parameters& parameters);

/// The check a run makes before its first output, made alone: a fixed time.dt above a critical
/// step of the scene's terms (unless time.allow_unstable) is refused with InputError. Builds
/// the scene only when time.dt is fixed.
void check_time_step(const Study& study);

/// The integrator's options from the [time] section.
IntegratorOptions integrator_options(const Parameters& p);

}  // namespace cellspread
