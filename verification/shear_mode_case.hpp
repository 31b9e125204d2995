#pragma once
// Shared case for the viscous shear-mode programs (viscous_shear_decay,
// implicit_viscous_shear_decay): a block 0 <= x <= 2h, -L/2 <= y <= L/2 (0 <= z <= 2h in 3D) of
// cell fluid, N square (cubic) elements across y and two across x (and z), started with the
// shear mode v_x = U sin(pi y / L), rollers in y on the x-sides (they supply the traction
// sigma_xy e_y there). Header-only; the programs that include it describe the analysis.

#include "cell/fluid_law.hpp"
#include "cell/fluid_term.hpp"
#include "mesh/box.hpp"
#include "solver/system.hpp"
#include "substrate/elastic_term.hpp"

#include <array>
#include <cmath>
#include <memory>
#include <numbers>
#include <utility>
#include <vector>

namespace verification {

/// The block (one body, one CellFluidTerm) and the mode shape sin(pi y / L) at its nodes.
template <int dim>
struct ShearBlock {
  cellspread::SystemState<dim> state;
  cellspread::ForceTerms<dim> terms;
  std::vector<double> shape;  ///< sin(pi y / L) at the reference nodes
  double shape_norm = 0.0;    ///< sum_a m_a shape_a^2, kg
};

/// Builds the block of height L (m) with `cells_across` elements along y, moving with the mode
/// of amplitude `speed` (m/s); lumped masses from its CellFluidTerm (hourglass c_hg = 0.1).
template <int dim>
ShearBlock<dim> make_shear_block(const cellspread::CellFluid& fluid, double density, double height, int cells_across,
                                 double speed) {
  using namespace cellspread;
  const double h = height / cells_across;
  Vec<dim> lower = Vec<dim>::Zero();
  Vec<dim> upper = Vec<dim>::Constant(2.0 * h);
  lower[1] = -0.5 * height;
  upper[1] = 0.5 * height;
  std::array<int, dim> counts;
  counts.fill(2);
  counts[1] = cells_across;
  Mesh<dim> mesh = make_box<dim>(lower, upper, counts);
  ShearBlock<dim> block;
  BodyState<dim> body;
  body.name = "cell";
  body.x = mesh.nodes;
  body.v.assign(mesh.nodes.size(), Vec<dim>::Zero());
  body.fixed.assign(mesh.nodes.size(), 0);
  for (const char* side : {"x-", "x+"}) {
    for (const int node : mesh.node_sets.at(side)) body.fixed[node] |= 1u << 1;
  }
  const double wavenumber = std::numbers::pi / height;
  auto term = std::make_unique<CellFluidTerm<dim>>(0, mesh, fluid, density, 0.1);
  body.mass = term->lumped_masses();
  for (std::size_t i = 0; i < mesh.nodes.size(); ++i) {
    const double s = std::sin(wavenumber * mesh.nodes[i][1]);
    body.v[i][0] = speed * s;
    block.shape.push_back(s);
    block.shape_norm += body.mass[i] * s * s;
  }
  body.reference = std::move(mesh);
  block.state.bodies.push_back(std::move(body));
  block.terms.push_back(std::move(term));
  return block;
}

/// The mass-weighted modal amplitude of v_x on the mode shape, m/s.
template <int dim>
double shear_amplitude(const ShearBlock<dim>& block) {
  const cellspread::BodyState<dim>& b = block.state.bodies[0];
  double projection = 0.0;
  for (std::size_t i = 0; i < b.x.size(); ++i) projection += b.mass[i] * b.v[i][0] * block.shape[i];
  return projection / block.shape_norm;
}

}  // namespace verification
