#pragma once
// The state an explicit Lagrangian step advances, and the interface every force term plugs
// into. Several bodies (cell, substrate) live in one SystemState; each term adds nodal forces
// to any of them, reports its own critical time step, its stored energy and its dissipation.
//
// Adding a term (reference/extending.md has a worked example):
//   1. its physics as pure functions with the formula and equation number in their comments, in
//      the room of the body or interface it belongs to (cell/, substrate/, interfaces/, adhesion/);
//   2. a class deriving ForceTerm<dim>: add_forces (f = -dE/dx, added, never assigned), energy
//      (stored, dissipation rate, external work), step_limits (its own critical step, with the
//      formula in StepLimit's mechanism), and, if it owns state, internal_state for checkpoints;
//   3. its parameters in one section struct (params/parameters.hpp) and one schema row each
//      (params/schema.cpp: unit, range, equation);
//   4. one row of term_recipes (scene/scene.cpp): {name, wanted(context), make(context)}, the
//      term built there from its own section's struct;
//   5. a test that its forces are minus the derivative of its energy (the *ForcesAreMinus-
//      EnergyGradient* tests) and a verification program for its analytic value.

#include "mesh/mesh.hpp"
#include "util/thread_partition.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace cellspread {

/// Loops over fewer items than this run on one thread: a team's fork and barrier cost
/// microseconds, and the vectors a node loop writes must then cross to the other core before
/// the element loops read them. On this 2-vCPU VM the paper's bodies (4,341 and 4,036 nodes)
/// ran their CG node loops faster on one thread (fast settings to 4 us on two threads: 5.71 s
/// with the node loops parallel from 4,096 nodes, 5.17 s serial; 5.36 s on one thread).
inline constexpr std::size_t kParallelThreshold = 32768;

/// total += part, node by node (a term adding its body's forces into the step's sum).
template <int dim>
void add_into(std::vector<Vec<dim>>& total, const std::vector<Vec<dim>>& part) {
#pragma omp parallel for schedule(static) if (total.size() > kParallelThreshold)
  for (std::size_t i = 0; i < total.size(); ++i) total[i] += part[i];
}

/// The `fixed` mask of a node held in every component.
inline constexpr std::uint8_t kAllComponents = 0x7;

/// One deforming body. Velocities live at half steps (central difference): after step n the
/// positions are x^n and the velocities v^(n+1/2).
template <int dim>
struct BodyState {
  std::string name;                  ///< "cell", "substrate"
  Mesh<dim> reference;               ///< reference configuration (t = 0), m
  std::vector<Vec<dim>> x;           ///< current positions x^n, m
  std::vector<Vec<dim>> v;           ///< velocities v^(n+1/2), m/s
  std::vector<double> mass;          ///< lumped nodal masses, kg (per metre of depth in 2D)
  /// Dirichlet constraints per node, a bit per component: bit d set keeps x_d at its value
  /// and v_d = 0 (kAllComponents: a fixed node; one bit: a roller).
  std::vector<std::uint8_t> fixed;
};

template <int dim>
struct SystemState {
  std::vector<BodyState<dim>> bodies;
  long long step = 0;  ///< steps taken
  double time = 0.0;   ///< s
  double dt = 0.0;     ///< the step that will be taken next, s

  int body_index(const std::string& name) const {
    for (std::size_t b = 0; b < bodies.size(); ++b) {
      if (bodies[b].name == name) return static_cast<int>(b);
    }
    return -1;
  }
};

/// Nodal forces, one array per body, N (N per metre of depth in 2D).
template <int dim>
using BodyForces = std::vector<std::vector<Vec<dim>>>;

/// A term's explicit stability limit and where it is reached.
struct StepLimit {
  std::string mechanism;  ///< "cell_acoustic", "cell_viscous", "substrate_acoustic", ...
  double dt = std::numeric_limits<double>::infinity();  ///< s
  int body = -1;
  int element = -1;
  /// How the term computes it, for the report (`cellspread params`): a static string.
  const char* formula = "";
  /// The limit of an explicit stiffness on `body` that adds to the body's other additive ones on
  /// the same nodes (the substrate's elasticity and the tension of its top): binding_limit counts
  /// them together.
  bool additive = false;
};

