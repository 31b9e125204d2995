#include "scene/initial_geometry.hpp"

#include "mesh/generators.hpp"

#include <cmath>

namespace cellspread {

template <int dim>
std::pair<double, double> initial_semi_axes(const CellParams& cell) {
  const double ratio = cell.initial_aspect_ratio;
  if constexpr (dim == 3) {
    return {cell.radius * std::cbrt(1.0 / ratio), cell.radius * std::cbrt(ratio * ratio)};
  } else {
    return {cell.radius / std::sqrt(ratio), cell.radius * std::sqrt(ratio)};
  }
}

template <int dim>
InitialBodies<dim> build_initial_bodies(const Parameters& p) {
  InitialBodies<dim> bodies;
  const double substrate_top = p.substrate.enabled ? p.substrate.thickness : 0.0;
  // An axisymmetric cell keeps the sphere's volume (a^2 c = r^3), a plane-strain one the disk's area.
  const auto [horizontal, vertical] =
      p.mesh.axisymmetric() ? initial_semi_axes<3>(p.cell) : initial_semi_axes<dim>(p.cell);

  BallSpec ball;
  ball.radius = p.cell.radius;
  const int k = p.mesh.refinement;  // every count times k (MeshParams::refinement)
  ball.core_cells = k * p.mesh.cell_core_cells;
  ball.shell_layers = k * p.mesh.cell_shell_layers;
  ball.core_fraction = p.mesh.cell_core_fraction;
  ball.shell_grading = p.mesh.cell_shell_grading;
  Vec<dim> center = Vec<dim>::Zero();
  center[dim - 1] = substrate_top + p.cell.initial_gap + vertical;
  bodies.cell = make_ball<dim>(ball, center);
  if constexpr (dim == 2) {
    if (p.mesh.axisymmetric()) bodies.cell = meridional_half(bodies.cell);
  } else {
    bodies.cell = numbered_along(bodies.cell, 0);  // the threads' cut a plane (numbered_along)
  }
  if (p.cell.initial_aspect_ratio != 1.0) {
    // Stretch the sphere into the ellipsoid of the same volume about its centre.
    for (Vec<dim>& x : bodies.cell.nodes) {
      for (int axis = 0; axis < dim; ++axis) {
        const double scale = (axis == dim - 1 ? vertical : horizontal) / p.cell.radius;
        x[axis] = center[axis] + scale * (x[axis] - center[axis]);
      }
    }
  }

  if (p.substrate.enabled) {
    SlabSpec slab;
    slab.radius = p.substrate.radius;
    slab.thickness = p.substrate.thickness;
    slab.core_cells = k * p.mesh.substrate_core_cells;
    slab.ring_layers = k * p.mesh.substrate_ring_layers;
    slab.layers = k * p.mesh.substrate_layers;
    slab.core_fraction = p.mesh.substrate_core_fraction;
    slab.ring_grading = p.mesh.substrate_ring_grading;
    bodies.substrate = make_substrate<dim>(slab);
    if constexpr (dim == 2) {
      if (p.mesh.axisymmetric()) bodies.substrate = meridional_half(*bodies.substrate);
    } else {
      bodies.substrate = numbered_along(*bodies.substrate, 0);
    }
  }
  return bodies;
}

template std::pair<double, double> initial_semi_axes<2>(const CellParams&);
template std::pair<double, double> initial_semi_axes<3>(const CellParams&);
template InitialBodies<2> build_initial_bodies<2>(const Parameters&);
template InitialBodies<3> build_initial_bodies<3>(const Parameters&);

}  // namespace cellspread
