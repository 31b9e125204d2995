#pragma once
// The coarse-grained adhesion with the substrate as a local half-space: the cheap alternative
// to the surface-surface double integral of AdhesionTerm (Eq. 9-12), for scenes whose
// substrate is flat on the scale of sigma0 (adhesion.model = "local_gap").
//
// Each quadrature point of the cell's outer surface sees the substrate's top directly below it
// as a flat half-space at the vertical gap g = x_up - h(x_horizontal) (the foot found by the
// tension term's TopSurfaceLocator), and carries the flat law's energy per projected area:
//   Pi = sum_faces sum_q U_c(g_q) (-a_q . e_up),
// U_c the flat surface-surface energy per unit area with the pair cutoff rc
// (flat_energy_with_cutoff: the energy Eq. 9-11 give two flat parallel surfaces), a_q the
// outward area vector of the point (w n dA). Why the signed projected area -a . e_up: by the
// divergence theorem sum over the closed cell surface of U(g) (-n . e_up) dA is the volume
// integral of -dU/dz, the interaction of each cell volume element with the half-space below
// (the body-half-space form of Eq. 7); faces that look up lie more than rc above the substrate
// in every scene here (the cell is 10 um tall, rc = 5 um) and contribute nothing.
//
// Forces are the exact gradient of Pi: on the cell's nodes from U'(g) dg/dx (dg/dx = n_foot =
// e_up - grad h) and from U d(-a . e_up)/dx; on the substrate's nodes the reaction
// -U'(g) (-a . e_up) N_b(xi_foot) n_foot (dg/dy_b = -N_b n_foot: the foot's move along the
// surface does not change h to first order beyond grad h, see tension_term.hpp). Linear
// momentum is conserved exactly; angular momentum is not (the vertical gap singles out e_up),
// which a substrate that stays flat to sigma0 does not feel.
//
// Axisymmetric scenes pass SurfaceGeometry::revolved (fem/face.hpp): a_q is then the ring's
// area vector 2 pi r_q w n dl and Pi the energy of the whole revolved cell, unchanged otherwise.
//
// Cost: one foot per cell point (bins over the substrate's top), against all point pairs within
// rc for the double integral (4.5e5 pairs at the paper's mesh in full contact).
//
// Deep in the repulsive core (g below g_floor = 0.3 sigma0, where U_c is 1e3 times the work of
// adhesion) U_c continues linearly from g_floor, so a point driven through the surface meets a
// finite, steep wall instead of a pole and the integrator reports the run, not a NaN.

#include "adhesion/lennard_jones.hpp"
#include "interfaces/tension_term.hpp"
#include "solver/system.hpp"

#include <string>
#include <vector>

namespace cellspread {

template <int dim>
class LocalGapAdhesionTerm final : public ForceTerm<dim> {
 public:
  using Face = typename Mesh<dim>::Face;

  /// cell_faces: the cell's "outer" faces; substrate_faces: the substrate's "top" faces. law:
  /// densities and the Lennard-Jones pair; cutoff rc (m) > 2 sigma0; order 1..4 Gauss points
  /// per face direction. Throws std::invalid_argument on bad input.
  LocalGapAdhesionTerm(int cell_body, int substrate_body, std::vector<Face> cell_faces,
                       std::vector<Face> substrate_faces, const FlatGapLaw& law, double cutoff, int order = 2,
                       SurfaceGeometry geometry = SurfaceGeometry::planar);

  std::string name() const override { return "adhesion"; }
  void add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  /// "adhesion": the two-mass oscillator of the flat-gap stiffness, as AdhesionTerm.
  std::vector<StepLimit> step_limits(const SystemState<dim>& state) const override;
  /// stored = Pi (J, J/m in 2D), no dissipation.
  TermEnergy energy(const SystemState<dim>& state) const override;
  /// Forces and energy in one pass (the integrator's per-step call).
  TermEvaluation add_forces_and_evaluate(const SystemState<dim>& state, BodyForces<dim>& forces) override {
    return {TermEnergy{evaluate(state, &forces), 0.0, 0.0}, std::nullopt};
  }

 private:
  double evaluate(const SystemState<dim>& state, BodyForces<dim>* forces) const;

  int cell_body_;
  int substrate_body_;
  std::vector<Face> cell_faces_;
  std::vector<Face> substrate_faces_;
  FlatGapLaw law_;
  double cutoff_;
  double gap_floor_;
  int order_;
  SurfaceGeometry geometry_;  ///< planar, or revolved about r = 0 (fem/face.hpp)
  mutable TopSurfaceLocator<dim> locator_;
};

/// The flat law's energy per unit area with the cutoff, continued linearly below `floor`
/// (C1), and its derivative dU/dg. J/m^2 and J/m^3 (per depth in 2D as the flat law is).
struct FlatEnergy {
  double energy = 0.0;
  double derivative = 0.0;
};
FlatEnergy flat_energy_floored(const FlatGapLaw& law, double gap, double cutoff, double floor, int dim);

}  // namespace cellspread
