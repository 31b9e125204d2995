#include "solver/leapfrog_integrator.hpp"

#include "solver/deterministic_sum.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

namespace cellspread {

namespace {

std::string format_number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", value);
  return text;
}

}  // namespace

template <int dim>
LeapfrogIntegrator<dim>::LeapfrogIntegrator(SystemState<dim>& state, ForceTerms<dim>& terms,
                                            IntegratorOptions options)
    : state_(state), terms_(terms), options_(options), implicit_kick_(state, terms, options_) {
  for (const auto& term : terms_) term_names_.push_back(term->name());
  const std::size_t bodies = state_.bodies.size();
  forces_.resize(bodies);
  spare_x_.resize(bodies);
  spare_v_.resize(bodies);
  for (std::size_t b = 0; b < bodies; ++b) {
    const std::size_t nodes = state_.bodies[b].x.size();
    forces_[b].assign(nodes, Vec<dim>::Zero());
    spare_x_[b].assign(nodes, Vec<dim>::Zero());
    spare_v_[b].assign(nodes, Vec<dim>::Zero());
  }
  ledger_.stored_by_term.assign(terms_.size(), 0.0);
  evaluations_.assign(terms_.size(), TermEvaluation{});
}

template <int dim>
void LeapfrogIntegrator<dim>::compute_forces() {
  for (auto& body_forces : forces_) {
    std::fill(body_forces.begin(), body_forces.end(), Vec<dim>::Zero());
  }
  for (std::size_t t = 0; t < terms_.size(); ++t) evaluations_[t] = terms_[t]->add_forces_and_evaluate(state_, forces_);
}

template <int dim>
void LeapfrogIntegrator<dim>::evaluate_limits() {
  limits_.clear();
  for (const auto& term : terms_) {
    for (const StepLimit& limit : term->step_limits(state_)) limits_.push_back(limit);
  }
  binding_ = cellspread::binding_limit(limits_);
  steps_since_limits_ = 0;
}

template <int dim>
double LeapfrogIntegrator<dim>::choose_dt() const {
  if (options_.fixed_dt > 0.0) return options_.fixed_dt;
  return options_.safety * binding_.dt;
}

template <int dim>
void LeapfrogIntegrator<dim>::prepare() {
  for (BodyState<dim>& body : state_.bodies) {
    for (std::size_t i = 0; i < body.x.size(); ++i) {
      for (int d = 0; d < dim; ++d) {
        if (body.fixed[i] & (1u << d)) body.v[i][d] = 0.0;
      }
    }
  }
  evaluate_limits();
  if (!std::isfinite(binding_.dt) && options_.fixed_dt <= 0.0) {
    throw UnstableStepError("no term limits the time step: set time.dt");
  }
  if (options_.fixed_dt > 0.0 && !options_.allow_unstable) {
    for (const StepLimit& limit : limits_) {
      if (options_.fixed_dt > limit.dt) {
        throw UnstableStepError("time.dt = " + format_number(options_.fixed_dt) +
                                " s exceeds the critical step of " + limit.mechanism + " (" +
                                format_number(limit.dt) + " s" +
                                (limit.body >= 0 ? ", body " + state_.bodies[limit.body].name : std::string()) +
                                (limit.element >= 0 ? ", element " + std::to_string(limit.element) : std::string()) +
                                "); lower it, set time.dt = 0, or set time.allow_unstable = true");
      }
    }
  }
  state_.dt = choose_dt();
  initial_binding_dt_ = binding_.dt;
}

