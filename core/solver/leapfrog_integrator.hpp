#pragma once
// Explicit central-difference (leapfrog) integration of several bodies with lumped masses:
//   x^(n+1)     = x^n + dt_n v^(n+1/2)
//   f^(n+1)     = sum of the terms at (x^(n+1), v^(n+1/2))
//   v^(n+3/2)   = v^(n+1/2) + (dt_n + dt_(n+1))/2 * f^(n+1) / m
// started by the half kick v^(1/2) = v^0 + dt_0/2 * f^0 / m. Dirichlet nodes keep x and v = 0.
// With IntegratorOptions::implicit_viscosity the bodies with implicit terms (the cell's viscosity,
// with implicit_bulk its bulk, with implicit_substrate_bulk the substrate's lambda part) take the
// kick implicitly in those parts instead (IMEX, Newmark-corrected bulks: solver/implicit_kick.hpp),
// and those terms drop the critical steps the parts impose.
// The step is fixed or safety x the smallest critical step of all terms; every step is checked
// for non-finite values, inverted elements and energy growth, and a failure names the step,
// time, dt, body and element while the last good state is kept for output.

#include "solver/implicit_kick.hpp"
#include "solver/system.hpp"

#include <stdexcept>
#include <string>
#include <vector>

namespace cellspread {

struct IntegratorOptions {
  double fixed_dt = 0.0;          ///< s; 0: automatic, safety x the smallest critical step
  double safety = 0.5;            ///< fraction of the smallest critical step (automatic dt)
  bool allow_unstable = false;    ///< accept a fixed dt above a critical step
  /// A run fails when |energy balance residual| exceeds this fraction of the energy scale
  /// (initial kinetic + stored, plus what was dissipated or worked in since); a stable run
  /// stays orders of magnitude below.
  double energy_growth_bound = 0.5;
  /// A run fails when the plain kinetic energy 1/2 m |v|^2 exceeds this multiple of the energy
  /// scale: an unstable linear mode keeps the leapfrog energy constant but not |v|. A stable run
  /// near its limit holds up to 1 / (1 - (omega dt / 2)^2) times its energy as kinetic (5.3x at
  /// 0.9 of the limit).
  /// The same factor bounds the leapfrog kinetic form from below (against the energy present):
  /// a sign-flipping mode growing under an explicit damping term (see step()).
  double kinetic_blowup_factor = 100.0;
  int limit_check_interval = 50;  ///< steps between re-evaluations of the critical steps
  /// A run fails when the binding critical step has fallen below this fraction of its value at
  /// t = 0: an element is collapsing, and the run would grind on at ever smaller steps (a 2D
  /// droplet whose contact-line element folded took 1.2 million steps to reach det J < 0).
  double step_collapse_fraction = 1e-3;
  /// Take the ImplicitViscosity terms' viscous parts implicitly (IMEX, solver/implicit_kick.hpp).
  bool implicit_viscosity = false;
  /// The implicit kick's conjugate gradients stop when the preconditioned residual norm is
  /// this fraction of the right-hand side's; a run fails if it takes more than max_iterations.
  double implicit_tolerance = 1e-9;
  int implicit_max_iterations = 500;
  /// Also correct the ImplicitViscosity terms' stiff parts implicitly (Newmark,
  /// solver/implicit_kick.hpp); needs implicit_viscosity (the same conjugate gradients solve both).
  bool implicit_bulk = false;
  /// Newmark's beta for implicit_bulk: 1/4 is the stability bound for the exact tangent; 1/2
  /// leaves room for the tangent's approximations (the geometric part p dB is left out, and K is
  /// taken at x^(n+1)).
  double implicit_bulk_theta = 0.5;
  /// Also correct the substrate's volumetric part (lambda tr(E) of Eq. 31) implicitly, the same
  /// Newmark correction in a kick of the substrate's own (ImplicitViscosity terms without a
  /// viscosity join only with it); needs implicit_viscosity. The substrate's P-wave limit then no
  /// longer binds, its shear waves' does.
  bool implicit_substrate_bulk = false;
  /// Start the implicit kick's conjugate gradients from the last kick's velocity change carried
  /// forward, v + (k / k_prev) (v - v_prev), instead of from v: the same solution to the
  /// tolerance, fewer iterations. The previous velocity and kick are checkpointed.
  bool implicit_extrapolation = false;
  /// Precondition the implicit kick's conjugate gradients with the inverse of each node's
  /// dim x dim block of M + k (C + w_K K) instead of its diagonal (fem/nodal_block.hpp): the
  /// grad-div blocks of elements turned against the axes couple a node's components.
  bool implicit_block_preconditioner = false;
};

/// The energy ledger after the current step, J (J per metre of depth in 2D).
struct EnergyLedger {
  double kinetic = 0.0;         ///< 1/2 sum m v^(n-1/2) . v^(n+1/2): conserved form of leapfrog
  double stored = 0.0;          ///< sum of the terms' stored energies at x^n
  std::vector<double> stored_by_term;
  double dissipated = 0.0;      ///< time integral of the terms' dissipation rates
  double external_work = 0.0;   ///< work done by the terms' explicit time dependence (the actin switch)
  double initial_total = 0.0;   ///< kinetic + stored at t = 0
  double residual = 0.0;        ///< kinetic + stored + dissipated - external_work - initial_total
  double scale = 0.0;           ///< |initial kinetic| + |initial stored| + dissipated + |external work|
};

/// What the integrator carries from step to step besides the SystemState: a checkpoint holds
/// it so that a resumed run takes bitwise the same steps.
struct IntegratorState {
  EnergyLedger ledger;
  std::vector<StepLimit> limits;     ///< every term's limits at the last evaluation
  StepLimit binding;                 ///< the smallest of them
  double initial_scale = 0.0;        ///< J
  double previous_dissipation_rate = 0.0;  ///< W
  long long steps_since_limits = 0;
  double initial_binding_dt = 0.0;   ///< s, the binding critical step at t = 0
  /// J: half the last implicit kick's viscous work k w.C w, booked at the next step
  double pending_implicit_dissipation = 0.0;
  /// implicit_extrapolation: the last kick's k (s; 0 = none yet) and, per body, the velocities
  /// before it, v^(n-1/2) (dim doubles per node; empty for a body without implicit terms)
  double previous_kick = 0.0;
  std::vector<std::vector<double>> previous_velocities;
  long long implicit_kicks = 0;             ///< implicit kicks taken so far
  long long implicit_iterations_total = 0;  ///< their conjugate-gradient iterations in all
  /// The same two counts per body (empty: a checkpoint written before they were kept).
  std::vector<long long> implicit_kicks_by_body, implicit_iterations_by_body;
};

/// A run that cannot go on. what() is the one-line message for the user.
class SimulationFailure : public std::runtime_error {
 public:
  SimulationFailure(const std::string& message, long long step, double time)
      : std::runtime_error(message), step_(step), time_(time) {}
  long long step() const { return step_; }
  double time() const { return time_; }

