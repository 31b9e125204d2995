#pragma once
// Explicit central-difference (leapfrog) integration of several bodies with lumped masses:
//   x^(n+1)     = x^n + dt_n v^(n+1/2)
//   f^(n+1)     = sum of the terms at (x^(n+1), v^(n+1/2))
//   v^(n+3/2)   = v^(n+1/2) + (dt_n + dt_(n+1))/2 * f^(n+1) / m
// started by the half kick v^(1/2) = v^0 + dt_0/2 * f^0 / m. Dirichlet nodes keep x and v = 0.
// With IntegratorOptions::implicit_viscosity the terms' velocity-linear parts f = -C(x) v
// (ImplicitViscosity, the cell's viscosity) are taken implicitly in the kick (IMEX):
//   (M + k C(x^(n+1))) v^(n+3/2) = M v^(n+1/2) + k f_explicit^(n+1),   k = (dt_n + dt_(n+1))/2,
// solved by Jacobi-preconditioned conjugate gradients from v^(n+1/2); backward Euler in the
// viscosity has no stability limit, so those terms drop their viscous limit.
// With IntegratorOptions::implicit_bulk the terms' stiff parts K(x) (the cell's bulk; with
// implicit_substrate_bulk also the substrate's lambda part, in a kick of its own) are
// corrected implicitly too, Newmark's beta = theta, gamma = 1/2 in the leapfrog's form:
//   (M + k C + k theta dt_(n+1) K) v^(n+3/2) = M v^(n+1/2) + k f_explicit^(n+1) + k theta dt_(n+1) K v^(n+1/2),
// i.e. the force f(x^(n+1)) is taken at x^(n+1) + theta (x^(n+2) - 2 x^(n+1) + x^n) to first order:
// unconditionally stable for a linear K when theta >= 1/4, no numerical damping (gamma = 1/2),
// the acoustic modes' periods lengthened instead; those terms drop their acoustic limit.
// The step is fixed or safety x the smallest critical step of all terms; every step is checked
// for non-finite values, inverted elements and energy growth, and a failure names the step,
// time, dt, body and element while the last good state is kept for output.

#include "solver/system.hpp"

#include <optional>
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
  /// Take the ImplicitViscosity terms' viscous parts implicitly (IMEX, see the file comment).
  bool implicit_viscosity = false;
  /// The implicit kick's conjugate gradients stop when the preconditioned residual norm is
  /// this fraction of the right-hand side's; a run fails if it takes more than max_iterations.
  double implicit_tolerance = 1e-9;
  int implicit_max_iterations = 500;
  /// Also correct the ImplicitViscosity terms' stiff parts implicitly (Newmark, see the file
  /// comment); needs implicit_viscosity (the same conjugate gradients solve both).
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
class ExplicitIntegrator {
 public:
  ExplicitIntegrator(SystemState<dim>& state, ForceTerms<dim>& terms, IntegratorOptions options);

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
  /// Conjugate-gradient iterations of the last implicit kick (0 without implicit viscosity).
  int implicit_iterations() const { return implicit_iterations_; }
  /// Implicit kicks taken and their conjugate-gradient iterations in all, since t = 0 (a resumed
  /// run carries its checkpoint's totals on).
  long long implicit_kicks() const { return implicit_kicks_; }
  long long implicit_iterations_total() const { return implicit_iterations_total_; }
  /// Mean conjugate-gradient iterations per implicit kick since t = 0; none without implicit kicks.
  std::optional<double> implicit_iterations_per_kick() const {
    if (implicit_kicks_ == 0) return std::nullopt;
    return static_cast<double>(implicit_iterations_total_) / static_cast<double>(implicit_kicks_);
  }
  /// The same mean per body (the cell's and the substrate's kicks solve different operators):
  /// none for a body without implicit kicks, and none at all for a run resumed from a checkpoint
  /// that did not keep the per-body counts (they would cover only part of the run).
  std::vector<std::optional<double>> implicit_iterations_per_kick_by_body() const;