template <int dim>
void LeapfrogIntegrator<dim>::start() {
  compute_forces();

  // Energies at t = 0 use v^0 on both sides of the kinetic form.
  double stored = 0.0;
  previous_dissipation_rate_ = 0.0;
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const TermEnergy& energy = evaluations_[t].energy;
    ledger_.stored_by_term[t] = energy.stored;
    stored += energy.stored;
    previous_dissipation_rate_ += energy.dissipation_rate;
  }
  // The kinetic form that leapfrog conserves, 1/2 m v^(-1/2) . v^(1/2) with
  // v^(+-1/2) = v^0 +- dt/2 f^0/m, is 1/2 m |v^0|^2 - dt^2/8 |f^0|^2 / m (free components):
  // starting from it keeps the balance residual at round-off for an initial displacement too.
  double kinetic = 0.0;
  const double dt2_8 = state_.dt * state_.dt / 8.0;
  for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
    const BodyState<dim>& body = state_.bodies[b];
    if (implicit_kick_.kicks_body(b)) continue;  // booked with its implicit half kick below
    kinetic += deterministic_sum(body.x.size(), [&](std::size_t i) {
      double free_force_squared = 0.0;
      for (int d = 0; d < dim; ++d) {
        if (!(body.fixed[i] & (1u << d))) free_force_squared += forces_[b][i][d] * forces_[b][i][d];
      }
      return 0.5 * body.mass[i] * body.v[i].squaredNorm() - dt2_8 * free_force_squared / body.mass[i];
    });
  }
  // Half kick v^0 -> v^(1/2), implicit in the viscosity where asked. Such a body's kinetic form
  // is 1/2 m v^(-1/2) . v^(1/2) with the mirrored v^(-1/2) = 2 v^0 - v^(1/2) (the explicit
  // formula above is that form too), and the first step books the viscous work of both half
  // kicks, dt w . C w / 2 (see step()).
  const double half = 0.5 * state_.dt;
  pending_implicit_dissipation_ = 0.0;
  for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
    BodyState<dim>& body = state_.bodies[b];
    if (implicit_kick_.kicks_body(b)) {
      double w_dot_cw = 0.0;
      if (!implicit_kick_.start_body(b, half, state_.dt, forces_[b], body.v, spare_v_[b], w_dot_cw)) {
        throw SimulationFailure("the implicit viscosity's conjugate gradients did not converge in " +
                                    std::to_string(options_.implicit_max_iterations) + " iterations at t = 0",
                                0, state_.time);
      }
      const std::vector<Vec<dim>>& start_velocity = body.v;
      const std::vector<Vec<dim>>& half_velocity = spare_v_[b];
      kinetic += 0.5 * deterministic_sum(body.x.size(), [&](std::size_t i) {
        return body.mass[i] * (2.0 * start_velocity[i] - half_velocity[i]).dot(half_velocity[i]);
      });
      std::swap(body.v, spare_v_[b]);
      pending_implicit_dissipation_ += half * w_dot_cw;
      continue;
    }
#pragma omp parallel for schedule(static) if (body.x.size() > kParallelThreshold)
    for (std::size_t i = 0; i < body.x.size(); ++i) {
      const Vec<dim> dv = half / body.mass[i] * forces_[b][i];
      for (int d = 0; d < dim; ++d) {
        if (!(body.fixed[i] & (1u << d))) body.v[i][d] += dv[d];
      }
    }
  }
  ledger_.kinetic = kinetic;
  ledger_.stored = stored;
  ledger_.initial_total = kinetic + stored;
  initial_scale_ = std::fabs(kinetic) + std::fabs(stored);
  ledger_.scale = initial_scale_;
}

template <int dim>
void LeapfrogIntegrator<dim>::fail(const std::string& what, int body, int element) {
  // Restore x^n and v^(n+1/2): the buffers swapped in this step still hold them.
  for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
    std::swap(state_.bodies[b].x, spare_x_[b]);
    std::swap(state_.bodies[b].v, spare_v_[b]);
  }
  const double failed_dt = state_.dt;
  const long long failed_step = state_.step;
  const double failed_time = state_.time;
  state_.step -= 1;
  state_.time -= failed_dt;
  std::string message = "step " + std::to_string(failed_step) + " (t = " + format_number(failed_time) +
                        " s, dt = " + format_number(failed_dt) + " s)";
  if (body >= 0) message += ", body " + state_.bodies[body].name;
  if (element >= 0) message += ", element " + std::to_string(element);
  message += ": " + what;
  throw SimulationFailure(message, failed_step, failed_time);
}