 private:
  long long step_;
  double time_;
};

/// A fixed dt above a critical step without `allow_unstable`: bad input (exit code 2).
class UnstableStepError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

template <int dim>
class LeapfrogIntegrator {
 public:
  LeapfrogIntegrator(SystemState<dim>& state, ForceTerms<dim>& terms, IntegratorOptions options);
  /// The implicit kick holds a reference to options_: an integrator stays where it was built.
  LeapfrogIntegrator(const LeapfrogIntegrator&) = delete;
  LeapfrogIntegrator& operator=(const LeapfrogIntegrator&) = delete;

  /// Evaluates every term's critical step and chooses dt; changes nothing else. Throws
  /// UnstableStepError for a fixed dt above a critical step (unless allowed).
  void prepare();
  /// Forces and energies at t = 0 from x^0, v^0, then the starting half kick. Call after prepare().
  void start();
  void initialize() {
    prepare();
    start();
  }
  /// One step. Throws SimulationFailure; the state is then the last good one.
  void step();

  /// The integrator's own state after the last step (for a checkpoint).
  IntegratorState saved_state() const;
  /// Continues from a checkpoint instead of prepare() + start(): the SystemState (x, v, dt,
  /// masses) must already be restored. Throws std::invalid_argument if the ledger's term
  /// count does not match the terms.
  void resume(const IntegratorState& saved);