/// The limit that binds: the smallest of `limits`, where a body's additive limits count as one,
///   dt = 1 / sqrt(sum_i 1 / dt_i^2)
/// (their stiffnesses K_i act on the same lumped masses M; the largest eigenvalue of M^-1 sum_i
/// K_i is at most the sum of theirs, Weyl's inequality, so the sum's critical step is at least
/// this), named by their mechanisms joined with "+", its element the smallest part's. A body
/// with one additive limit keeps it as it is.
inline StepLimit binding_limit(const std::vector<StepLimit>& limits) {
  StepLimit binding;
  for (const StepLimit& limit : limits) {
    if (limit.dt < binding.dt) binding = limit;
  }
  std::vector<int> bodies_seen;
  for (const StepLimit& first : limits) {
    if (!first.additive || std::find(bodies_seen.begin(), bodies_seen.end(), first.body) != bodies_seen.end()) continue;
    bodies_seen.push_back(first.body);
    StepLimit combined = first;
    double inverse_square = 0.0;
    double smallest_part = first.dt;
    int parts = 0;
    for (const StepLimit& limit : limits) {
      if (!limit.additive || limit.body != first.body) continue;
      inverse_square += 1.0 / (limit.dt * limit.dt);
      if (parts++ > 0) combined.mechanism += "+" + limit.mechanism;
      if (limit.dt < smallest_part) {
        smallest_part = limit.dt;
        combined.element = limit.element;
      }
    }
    if (parts < 2) continue;
    combined.dt = 1.0 / std::sqrt(inverse_square);
    combined.formula = "1 / sqrt(sum 1 / dt_i^2) of the parts (their stiffnesses add on the body's nodes)";
    if (combined.dt < binding.dt) binding = combined;
  }
  return binding;
}

/// Critical step of the integrator's leapfrog (solver/leapfrog_integrator.hpp) for one linear
/// mode of angular frequency omega (rad/s; its stiffness explicit) damped at the rate
/// damping_rate = c / m (1/s; its viscosity backward Euler in the IMEX kick, 0 when there is
/// none). Per step the mode's amplitude is multiplied by a root z of
///   (1 + gamma dt) z^2 - (2 + gamma dt - (omega dt)^2) z + 1 = 0,
/// which reaches z = -1 at (omega dt)^2 = 4 + 2 gamma dt:
///   dt_crit = (gamma + sqrt(gamma^2 + 4 omega^2)) / omega^2,
/// 2 / omega without damping (plain leapfrog), about 2 gamma / omega^2 once gamma >> omega (an
/// overdamped mode is stable up to twice its relaxation time). Infinite for omega = 0.
/// Verified on a damped fluid bar (verification/damped_leapfrog_stability_bound.cpp).
inline double damped_leapfrog_critical_step(double omega, double damping_rate) {
  if (!(omega > 0.0)) return std::numeric_limits<double>::infinity();
  return (damping_rate + std::sqrt(damping_rate * damping_rate + 4.0 * omega * omega)) / (omega * omega);
}

/// Energy of one term: what it stores (J), the rate at which it dissipates (W), and the work
/// done on the system so far by its explicit time dependence (J), e.g. the actin tension
/// switching on: the integrator books it as external work so the balance stays closed.
struct TermEnergy {
  double stored = 0.0;
  double dissipation_rate = 0.0;
  double external_work = 0.0;
};

/// An element that can no longer be integrated (inverted or degenerate).
struct ElementFailure {
  int body = -1;
  int element = -1;
  double jacobian = 0.0;  ///< the offending det J (or J_bar)
};

/// Named arrays of a term's mutable state beyond the bodies' x and v (the actin switch's
/// bookkeeping, a director field): what a checkpoint must hold to resume bit for bit.
using TermStateArrays = std::vector<std::pair<std::string, std::vector<double>>>;

/// Vectors as dim consecutive doubles each (checkpoint arrays).
template <int dim>
std::vector<double> flatten_vectors(const std::vector<Vec<dim>>& vectors) {
  std::vector<double> flat;
  flat.reserve(vectors.size() * dim);
  for (const Vec<dim>& v : vectors) flat.insert(flat.end(), v.data(), v.data() + dim);
  return flat;
}

/// The inverse of flatten_vectors; flat.size() must be a multiple of dim.
template <int dim>
std::vector<Vec<dim>> unflatten_vectors(const std::vector<double>& flat) {
  std::vector<Vec<dim>> vectors(flat.size() / dim);
  for (std::size_t i = 0; i < vectors.size(); ++i) {
    for (int d = 0; d < dim; ++d) vectors[i][d] = flat[i * dim + d];
  }
  return vectors;
}

/// The array named `name` in `arrays`, or nullptr.
inline const std::vector<double>* find_state_array(const TermStateArrays& arrays, const std::string& name) {
  for (const auto& [key, values] : arrays) {
    if (key == name) return &values;
  }
  return nullptr;
}

/// What the integrator needs of a term at one state each step, from one call
/// (ForceTerm::add_forces_and_evaluate).
struct TermEvaluation {
  TermEnergy energy;
  std::optional<ElementFailure> inverted;
};

