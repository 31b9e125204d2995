#pragma once
// The implicit kick of the leapfrog (solver/leapfrog_integrator.hpp) for the bodies with
// implicit terms. With IntegratorOptions::implicit_viscosity the terms' velocity-linear parts
// f = -C(x) v (ImplicitViscosity, the cell's viscosity) are taken implicitly in the kick (IMEX):
//   (M + k C(x^(n+1))) v^(n+3/2) = M v^(n+1/2) + k f_explicit^(n+1),   k = (dt_n + dt_(n+1))/2,
// solved by preconditioned conjugate gradients (solver/conjugate_gradients.hpp) from v^(n+1/2);
// backward Euler in the viscosity has no stability limit, so those terms drop their viscous limit.
// With IntegratorOptions::implicit_bulk the terms' stiff parts K(x) (the cell's bulk; with
// implicit_substrate_bulk also the substrate's lambda part, in a kick of its own) are
// corrected implicitly too, Newmark's beta = theta, gamma = 1/2 in the leapfrog's form:
//   (M + k C + k theta dt_(n+1) K) v^(n+3/2) = M v^(n+1/2) + k f_explicit^(n+1) + k theta dt_(n+1) K v^(n+1/2),
// i.e. the force f(x^(n+1)) is taken at x^(n+1) + theta (x^(n+2) - 2 x^(n+1) + x^n) to first order:
// unconditionally stable for a linear K when theta >= 1/4, no numerical damping (gamma = 1/2),
// the acoustic modes' periods lengthened instead; those terms drop their acoustic limit.
// The preconditioner is the diagonal of M + k (C + w_K K), w_K = theta dt_(n+1), or with
// implicit_block_preconditioner each node's block of it (fem/nodal_block.hpp). Each body kicks
// alone (its own operator and buffers); the kick writes into the integrator's spare velocity
// buffer, which holds v^(n-1/2) on entry (implicit_extrapolation's v_prev).

#include "solver/system.hpp"

#include <cstddef>
#include <optional>
#include <vector>

namespace cellspread {

struct IntegratorOptions;
struct IntegratorState;

template <int dim>
class ImplicitKick {
 public:
  /// Without options.implicit_viscosity no body kicks here. Otherwise every ImplicitViscosity
  /// term with a viscosity takes it implicitly, its stiffness too with implicit_bulk, and a
  /// stiffness-only term takes its stiffness with implicit_substrate_bulk. Throws
  /// std::invalid_argument for options that ask for a stiffness without implicit_viscosity or
  /// for theta < 1/4. `options` is the owner's and must outlive the kick.
  ImplicitKick(const SystemState<dim>& state, ForceTerms<dim>& terms, const IntegratorOptions& options);

  /// Whether body b has implicit terms: its velocities are kicked here, not by the explicit kick.
  bool kicks_body(std::size_t b) const { return !implicit_terms_[b].empty(); }

  /// The starting half kick of body b, w = v^(1/2) from v = v^0 with k = dt/2 (drift_dt = dt),
  /// counted. Returns false if the iterations ran out; adds -w.F (W) to w_dot_cw.
  bool start_body(std::size_t b, double k, double drift_dt, const std::vector<Vec<dim>>& force,
                  const std::vector<Vec<dim>>& v, std::vector<Vec<dim>>& w, double& w_dot_cw);
  /// The kicks of one step, one per body with implicit terms, from the bodies' v into w[b];
  /// returns whether all converged, and each body's -v.F and -w.F (W) are then v_dot_cw(b) and
  /// w_dot_cw(b). The bodies kick one after the other, each over the whole team.
  bool kick_bodies(double k, double drift_dt, const BodyForces<dim>& forces, std::vector<std::vector<Vec<dim>>>& w);
  /// Books the step's kicks (every body with implicit terms) in the counts and keeps k for the
  /// next kick's extrapolation; called every step, also when kick_bodies was not.
  void finish_step(double k);
  double v_dot_cw(std::size_t b) const { return v_dot_cw_[b]; }
  double w_dot_cw(std::size_t b) const { return w_dot_cw_[b]; }

  /// Its part of a checkpoint: the counts and, with implicit_extrapolation, the last k and the
  /// velocities before that kick (`previous_velocities`: the integrator's spare buffers, which the
  /// kick swapped out).
  void save(IntegratorState& saved, const std::vector<std::vector<Vec<dim>>>& previous_velocities) const;
  /// Continues from a checkpoint's part; without its previous velocities (extrapolation off when
  /// saved, or a checkpoint without them) the next kick starts from v, as a run's first does.
  void resume(const IntegratorState& saved, std::vector<std::vector<Vec<dim>>>& previous_velocities);

  /// Conjugate-gradient iterations of the last kick (the largest over the bodies; 0 without).
  int iterations() const;
  /// Kicks taken and their conjugate-gradient iterations in all, since t = 0 (a resumed run
  /// carries its checkpoint's totals on).
  long long kicks() const { return kicks_; }
  long long iterations_total() const { return iterations_total_; }
  /// Mean conjugate-gradient iterations per kick since t = 0; none without kicks.
  std::optional<double> iterations_per_kick() const {
    if (kicks_ == 0) return std::nullopt;
    return static_cast<double>(iterations_total_) / static_cast<double>(kicks_);
  }
  /// The same mean per body (the cell's and the substrate's kicks solve different operators):
  /// none for a body without kicks, and none at all for a run resumed from a checkpoint that did
  /// not keep the per-body counts (they would cover only part of the run).
  std::vector<std::optional<double>> iterations_per_kick_by_body() const;

 private:
  /// The kick of body b: w solves (M + k C + k w_K K) w = M v + k f + k w_K K v on the free
  /// components (`force` holds f; w_K = theta drift_dt where a term of b took its stiffness
  /// implicitly, else 0; the iterations into kick_buffers_[b].iterations), w starting from v.
  /// Returns false if the iterations ran out; adds -v.F and -w.F (W) to the two sums the ledger
  /// books, F = -C w - w_K K (w - v) the implicit force the kick applied.
  bool kick(std::size_t b, double k, double drift_dt, const std::vector<Vec<dim>>& force, const std::vector<Vec<dim>>& v,
            std::vector<Vec<dim>>& w, double& v_dot_cw, double& w_dot_cw);
  /// -sum of the body's implicit terms' (C + w_K K) w, or of their w_K K w alone, into `into`.
  void sum_implicit_forces(std::size_t b, const std::vector<Vec<dim>>& w, bool stiffness_only,
                           std::vector<Vec<dim>>& into);
  /// Books body b's last kick in the counts.
  void count_kick(std::size_t b);

  const SystemState<dim>& state_;
  const IntegratorOptions& options_;
  std::vector<std::vector<ImplicitViscosity<dim>*>> implicit_terms_;  ///< per body
  std::vector<char> stiffness_implicit_;  ///< per body: a term of it took its stiffness (w_K > 0)
  /// One body's conjugate-gradient buffers: each body with implicit terms has its own.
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
  std::vector<double> v_dot_cw_, w_dot_cw_;  ///< per body, the step's ledger sums (no allocation per step)
  double previous_kick_ = 0.0;  ///< s, the last kick's k (0: none yet; implicit_extrapolation)
  long long kicks_ = 0;
  long long iterations_total_ = 0;
  std::vector<long long> kicks_by_body_, iterations_by_body_;
  bool by_body_counts_cover_run_ = true;  ///< false after resuming from a checkpoint without them
};

}  // namespace cellspread
