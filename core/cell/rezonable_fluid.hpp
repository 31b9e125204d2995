#pragma once
// What the ALE rezone (cell/rezone.hpp) asks of the cell's fluid term after it has moved the
// interior nodes: the fluid's only state besides x and v is the reference volume of each element
// (J_bar = V / V0 sets the pressure kappa ln J_bar), so the term keeps each element's J_bar across
// the move, V0 <- V(x_new) / J_bar(x_old), and recomputes the lumped masses that follow from the
// new V0. The plane and hex kernel (cell/fluid_term.hpp) and the axisymmetric fluid
// (cell/axisymmetric_fluid_term.hpp) both answer it, so one rezone serves every geometry.

#include "mesh/mesh.hpp"

#include <span>

namespace cellspread {

template <int dim>
class RezonableFluid {
 public:
  virtual ~RezonableFluid() = default;
  /// The body whose nodes the rezone moves.
  virtual int body() const = 0;
  /// Re-references every element to x_new keeping its J_bar at x_old (both one entry per node, m).
  virtual void rezone(std::span<const Vec<dim>> x_old, std::span<const Vec<dim>> x_new) = 0;
  /// The lumped masses of the current reference volumes, kg (kg/m in plane strain), written over
  /// `masses` (one per node).
  virtual void lumped_masses_into(std::span<double> masses) const = 0;
};

}  // namespace cellspread