template <int dim>
class ForceTerm {
 public:
  virtual ~ForceTerm() = default;
  virtual std::string name() const = 0;
  /// Adds this term's nodal forces at (x^n, v^(n-1/2)) to `forces` (sized like the bodies).
  virtual void add_forces(const SystemState<dim>& state, BodyForces<dim>& forces) = 0;
  /// Every stability limit this term imposes on the current configuration.
  virtual std::vector<StepLimit> step_limits(const SystemState<dim>& state) const = 0;
  virtual TermEnergy energy(const SystemState<dim>& state) const = 0;
  /// The worst element, if any is inverted (det J <= 0).
  virtual std::optional<ElementFailure> inverted_element(const SystemState<dim>&) const { return std::nullopt; }
  /// add_forces, energy and inverted_element at one state in one call: the integrator's entry
  /// each step. A term whose force pass already holds what the ledger and the inversion check
  /// need (the bulk kernels: the element state) overrides it to do all three in one pass over
  /// its mesh; the results must be those of the three calls (up to round-off where a sum is
  /// regrouped, said where it is).
  virtual TermEvaluation add_forces_and_evaluate(const SystemState<dim>& state, BodyForces<dim>& forces) {
    add_forces(state, forces);
    return {energy(state), inverted_element(state)};
  }
  /// Advances a field the term owns (the director of Eq. 29) from t^n to t^(n+1) = state.time,
  /// called once per step after the drift x^(n+1) = x^n + dt v^(n+1/2) and before the forces
  /// at x^(n+1). Terms without a field of their own do nothing.
  virtual void advance(const SystemState<dim>& /*state*/, double /*dt*/) {}
  /// The term's mutable state for a checkpoint, and its restoration on resume.
  virtual TermStateArrays internal_state() const { return {}; }
  virtual void restore_internal_state(const TermStateArrays& /*arrays*/) {}
};

template <int dim>
using ForceTerms = std::vector<std::unique_ptr<ForceTerm<dim>>>;

/// A term whose forces include a part linear in one body's velocities, f = -C(x) v with C
/// symmetric positive semidefinite (a viscosity), which the integrator may take implicitly
/// (IntegratorOptions::implicit_viscosity: the IMEX step of implicit_kick.hpp). After
/// take_viscosity_implicitly(), the term's add_forces_and_evaluate leaves that part out of its
/// forces and dissipation and its step_limits drop the explicit limit that part imposes; the
/// integrator applies it through viscous_forces.
/// A term may also hand over a stiff part K(x) of its position-dependent forces, the material
/// tangent -df/dx of a stiff potential (the fluid's bulk kappa ln J; IntegratorOptions::
/// implicit_bulk): the operator then is C + w_K K with the weight w_K = theta dt the integrator
/// passes, and the kick's Newmark correction is -w_K K (w - v) (implicit_kick.hpp).
/// A term with no viscosity (C = 0: the substrate's volumetric part, IntegratorOptions::
/// implicit_substrate_bulk) joins the implicit kick only when its stiffness is asked for.
template <int dim>
class ImplicitViscosity {
 public:
  virtual ~ImplicitViscosity() = default;
  /// The body whose velocities C acts on.
  virtual int viscous_body() const = 0;
  /// False for a stiffness-only term: C = 0 and take_viscosity_implicitly does nothing.
  virtual bool has_viscosity() const { return true; }
  virtual void take_viscosity_implicitly() = 0;
  /// Accepts the implicit stiffness; after it the term's step_limits drop the explicit limit K
  /// imposes. False for a term without a stiff part (nothing changes).
  virtual bool take_stiffness_implicitly() { return false; }
  /// Sets C + stiffness_weight K up at the body's current positions (K only after
  /// take_stiffness_implicitly; stiffness_weight in s, >= 0) and writes its diagonal per node
  /// and component, N s/m (N s/m^2 in 2D), over `diagonal`; a non-empty `off_diagonal` also
  /// receives the off-diagonal entries of each node's dim x dim block (fem/nodal_block.hpp).
  virtual void prepare_viscous_operator(const SystemState<dim>& state, double stiffness_weight,
                                        std::span<Vec<dim>> diagonal, std::span<Vec<dim>> off_diagonal) = 0;
  /// -(C + w_K K) w at the positions of the last prepare_viscous_operator, N (N/m in 2D), written over f.
  virtual void viscous_forces(std::span<const Vec<dim>> w, std::span<Vec<dim>> f) = 0;
  /// The stiffness part -w_K K w alone, written over f (zeros for a term without one).
  virtual void stiffness_forces(std::span<const Vec<dim>> /*w*/, std::span<Vec<dim>> f) {
    for (Vec<dim>& value : f) value.setZero();
  }
  /// The split of the body's nodes over the team that viscous_forces follows, for the solver's
  /// node loops to follow too (util/thread_partition.hpp); valid until the next
  /// prepare_viscous_operator. nullptr: the term has none (the loops then run on one thread).
  virtual const ThreadPartition* thread_partition() { return nullptr; }
};

}  // namespace cellspread