template <int dim>
void LeapfrogIntegrator<dim>::step() {
  const double dt = state_.dt;
  // x^(n+1) = x^n + dt v^(n+1/2), t^(n+1) = t^n + dt.
  drift(dt);
  // f^(n+1) at (x^(n+1), v^(n+1/2)) and the terms' energies there; the step after this one.
  advance_and_evaluate_terms(dt);
  const double next_dt = next_step_size();
  StepSums sums = sum_term_energies();
  // Kick: v^(n+3/2) = v^(n+1/2) + k f / m, k = (dt + next_dt)/2, implicit where the terms ask.
  const double kick = 0.5 * (dt + next_dt);
  if (options_.implicit_viscosity) kick_implicit_bodies(kick, next_dt, sums);
  kick_and_swap_velocities(kick, sums);
  // Checks, the ledger, and the energy checks against it; each failure restores x^n, v^(n+1/2).
  check_state(dt, next_dt, sums);
  book_energies(dt, sums);
  check_energies(sums);
  // Checked last, where the buffers swapped in this step let fail() restore the good state.
  check_step_collapse();
  state_.dt = next_dt;
}

template <int dim>
void LeapfrogIntegrator<dim>::drift(double dt) {
  // Into the spare buffer, then swapped in.
  for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
    BodyState<dim>& body = state_.bodies[b];
    std::vector<Vec<dim>>& next = spare_x_[b];
#pragma omp parallel for schedule(static) if (body.x.size() > kParallelThreshold)
    for (std::size_t i = 0; i < body.x.size(); ++i) {
      // Constrained components have v_d = 0 at all times, so x_d stays where it is.
      next[i] = body.x[i] + dt * body.v[i];
    }
    std::swap(body.x, next);
  }
  state_.time += dt;
  state_.step += 1;
}

template <int dim>
void LeapfrogIntegrator<dim>::advance_and_evaluate_terms(double dt) {
  // Terms with a field of their own (the director) advance it to t^(n+1) before the forces.
  for (auto& term : terms_) term->advance(state_, dt);
  compute_forces();
}

template <int dim>
double LeapfrogIntegrator<dim>::next_step_size() {
  if (++steps_since_limits_ >= options_.limit_check_interval) evaluate_limits();
  return choose_dt();
}

template <int dim>
typename LeapfrogIntegrator<dim>::StepSums LeapfrogIntegrator<dim>::sum_term_energies() {
  // Energies at x^(n+1); dissipation over the step with v^(n+1/2).
  StepSums sums;
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const TermEnergy& energy = evaluations_[t].energy;  // from compute_forces, at this state
    ledger_.stored_by_term[t] = energy.stored;
    sums.stored += energy.stored;
    sums.dissipation_rate += energy.dissipation_rate;
    sums.external_work += energy.external_work;
  }
  return sums;
}

template <int dim>
void LeapfrogIntegrator<dim>::kick_implicit_bodies(double kick, double next_dt, StepSums& sums) {
  // The viscous work over this step, J (see pending_implicit_dissipation). The leapfrog kinetic
  // form changes by 1/2 v^(n+1/2) . (k_n F_n + k_(n+1) F_(n+1)), so the implicit force -C w
  // books 1/2 k_(n+1) v^(n+1/2) . C_(n+1) v^(n+3/2) now and half the previous kick's
  // k_n w_n . C_n w_n (pending from the last step).
  sums.implicit_work = pending_implicit_dissipation_;
  pending_implicit_dissipation_ = 0.0;
  // A step that is no longer finite (every limit NaN: the state has left what the terms can
  // measure) builds no operator; check_state names the failure.
  if (next_dt > 0.0 && std::isfinite(next_dt)) {
    sums.implicit_converged = implicit_kick_.kick_bodies(kick, next_dt, forces_, spare_v_);
  }
  implicit_kick_.finish_step(kick);
  for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
    if (!implicit_kick_.kicks_body(b)) continue;
    sums.implicit_work += 0.5 * kick * implicit_kick_.v_dot_cw(b);
    pending_implicit_dissipation_ += 0.5 * kick * implicit_kick_.w_dot_cw(b);
  }
}

