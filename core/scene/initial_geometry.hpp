#pragma once
// The bodies of a scene at t = 0, built from the [mesh], [cell] and [substrate] parameters:
// the cell (cube-sphere, or disk in 2D) placed cell.initial_gap above the substrate's top,
// and the substrate (O-grid cylinder, or rectangle in 2D) with its bottom at height 0.
// The vertical axis is the last coordinate (z in 3D, y in 2D). An axisymmetric scene
// (mesh.geometry) keeps the meridional halves r >= 0 of the 2D disk and rectangle
// (mesh/generators.hpp, meridional_half), node set "axis" their nodes on r = 0. The 3D bodies'
// nodes are numbered along x (numbered_along): two threads' owner-computes cut is then a plane
// through each body, not a whole layer of its elements.

#include "mesh/mesh.hpp"
#include "params/parameters.hpp"

#include <optional>

namespace cellspread {

template <int dim>
struct InitialBodies {
  Mesh<dim> cell;
  std::optional<Mesh<dim>> substrate;  ///< absent when substrate.enabled = false
};

/// Semi-axes of the initial cell: horizontal a and vertical c with c / a = aspect ratio and
/// the volume of the sphere (circle) of cell.radius kept: a^2 c = r^3 in 3D, a c = r^2 in 2D.
template <int dim>
std::pair<double, double> initial_semi_axes(const CellParams& cell);

template <int dim>
InitialBodies<dim> build_initial_bodies(const Parameters& parameters);

}  // namespace cellspread
