#pragma once
// Bodies and force buffers for the unit tests, verification programs and benchmarks that drive
// force terms directly, without a scene: a body at rest in its reference configuration, a
// system of one such body, and zeroed forces for every body of a system. Header-only.

#include "solver/system.hpp"

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace cellspread::fixtures {

/// A body named `name` at rest in its reference configuration `mesh`: x = the reference nodes,
/// v = 0, no component held, the lumped masses `mass` (none when empty).
template <int dim>
BodyState<dim> body_at_rest(const std::string& name, Mesh<dim> mesh, std::vector<double> mass = {}) {
  BodyState<dim> body;
  body.name = name;
  body.x = mesh.nodes;
  body.v.assign(mesh.nodes.size(), Vec<dim>::Zero());
  body.mass = std::move(mass);
  body.fixed.assign(mesh.nodes.size(), 0);
  body.reference = std::move(mesh);
  return body;
}

/// The same with every nodal mass equal to `nodal_mass` (kg).
template <int dim>
BodyState<dim> body_at_rest(const std::string& name, Mesh<dim> mesh, double nodal_mass) {
  std::vector<double> mass(mesh.nodes.size(), nodal_mass);
  return body_at_rest<dim>(name, std::move(mesh), std::move(mass));
}

/// A system of one body, "cell", at rest on `mesh` with unit nodal masses.
template <int dim>
SystemState<dim> single_body(const Mesh<dim>& mesh) {
  SystemState<dim> state;
  state.bodies.push_back(body_at_rest<dim>("cell", mesh, 1.0));
  return state;
}

/// Zero force on every node of every body of `state`.
template <int dim>
BodyForces<dim> zero_forces(const SystemState<dim>& state) {
  BodyForces<dim> forces(state.bodies.size());
  for (std::size_t b = 0; b < state.bodies.size(); ++b) forces[b].assign(state.bodies[b].x.size(), Vec<dim>::Zero());
  return forces;
}

}  // namespace cellspread::fixtures