template <int dim>
void LeapfrogIntegrator<dim>::kick_and_swap_velocities(double kick, StepSums& sums) {
  for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
    BodyState<dim>& body = state_.bodies[b];
    const std::vector<Vec<dim>>& force = forces_[b];
    std::vector<Vec<dim>>& next = spare_v_[b];
    if (!implicit_kick_.kicks_body(b)) {
#pragma omp parallel for schedule(static) if (body.x.size() > kParallelThreshold)
      for (std::size_t i = 0; i < body.x.size(); ++i) {
        next[i] = body.v[i] + kick / body.mass[i] * force[i];
        for (int d = 0; d < dim; ++d) {
          if (body.fixed[i] & (1u << d)) next[i][d] = 0.0;
        }
      }
    }
    std::swap(body.v, next);
    // next now holds v^(n+1/2): the kinetic form 1/2 m v^(n+1/2) . v^(n+3/2).
    const double body_kinetic = 0.5 * deterministic_sum(body.x.size(), [&](std::size_t i) {
      return body.mass[i] * next[i].dot(body.v[i]);
    });
    sums.plain_kinetic += 0.5 * deterministic_sum(body.x.size(), [&](std::size_t i) {
      return body.mass[i] * body.v[i].squaredNorm();
    });
    if (!std::isfinite(body_kinetic) && sums.non_finite_body < 0) sums.non_finite_body = static_cast<int>(b);
    sums.kinetic += body_kinetic;
  }
}

template <int dim>
void LeapfrogIntegrator<dim>::check_state(double dt, double next_dt, const StepSums& sums) {
  const bool finite = std::isfinite(sums.stored) && std::isfinite(sums.dissipation_rate) &&
                      std::isfinite(sums.kinetic) && std::isfinite(sums.implicit_work);
  if (!sums.implicit_converged && finite) {
    fail("the implicit viscosity's conjugate gradients did not converge in " +
             std::to_string(options_.implicit_max_iterations) + " iterations (dt = " + format_number(dt) +
             " s): the step is too long for the explicit terms, binding limit " + binding_.mechanism + " at " +
             format_number(binding_.dt) + " s",
         binding_.body, binding_.element);
  }
  if (!finite) {
    // Find the first non-finite node to name it.
    for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
      const BodyState<dim>& body = state_.bodies[b];
      for (std::size_t i = 0; i < body.x.size(); ++i) {
        if (!body.x[i].allFinite() || !body.v[i].allFinite() || !forces_[b][i].allFinite()) {
          fail("non-finite position, velocity or force at node " + std::to_string(i), static_cast<int>(b), -1);
        }
      }
    }
    fail("non-finite energy", sums.non_finite_body, -1);
  }
  for (const TermEvaluation& evaluation : evaluations_) {
    if (const auto& inverted = evaluation.inverted) {
      fail("inverted element (det J = " + format_number(inverted->jacobian) + ")", inverted->body,
           inverted->element);
    }
  }
  // A term without an inversion check of its own (St. Venant-Kirchhoff has no barrier at J = 0)
  // shows an inverted element as a critical step that is not positive (its volume is not).
  if (!(binding_.dt > 0.0) && options_.fixed_dt <= 0.0) {
    fail("inverted element: the critical step of " + binding_.mechanism + " is " + format_number(binding_.dt) +
             " s (the element's volume is no longer positive)",
         binding_.body, binding_.element);
  }
  if (!(next_dt > 0.0) || !std::isfinite(next_dt)) {
    fail("the next step is not finite (dt = " + format_number(next_dt) + " s, binding limit " + binding_.mechanism +
             " at " + format_number(binding_.dt) + " s): a term's critical step can no longer be measured",
         binding_.body, binding_.element);
  }
}

template <int dim>
void LeapfrogIntegrator<dim>::book_energies(double dt, const StepSums& sums) {
  ledger_.kinetic = sums.kinetic;
  ledger_.stored = sums.stored;
  ledger_.external_work = sums.external_work;  // each term reports its cumulative work
  // Trapezoidal in time: the rate over the step is the mean of its ends, which matches the
  // half-step velocities the kick uses (the rectangle rule is off by rate' dt / 2).
  ledger_.dissipated += 0.5 * dt * (sums.dissipation_rate + previous_dissipation_rate_) + sums.implicit_work;
  previous_dissipation_rate_ = sums.dissipation_rate;
  ledger_.residual = sums.kinetic + sums.stored + ledger_.dissipated - ledger_.external_work - ledger_.initial_total;
  // Energy can only enter as external work and leave as dissipation, so the scale a stable
  // run's residual is measured against is the initial energy plus both.
  ledger_.scale = initial_scale_ + ledger_.dissipated + std::fabs(ledger_.external_work);
}

