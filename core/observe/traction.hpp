#pragma once
// What traction force microscopy (TFM) reports of a cell on a soft substrate: the displacement
// field u of the substrate's top, the traction field t the substrate's bulk carries there, the
// contractile strain energy U and the net traction force.
//
// The traction is what the bulk balances at the top: the forces f_a that every other term (the
// adhesion of Eq. 9-12, the interface tensions of Eq. 13, 32-38, the optional surface
// elasticity) puts on the top's nodes, per unit of the top's REFERENCE area (TFM measures on the
// undeformed gel):
//   t_a = f_a / A_a,   A_a = int N_a dA   (the node's tributary area; 2 pi r dl in a revolved scene),
// in Pa, with the components a node holds (body.fixed: the side's rollers, the axis) left out:
// their loads go to the supports. At rest f_a = -(the bulk's elastic force on a), so t is the traction a TFM inversion
// of the measured u finds; it includes the gel's own surface tension gamma_ms, which the
// inversion cannot tell from the cell's. With the lumped areas, a uniform pressure p on faces of
// equal size gives t = -p n exactly at every node away from the load's edge.
//   U = 1/2 sum_a f_a . u_a          (J; J per metre of depth in plane strain)
// is the work a linear elastic substrate stores under the loads f (Clapeyron's theorem; TFM
// writes it 1/2 int t . u dA), and
//   F = sum_a f_a                    (N; N/m in plane strain)
// the net traction force: the interface terms' energies are invariant under a common
// translation of cell and substrate, so F is minus their net force on the cell, and a cell
// that moves at a steady speed (no net force on it) leaves F = 0: a momentum check. In a revolved
// scene the rings' radial forces cancel around each ring: F has its axial part alone.

#include "fem/face.hpp"
#include "solver/system.hpp"

#include <span>
#include <vector>

namespace cellspread {

/// The substrate's top as TFM sees it, one snapshot.
template <int dim>
struct SurfaceTraction {
  std::vector<Vec<dim>> traction;      ///< t per node of the body, Pa; zero off the top faces
  std::vector<Vec<dim>> displacement;  ///< u = x - X per node of the body, m
  Vec<dim> net_force = Vec<dim>::Zero();  ///< F = sum_a f_a over the top's nodes, N (N/m in 2D)
  double strain_energy = 0.0;             ///< U = 1/2 sum_a f_a . u_a over the top's nodes, J (J/m in 2D)
};

/// int N_a dA over `faces` in the reference configuration `reference`, per node of the mesh
/// (zero for nodes on none of the faces), m^2 (m in plane strain; the ring's 2 pi r dl revolved).
template <int dim>
std::vector<double> tributary_areas(const Mesh<dim>& reference, const std::vector<typename Mesh<dim>::Face>& faces,
                                    SurfaceGeometry geometry = SurfaceGeometry::planar);

/// The TFM view of `body`'s top `faces` under the nodal forces `forces` (N; N/m in plane strain;
/// one per node of the body) that the terms other than its bulk put on it. Nodes off the faces
/// count for nothing (their t is zero). Throws std::invalid_argument when forces and body differ
/// in size.
template <int dim>
SurfaceTraction<dim> surface_traction(const BodyState<dim>& body, const std::vector<typename Mesh<dim>::Face>& faces,
                                      std::span<const Vec<dim>> forces,
                                      SurfaceGeometry geometry = SurfaceGeometry::planar);

}  // namespace cellspread