 private:
  /// Forces, energies and inversion checks of every term at the current state, into forces_
  /// and evaluations_ (one add_forces_and_evaluate per term: the ledger is kept every step at
  /// the cost of a few flops per element, not of a second pass over each mesh).
  void compute_forces();
  void evaluate_limits();
  double choose_dt() const;
  void update_energies(double dt_taken);
  [[noreturn]] void fail(const std::string& what, int body, int element);
  /// The implicit kick of body b: w solves (M + k C + k w_K K) w = M v + k f + k w_K K v on the
  /// free components (forces_[b] holds f; w_K = theta drift_dt where a term of b took its
  /// stiffness implicitly, else 0; the iterations into kick_buffers_[b].iterations), w
  /// starting from v. Returns false if the iterations ran out; adds -v.F and -w.F (W) to the two
  /// sums the ledger books, F = -C w - w_K K (w - v) the implicit force the kick applied.
  bool implicit_kick(std::size_t b, double k, double drift_dt, const std::vector<Vec<dim>>& v,
                     std::vector<Vec<dim>>& w, double& v_dot_cw, double& w_dot_cw);
  /// -sum of the body's implicit terms' (C + w_K K) w, or of their w_K K w alone, into `into`.
  void sum_implicit_forces(std::size_t b, const std::vector<Vec<dim>>& w, bool stiffness_only,
                           std::vector<Vec<dim>>& into);
  /// The implicit kicks of step(), one per body with implicit terms, into spare_v_; returns
  /// whether all converged and adds each body's -v.F, -w.F to the sums in body order. Two such
  /// bodies (the cell, the substrate with implicit_substrate_bulk) kick side by side, one thread
  /// each, when the team has two threads and nesting is off: the kicks are independent solves, and
  /// each runs its own node loops in the same order on one thread as on two (bitwise the same).
  bool kick_implicit_bodies(double k, double drift_dt, std::vector<double>& v_dot_cw, std::vector<double>& w_dot_cw);

  SystemState<dim>& state_;
  ForceTerms<dim>& terms_;
  IntegratorOptions options_;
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
  // Implicit viscosity: the terms per body, and the conjugate-gradient buffers (one body's size).
  std::vector<std::vector<ImplicitViscosity<dim>*>> implicit_terms_;
  std::vector<char> stiffness_implicit_;  ///< per body: a term of it took its stiffness (w_K > 0)
  /// One body's conjugate-gradient buffers: each body with implicit terms has its own, so two
  /// bodies' kicks can run side by side (kick_implicit_bodies).
  struct KickBuffers {
    std::vector<Vec<dim>> implicit_force, implicit_part, residual, direction, preconditioned, product, diagonal,
        stiffness_force;
    std::vector<Vec<dim>> applied_force;  ///< f_C'(w) accumulated through the kick's iterations
    /// implicit_block_preconditioner: the operator's nodal off-diagonals (summed, one term's),
    /// and the inverse blocks of M + k (C + w_K K) (fem/nodal_block.hpp's layout)
    std::vector<Vec<dim>> off_diagonal, off_part, inverse_diagonal, inverse_off;
    ThreadPartition whole_body;  ///< one part over the body's nodes: the kick's loops without a term's partition
    int iterations = 0;          ///< the last kick's
  };
  std::vector<KickBuffers> kick_buffers_;  ///< per body (empty buffers for a body without implicit terms)
  std::vector<double> kick_v_dot_cw_, kick_w_dot_cw_;  ///< per body, the kicks' ledger sums (no allocation per step)
  double pending_implicit_dissipation_ = 0.0;  // J
  double previous_kick_ = 0.0;  // s, the last kick's k (0: none yet; implicit_extrapolation)
  int implicit_iterations_ = 0;
  long long implicit_kicks_ = 0;
  long long implicit_iterations_total_ = 0;
  std::vector<long long> implicit_kicks_by_body_, implicit_iterations_by_body_;
  bool by_body_counts_cover_run_ = true;  ///< false after resuming from a checkpoint without them
  /// Books body b's last implicit kick in the counts above.
  void count_kick(std::size_t b);
};

}  // namespace cellspread
