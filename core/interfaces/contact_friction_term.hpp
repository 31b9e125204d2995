#pragma once
// Tangential friction between the cell's contact faces and the substrate's top: not in the paper,
// whose contact is frictionless (the adhesion of Eq. 9-12 and the tensions act along the gap, so a
// cell on a flat substrate slides freely). A cell that crawls needs something to push against:
// a drag per unit of contact area on each quadrature point q of the cell's outer faces,
//   t_q = -zeta w(g_q) P (v_q - v_f(q)),
// zeta the friction coefficient (Pa s/m), w(g) the tension term's contact weight
// (interfaces/tension_term.hpp: 1 in contact, 0 free), P the horizontal projection, v_q the
// point's velocity and v_f = sum_b N_b(xi) v_b the substrate's at the point's foot. The nodal
// forces are f = -dR/dv of the Rayleigh function
//   R = 1/2 sum_q zeta w(g_q) |a_q| |P (v_q - v_f(q))|^2,
// N_a(q) f_q on the cell face's corners and -N_b(xi) f_q on the foot's face nodes: they sum to
// zero (the friction's reaction is on the substrate), the term stores no energy and dissipates
// 2R >= 0.
//
// Explicit: the forces use the integrator's velocities v^(n-1/2). A damper c between two masses
// is then stable for c dt (1/m_1 + 1/m_2) <= 2; per unit area, the limit is
//   dt = 2 / (zeta (1/m_c + 1/m_s)),  m the smallest areal masses of the cell's outer and the
// substrate's top nodes (adhesion/adhesion_term.hpp, smallest_areal_mass).
// Determinism: per-face buffers filled in parallel, scattered serially in face order.

#include "fem/face.hpp"
#include "interfaces/tension_term.hpp"
#include "solver/system.hpp"

#include <array>
#include <string>
#include <vector>

namespace cellspread {

/// The contact friction's parameters.
struct ContactFrictionParams {
  double zeta = 0.0;                ///< friction coefficient, Pa s/m (traction per unit sliding speed); > 0
  double contact_gap = 0.0;         ///< g_c of the contact weight, m (as the tension term's)
  double contact_transition = 0.0;  ///< T of the contact weight, m; > 0
  int quadrature_order = 2;         ///< Gauss points per face direction, 1..4
};

template <int dim>
class ContactFrictionTerm final : public ForceTerm<dim> {
 public:
  using Face = typename Mesh<dim>::Face;
  static constexpr int nodes_per_face = Mesh<dim>::nodes_per_face;

  /// cell_faces: the cell's "outer" faces (body cell_body); substrate_faces: the substrate's
  /// "top" faces (body substrate_body). Throws std::invalid_argument for zeta not > 0, a
  /// transition not > 0, an order outside 1..4, empty face lists or equal bodies.
  ContactFrictionTerm(int cell_body, std::vector<Face> cell_faces, int substrate_body, std::vector<Face> substrate_faces,
                      const ContactFrictionParams& params);

  std::string name() const override { return "contact_friction"; }
  void add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) override;
  /// {"contact_friction", 2 / (zeta (1/m_c + 1/m_s))}.
  std::vector<StepLimit> step_limits(const SystemState<dim>& state) const override;
  /// stored 0, dissipation_rate 2R (W; W/m in 2D) at the state's velocities.
  TermEnergy energy(const SystemState<dim>& state) const override;

 private:
  /// Per cell point in contact: its force f_q (N) and its foot (face, shape) for the reaction.
  struct PointFriction {
    int foot_face = -1;
    std::array<double, nodes_per_face> foot_shape{};
    Vec<dim> force = Vec<dim>::Zero();
  };
  /// Fills points_ (one per cell face and point) at the state and returns the dissipation 2R.
  double evaluate(const SystemState<dim>& state) const;

  int cell_body_;
  int substrate_body_;
  std::vector<Face> cell_faces_;
  std::vector<Face> substrate_faces_;
  ContactFrictionParams params_;
  int points_per_face_;
  mutable TopSurfaceLocator<dim> locator_;    // work space: its bins follow the substrate's positions
  mutable std::vector<PointFriction> points_;  // per cell face x point, work buffer
  mutable std::vector<double> face_dissipation_;  // per cell face, work buffer
};

}  // namespace cellspread
