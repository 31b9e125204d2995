#pragma once
// Shared case for the viscous shear-mode programs (viscous_shear_decay,
// implicit_viscous_shear_decay): a block 0 <= x <= 2h, -L/2 <= y <= L/2 (0 <= z <= 2h in 3D) of
// cell fluid, N square (cubic) elements across y and two across x (and z), started with the
// shear mode v_x = U sin(pi y / L), rollers in y on the x-sides (they supply the traction
// sigma_xy e_y there). Header-only; the programs that include it describe the analysis.

#include "cell/fluid_law.hpp"
#include "cell/fluid_term.hpp"
#include "solver/system.hpp"
#include "substrate/elastic_term.hpp"
#include "system_case.hpp"

#include <cmath>
#include <memory>
#include <numbers>
#include <utility>
#include <vector>

namespace verification {

/// The block (one body, one CellFluidTerm) and the mode shape sin(pi y / L) at its nodes.
template <int dim>
struct ShearBlock : SystemCase<dim> {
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
  const Mesh<dim> mesh = box_along<dim>(lower, upper, 1, cells_across, 2);
  ShearBlock<dim> block;
  BodyState<dim> body = fixtures::body_at_rest<dim>("cell", mesh);
  for (const char* side : {"x-", "x+"}) {
    for (const int node : mesh.node_sets.at(side)) body.fixed[node] |= 1u << 1;
  }
  add_body(block, std::move(body), std::make_unique<CellFluidTerm<dim>>(0, mesh, fluid, density, 0.1));
  BodyState<dim>& moving = block.state.bodies[0];
  const double wavenumber = std::numbers::pi / height;
  for (std::size_t i = 0; i < mesh.nodes.size(); ++i) {
    const double s = std::sin(wavenumber * mesh.nodes[i][1]);
    moving.v[i][0] = speed * s;
    block.shape.push_back(s);
    block.shape_norm += moving.mass[i] * s * s;
  }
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
