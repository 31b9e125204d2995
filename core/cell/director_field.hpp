#pragma once
// What the scene and its output ask of the cell's director field (Eq. 25-29, 43-46), whatever the
// geometry: the plane and hex term (cell/nematic_term.hpp) and the axisymmetric one
// (cell/axisymmetric_nematic_term.hpp) are both a DirectorField, so the run loop writes their
// snapshot fields, anchors them to the free surface and carries them through a rezone alike.

#include "cell/director.hpp"
#include "mesh/mesh.hpp"
#include "solver/system.hpp"

#include <algorithm>
#include <functional>
#include <limits>
#include <span>
#include <vector>

namespace cellspread {

/// Which axis n the orientation order parameter of Eq. 46 projects on.
enum class NematicAxis {
  initial,  ///< n = R h(X, 0)/|h(X, 0)| of the element ("the original director field axis", Sec. 2.4)
  current,  ///< n = h/|h| now (the "local nematic axis")
};

/// Per-element output fields at one instant (element means over the Gauss points).
/// Objectivity of Eq. 44 and 46: m0 and the initial axis n0 are material quantities, so they
/// are carried by the element's rotation R (polar decomposition F = R U of the deformation
/// gradient at the element centre): p = m - R m0 and n = R n0. Eq. 44 read literally,
/// m - m0 with m0 fixed in space, would create a dipole under a rigid rotation whenever
/// m0 != 0 (the discrete radial state has a small m0); with R both vanish in a rigid motion.
/// The paper's m0 = 0 makes the two readings agree.
template <int dim>
struct NematicElementFields {
  std::vector<NematicTensor<dim>> stress;  ///< nematic part of sigma (Eq. 25 terms 3-5), Pa
  std::vector<DipoleMoment<dim>> dipole;   ///< m = e_ijk sigma_jk (Eq. 43), Pa
  std::vector<DipoleMoment<dim>> polarization;  ///< p = m - R m0 (Eq. 44), Pa
  std::vector<double> orientation_order;   ///< cos(theta-bar) = p/|p| . n (Eq. 46), -; 0 where p = 0
};

/// Per-node output fields.
template <int dim>
struct NematicNodalFields {
  std::vector<Vec<dim>> director;         ///< h, -
  std::vector<Vec<dim>> molecular_field;  ///< s = -eta lap(h) (Eq. 25), Pa
};

/// The director field as a force term with what the scene needs of it beyond ForceTerm.
template <int dim>
class DirectorField : public ForceTerm<dim> {
 public:
  /// Writes each outer face's contact weight (tension/TensionTerm::contact_weights) for a state.
  using ContactWeightSource = std::function<void(const SystemState<dim>&, std::span<double>)>;

  /// The cell's body index.
  virtual int body() const = 0;
  /// h at every node of the cell, -.
  virtual const std::vector<Vec<dim>>& director() const = 0;
  /// The element fields of Eq. 43-46 at a state (snapshots).
  virtual NematicElementFields<dim> element_fields(const SystemState<dim>& state,
                                                   NematicAxis axis = NematicAxis::initial) = 0;
  /// Holds h = n on the free surface only, the faces' contact weights read from `contact_weights`.
  virtual void anchor_free_surface_only(ContactWeightSource contact_weights) = 0;
  /// The implicit diffusion's solves and their iterations so far (0 when it is off).
  virtual long long diffusion_solves() const = 0;
  virtual long long diffusion_iterations_total() const = 0;
  /// Carries h to the nodes' places after an ALE rezone moved them from x_old to x_new.
  virtual void remap_after_rezone(const Mesh<dim>& mesh, std::span<const Vec<dim>> x_old,
                                  std::span<const Vec<dim>> x_new) = 0;
};

/// The director's step limits, one rule for the plane, hex and (r, z) terms (Eq. 28-29):
/// "landau_ginzburg", 2 eps^2 / (gamma max(3 |h|^2 - 1, 2)) with |h| the largest (the radial
/// rate of -gamma r(h) linearised at |h|, taken at |h| = 1 below it), and unless the diffusion
/// is implicit (backward Euler: no limit, no substeps to size) "director_diffusion",
/// min_e 2 / (gamma element_bound(e)), element_bound(e) a bound on lambda_max(M_e^-1 K_e) as
/// `diffusion_formula` states. `diffusion_limit` receives the diffusion limit itself (infinite
/// when implicit): advance() sizes its substeps from it until the next evaluation. With
/// max_substeps K > 1 the limit reported is K substep_fraction times it
/// ("director_diffusion_substepped").
template <int dim, class ElementBound>
std::vector<StepLimit> director_step_limits(std::span<const Vec<dim>> h, const NematicParams& constants, int body,
                                            int element_count, bool implicit_diffusion, int max_substeps,
                                            double substep_fraction, const char* diffusion_formula,
                                            ElementBound&& element_bound, double& diffusion_limit) {
  double largest_squared = 0.0;
  for (const Vec<dim>& value : h) largest_squared = std::max(largest_squared, value.squaredNorm());
  const double rate_factor = std::max(3.0 * largest_squared - 1.0, 2.0);
  const StepLimit landau{"landau_ginzburg", 2.0 * constants.epsilon * constants.epsilon / (constants.gamma * rate_factor),
                         body, -1, "2 eps^2 / (gamma max(3 |h|^2 - 1, 2)), |h| the largest"};
  StepLimit diffusion{"director_diffusion", std::numeric_limits<double>::infinity(), body, -1, diffusion_formula};
  if (implicit_diffusion) {
    diffusion_limit = diffusion.dt;
    return {landau};
  }
  for (int e = 0; e < element_count; ++e) {
    const double dt = 2.0 / (constants.gamma * element_bound(e));
    if (dt < diffusion.dt) diffusion = StepLimit{"director_diffusion", dt, body, e, diffusion_formula};
  }
  diffusion_limit = diffusion.dt;
  if (max_substeps > 1) {
    diffusion.mechanism = "director_diffusion_substepped";
    diffusion.formula = "0.8 K x the director diffusion's, K = nematic.max_substeps";
    diffusion.dt *= max_substeps * substep_fraction;
  }
  return {diffusion, landau};
}

}  // namespace cellspread