  const EnergyLedger& energies() const { return ledger_; }
  /// Every term's limits at the last evaluation, and the smallest of them.
  const std::vector<StepLimit>& limits() const { return limits_; }
  const StepLimit& binding_limit() const { return binding_; }
  const std::vector<std::string>& term_names() const { return term_names_; }
  const BodyForces<dim>& forces() const { return forces_; }
  /// The implicit kick and its iteration counts (no body kicks there without implicit viscosity).
  const ImplicitKick<dim>& implicit_kick() const { return implicit_kick_; }

 private:
  /// What one step's phases hand on to the checks and the ledger.
  struct StepSums {
    double stored = 0.0;            ///< J, the terms' stored energies at x^(n+1)
    double dissipation_rate = 0.0;  ///< W, at x^(n+1) with v^(n+1/2)
    double external_work = 0.0;     ///< J, cumulative
    double kinetic = 0.0;           ///< J, the kinetic form 1/2 m v^(n+1/2) . v^(n+3/2)
    double plain_kinetic = 0.0;     ///< J, 1/2 m |v^(n+3/2)|^2: grows in an unstable linear mode too
    double implicit_work = 0.0;     ///< J, the implicit viscous work booked this step
    bool implicit_converged = true;
    int non_finite_body = -1;       ///< the first body whose kinetic form is not finite
  };

  /// Forces, energies and inversion checks of every term at the current state, into forces_
  /// and evaluations_ (one add_forces_and_evaluate per term: the ledger is kept every step at
  /// the cost of a few flops per element, not of a second pass over each mesh).
  void compute_forces();
  void evaluate_limits();
  double choose_dt() const;
  [[noreturn]] void fail(const std::string& what, int body, int element);
  /// x^(n+1) = x^n + dt v^(n+1/2) into the spare buffers, swapped in, and the clock to t^(n+1).
  void drift(double dt);
  /// The terms' own fields (the director) to t^(n+1), then every force and energy at x^(n+1).
  void advance_and_evaluate_terms(double dt);
  /// The step after this one: the critical steps re-evaluated every limit_check_interval steps.
  double next_step_size();
  /// The terms' stored energies (per term into the ledger), dissipation rates and external work.
  StepSums sum_term_energies();
  /// The implicit kick of the bodies with implicit terms into spare_v_, and the viscous work it
  /// books this step (half its own, half the last kick's that was pending).
  void kick_implicit_bodies(double kick, double next_dt, StepSums& sums);
  /// The explicit kick of the other bodies into spare_v_, every body's new v swapped in, and the
  /// kinetic forms the ledger and the blow-up checks need.
  void kick_and_swap_velocities(double kick, StepSums& sums);
  /// Fails on what makes the new state unusable: an unconverged implicit kick, a non-finite
  /// value, an inverted element, a next step that is not positive and finite.
  void check_state(double dt, double next_dt, const StepSums& sums);
  /// The energy ledger at x^(n+1): kinetic, stored, external work, dissipation trapezoidal in time.
  void book_energies(double dt, const StepSums& sums);
  /// Fails on energy growth: the balance residual, the plain kinetic energy, a kinetic form
  /// flipping sign and growing, each against its energy scale.
  void check_energies(const StepSums& sums);
  /// Fails when the binding critical step has collapsed against its value at t = 0.
  void check_step_collapse();

  SystemState<dim>& state_;
  ForceTerms<dim>& terms_;
  IntegratorOptions options_;
  ImplicitKick<dim> implicit_kick_;
  BodyForces<dim> forces_;
  std::vector<TermEvaluation> evaluations_;  ///< per term, at the last compute_forces()
  // Spare buffers swapped with the bodies' x and v: the last good state survives a failure.
  std::vector<std::vector<Vec<dim>>> spare_x_, spare_v_;
  std::vector<StepLimit> limits_;
  StepLimit binding_;
  std::vector<std::string> term_names_;
  EnergyLedger ledger_;
  double initial_scale_ = 0.0;
  double previous_dissipation_rate_ = 0.0;  // W, at the end of the previous step
  long long steps_since_limits_ = 0;
  double initial_binding_dt_ = 0.0;  // s
  double pending_implicit_dissipation_ = 0.0;  // J
};

}  // namespace cellspread
