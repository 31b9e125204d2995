#pragma once
// Reproducible random perturbations of nodal fields for the unit tests and benchmarks: a
// deformed or moving state in which no symmetry, cancellation or branch is special.
// Header-only.

#include "mesh/mesh.hpp"

#include <cstddef>
#include <random>
#include <vector>

namespace cellspread::fixtures {

/// `base` with every component moved by a uniform random amount in [-amplitude, amplitude]
/// (std::mt19937 seeded with `seed`, drawn node by node, component by component).
template <int dim>
std::vector<Vec<dim>> jittered(const std::vector<Vec<dim>>& base, double amplitude, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> jitter(-amplitude, amplitude);
  std::vector<Vec<dim>> values = base;
  for (auto& value : values) {
    for (int d = 0; d < dim; ++d) value[d] += jitter(random);
  }
  return values;
}

/// `count` vectors of uniform random components in [-amplitude, amplitude]: jittered zeros.
template <int dim>
std::vector<Vec<dim>> random_field(std::size_t count, double amplitude, unsigned seed) {
  return jittered<dim>(std::vector<Vec<dim>>(count, Vec<dim>::Zero()), amplitude, seed);
}

}  // namespace cellspread::fixtures