template <int dim>
void LeapfrogIntegrator<dim>::check_energies(const StepSums& sums) {
  if (ledger_.scale > 0.0 && std::fabs(ledger_.residual) > options_.energy_growth_bound * ledger_.scale) {
    fail("energy grew past its bound (balance residual " + format_number(ledger_.residual) + " J against " +
             format_number(ledger_.scale) + " J): the step is unstable, binding limit " + binding_.mechanism +
             " at " + format_number(binding_.dt) + " s",
         binding_.body, binding_.element);
  }
  // For a linear system the leapfrog energy stays constant even when the step is unstable (the
  // unstable mode flips sign each step, so its kinetic form is negative): the plain kinetic
  // energy catches it (see IntegratorOptions::kinetic_blowup_factor).
  if (ledger_.scale > 0.0 && sums.plain_kinetic > options_.kinetic_blowup_factor * ledger_.scale) {
    fail("kinetic energy grew past its bound (" + format_number(sums.plain_kinetic) +
             " J against an energy scale of " + format_number(ledger_.scale) +
             " J): the step is unstable, binding limit " + binding_.mechanism + " at " + format_number(binding_.dt) +
             " s",
         binding_.body, binding_.element);
  }
  // A mode that flips sign every step and grows by g > 1 (forward Euler beyond a damping term's
  // limit: explicit viscosity) keeps the balance closed, because its damping work grows with it,
  // and the scale above follows that work, so neither check trips before the mode overflows. But
  // its kinetic form 1/2 m v^(n+1/2) . v^(n+3/2) is negative and grows without bound, while in a
  // stable leapfrog run it is bounded below by the energy present: a mode at omega dt keeps
  // kinetic form + stored = E, its stored part below E / (1 - (omega dt / 2)^2), so the form stays
  // above -4.3 E at 0.9 of its limit (-49 E at 0.99). The energy present is the initial energy,
  // the external work and what the stored terms have released since t = 0 (the adhesion can give
  // more than the cell held at t = 0); an unstable mode raises the stored energy instead.
  const double released = std::max(0.0, ledger_.initial_total - sums.stored);
  const double energy_present = initial_scale_ + std::fabs(ledger_.external_work) + released;
  if (energy_present > 0.0 && sums.kinetic < -options_.kinetic_blowup_factor * energy_present) {
    fail("the velocities flip sign and grow every step (kinetic form " + format_number(sums.kinetic) +
             " J against an energy present of " + format_number(energy_present) +
             " J): the step is unstable, binding limit " + binding_.mechanism + " at " + format_number(binding_.dt) + " s",
         binding_.body, binding_.element);
  }
}

template <int dim>
void LeapfrogIntegrator<dim>::check_step_collapse() {
  if (binding_.dt < options_.step_collapse_fraction * initial_binding_dt_) {
    fail("the critical step collapsed to " + format_number(binding_.dt) + " s (" +
             format_number(binding_.dt / initial_binding_dt_) + " of its initial " +
             format_number(initial_binding_dt_) + " s, " + binding_.mechanism + "): an element is degenerating",
         binding_.body, binding_.element);
  }
}

template <int dim>
IntegratorState LeapfrogIntegrator<dim>::saved_state() const {
  IntegratorState saved{ledger_,           limits_, binding_, initial_scale_, previous_dissipation_rate_, steps_since_limits_,
                        initial_binding_dt_, pending_implicit_dissipation_, 0.0, {}, 0, 0, {}, {}};
  implicit_kick_.save(saved, spare_v_);
  return saved;
}

template <int dim>
void LeapfrogIntegrator<dim>::resume(const IntegratorState& saved) {
  if (saved.ledger.stored_by_term.size() != terms_.size()) {
    throw std::invalid_argument("LeapfrogIntegrator::resume: the checkpoint has " +
                                std::to_string(saved.ledger.stored_by_term.size()) + " terms, the run " +
                                std::to_string(terms_.size()));
  }
  ledger_ = saved.ledger;
  limits_ = saved.limits;
  binding_ = saved.binding;
  initial_scale_ = saved.initial_scale;
  previous_dissipation_rate_ = saved.previous_dissipation_rate;
  steps_since_limits_ = saved.steps_since_limits;
  initial_binding_dt_ = saved.initial_binding_dt;
  pending_implicit_dissipation_ = saved.pending_implicit_dissipation;
  implicit_kick_.resume(saved, spare_v_);
}

template class LeapfrogIntegrator<2>;
template class LeapfrogIntegrator<3>;

}  // namespace cellspread
