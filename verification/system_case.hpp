#pragma once
// Shared set-up of the verification cases that assemble their own system (bar_case.hpp,
// shear_mode_case.hpp): the system with its force terms, a box meshed along one axis, and a
// body added with the lumped masses of its bulk term. Bodies at rest come from
// tests/helpers/bodies.hpp. Header-only.

#include "helpers/bodies.hpp"
#include "mesh/box.hpp"
#include "solver/system.hpp"

#include <array>
#include <memory>
#include <utility>

namespace verification {

/// The system (its bodies) and the force terms acting on it.
template <int dim>
struct SystemCase {
  cellspread::SystemState<dim> state;
  cellspread::ForceTerms<dim> terms;
};

/// The box [lower, upper] meshed by make_box with `cells` elements along `axis` and `across`
/// along every other axis.
template <int dim>
cellspread::Mesh<dim> box_along(const cellspread::Vec<dim>& lower, const cellspread::Vec<dim>& upper, int axis,
                                int cells, int across) {
  std::array<int, dim> counts;
  counts.fill(across);
  counts[axis] = cells;
  return cellspread::make_box<dim>(lower, upper, counts);
}

/// Adds `body` to the system with the lumped masses of `term`, its bulk term, and the term to
/// the force terms.
template <int dim, typename Term>
void add_body(SystemCase<dim>& system, cellspread::BodyState<dim> body, std::unique_ptr<Term> term) {
  body.mass = term->lumped_masses();
  system.state.bodies.push_back(std::move(body));
  system.terms.push_back(std::move(term));
}

}  // namespace verification
