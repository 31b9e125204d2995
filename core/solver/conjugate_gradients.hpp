#pragma once
// The preconditioned conjugate gradients every implicit part solves with: the implicit kick
// (solver/implicit_kick.cpp: M + k (C + w_K K)) and the director's implicit diffusion
// (cell/director_update.cpp: M + dt gamma K). The iteration is written once here; each caller
// supplies its vector operations, so each keeps the summation order that makes its results the
// same bits on any thread count (solver/deterministic_sum.hpp, PartitionedSum) and its own
// fusion of loops.
//
// For A x = b with A symmetric positive definite and the preconditioner P:
//   r0 = b - A x0, z0 = P r0, p0 = z0
//   alpha = (r.z) / (p.A p); x += alpha p; r -= alpha A p; z = P r
//   beta = (r.z)_new / (r.z); p = z + beta p
// until the caller's stopping measure (the preconditioned norm r.z, or |r|^2) is at most `stop`.

namespace cellspread {

/// What the caller's operations report after setting or updating the residual.
struct ConjugateGradientNorms {
  double residual_dot_preconditioned = 0.0;  ///< r . z
  double stopping_measure = 0.0;             ///< compared with `stop`: r . z, or |r|^2
};

struct ConjugateGradientOutcome {
  int iterations = 0;
  bool converged = false;  ///< the stopping measure reached `stop` (false also on a non-positive curvature)
  double residual_dot_preconditioned = 0.0;  ///< r . z at the end
};

/// `operations` provides
///   ConjugateGradientNorms start();          r0, z0 and p0 = z0 from the initial guess
///   double apply_to_direction();             A p into its buffer, returns p . A p
///   ConjugateGradientNorms advance(double);  x += alpha p, r -= alpha A p, z = P r
///   void turn(double beta);                  p = z + beta p
/// It stops at `max_iterations` unconverged; a curvature p . A p that is not positive (an
/// operator that is not positive definite, or not finite) stops it unconverged at once.
template <class Operations>
ConjugateGradientOutcome solve_conjugate_gradients(Operations&& operations, double stop, int max_iterations) {
  ConjugateGradientOutcome outcome;
  ConjugateGradientNorms norms = operations.start();
  double rz = norms.residual_dot_preconditioned;
  outcome.converged = !(norms.stopping_measure > stop);
  while (!outcome.converged && outcome.iterations < max_iterations) {
    const double curvature = operations.apply_to_direction();
    if (!(curvature > 0.0)) break;
    norms = operations.advance(rz / curvature);
    ++outcome.iterations;
    outcome.converged = !(norms.stopping_measure > stop);
    const double beta = norms.residual_dot_preconditioned / rz;
    rz = norms.residual_dot_preconditioned;
    operations.turn(beta);
  }
  outcome.residual_dot_preconditioned = rz;
  return outcome;
}

/// The four operations as four callables: solve_conjugate_gradients(ConjugateGradientSteps{
/// start, apply_to_direction, advance, turn}, stop, max_iterations).
template <class Start, class Apply, class Advance, class Turn>
struct ConjugateGradientSteps {
  Start start_residual;
  Apply apply_operator;
  Advance advance_iterate;
  Turn turn_direction;

  ConjugateGradientNorms start() { return start_residual(); }
  double apply_to_direction() { return apply_operator(); }
  ConjugateGradientNorms advance(double alpha) { return advance_iterate(alpha); }
  void turn(double beta) { turn_direction(beta); }
};

}  // namespace cellspread
