#include "solver/explicit_integrator.hpp"

#include "fem/nodal_block.hpp"
#include "solver/conjugate_gradients.hpp"
#include "solver/deterministic_sum.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <exception>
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
ExplicitIntegrator<dim>::ExplicitIntegrator(SystemState<dim>& state, ForceTerms<dim>& terms,
                                            IntegratorOptions options)
    : state_(state), terms_(terms), options_(options) {
  if (options_.implicit_bulk && !options_.implicit_viscosity) {
    throw std::invalid_argument("ExplicitIntegrator: implicit_bulk needs implicit_viscosity (one solve takes both)");
  }
  if (options_.implicit_substrate_bulk && !options_.implicit_viscosity) {
    throw std::invalid_argument("ExplicitIntegrator: implicit_substrate_bulk needs implicit_viscosity (the kick solves it)");
  }
  if ((options_.implicit_bulk || options_.implicit_substrate_bulk) && !(options_.implicit_bulk_theta >= 0.25)) {
    throw std::invalid_argument("ExplicitIntegrator: implicit_bulk_theta must be >= 1/4 (Newmark's stability bound)");
  }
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
  implicit_terms_.resize(bodies);
  stiffness_implicit_.assign(bodies, 0);
  implicit_kicks_by_body_.assign(bodies, 0);
  implicit_iterations_by_body_.assign(bodies, 0);
  if (options_.implicit_viscosity) {
    for (const auto& term : terms_) {
      if (auto* implicit = dynamic_cast<ImplicitViscosity<dim>*>(term.get())) {
        const auto body = static_cast<std::size_t>(implicit->viscous_body());
        if (implicit->has_viscosity()) {
          implicit->take_viscosity_implicitly();
          if (options_.implicit_bulk && implicit->take_stiffness_implicitly()) stiffness_implicit_[body] = 1;
        } else if (options_.implicit_substrate_bulk && implicit->take_stiffness_implicitly()) {
          stiffness_implicit_[body] = 1;
        } else {
          continue;  // a stiffness-only term stays explicit unless its stiffness is asked for
        }
        implicit_terms_[body].push_back(implicit);
      }
    }
    kick_buffers_.resize(bodies);
    for (std::size_t b = 0; b < bodies; ++b) {
      if (implicit_terms_[b].empty()) continue;
      KickBuffers& buffers = kick_buffers_[b];
      for (auto* buffer : {&buffers.implicit_force, &buffers.implicit_part, &buffers.residual, &buffers.direction,
                           &buffers.preconditioned, &buffers.product, &buffers.diagonal, &buffers.stiffness_force,
                           &buffers.applied_force}) {
        buffer->assign(state_.bodies[b].x.size(), Vec<dim>::Zero());
      }
      if (options_.implicit_block_preconditioner) {
        for (auto* buffer : {&buffers.off_diagonal, &buffers.off_part, &buffers.inverse_diagonal, &buffers.inverse_off}) {
          buffer->assign(state_.bodies[b].x.size(), Vec<dim>::Zero());
        }
      }
    }
  }
}

template <int dim>
void ExplicitIntegrator<dim>::sum_implicit_forces(std::size_t b, const std::vector<Vec<dim>>& w, bool stiffness_only,
                                                  std::vector<Vec<dim>>& into) {
  const std::size_t nodes = state_.bodies[b].x.size();
  const std::span<const Vec<dim>> velocities(w.data(), nodes);
  const std::span<Vec<dim>> total(into.data(), nodes);
  const std::span<Vec<dim>> part(kick_buffers_[b].implicit_part.data(), nodes);
  for (std::size_t t = 0; t < implicit_terms_[b].size(); ++t) {
    ImplicitViscosity<dim>& term = *implicit_terms_[b][t];
    const std::span<Vec<dim>> out = t == 0 ? total : part;
    if (stiffness_only) {
      term.stiffness_forces(velocities, out);
    } else {
      term.viscous_forces(velocities, out);
    }
    if (t > 0) {
      for (std::size_t i = 0; i < nodes; ++i) total[i] += part[i];
    }
  }
}

template <int dim>
bool ExplicitIntegrator<dim>::implicit_kick(std::size_t b, double k, double drift_dt, const std::vector<Vec<dim>>& v,
                                            std::vector<Vec<dim>>& w, double& v_dot_cw, double& w_dot_cw) {
  const BodyState<dim>& body = state_.bodies[b];
  KickBuffers& buffers = kick_buffers_[b];
  const std::size_t nodes = body.x.size();
  const auto free_component = [&](std::size_t i, int d) { return !(body.fixed[i] & (1u << d)); };
  // C + w_K K at x^(n+1), and the Jacobi preconditioner: the diagonal of M + k (C + w_K K) (with
  // implicit_block_preconditioner each node's block of it).
  const double stiffness_weight = stiffness_implicit_[b] ? options_.implicit_bulk_theta * drift_dt : 0.0;
  const bool blocks = options_.implicit_block_preconditioner;
  std::fill(buffers.diagonal.begin(), buffers.diagonal.begin() + static_cast<std::ptrdiff_t>(nodes), Vec<dim>::Zero());
  if (blocks) std::fill(buffers.off_diagonal.begin(), buffers.off_diagonal.end(), Vec<dim>::Zero());
  for (ImplicitViscosity<dim>* term : implicit_terms_[b]) {
    term->prepare_viscous_operator(state_, stiffness_weight, std::span<Vec<dim>>(buffers.implicit_part.data(), nodes),
                                   blocks ? std::span<Vec<dim>>(buffers.off_part.data(), nodes) : std::span<Vec<dim>>());
    for (std::size_t i = 0; i < nodes; ++i) buffers.diagonal[i] += buffers.implicit_part[i];
    if (blocks) {
      for (std::size_t i = 0; i < nodes; ++i) buffers.off_diagonal[i] += buffers.off_part[i];
    }
  }
  // The node loops below follow the operator's owner-computes partition (util/thread_partition.hpp):
  // each thread updates the node vectors of the nodes whose forces it gathers, so the operator's
  // next pass reads what the same core wrote. Every node is computed alone and the dot products
  // sum fixed blocks in order (PartitionedSum): the same bits for any team size.
  const ThreadPartition* partition = nullptr;
  for (ImplicitViscosity<dim>* term : implicit_terms_[b]) {
    const ThreadPartition* candidate = term->thread_partition();
    if (candidate != nullptr && static_cast<std::size_t>(candidate->node_begin.back()) == nodes) {
      partition = candidate;
      break;
    }
  }
  if (partition == nullptr) {
    if (buffers.whole_body.node_begin.size() != 2 || buffers.whole_body.node_begin[1] != static_cast<int>(nodes)) {
      buffers.whole_body = ThreadPartition{1, {0, static_cast<int>(nodes)}, {}};
    }
    partition = &buffers.whole_body;
  }
  const auto node_range = [&](int part) {
    return std::pair{static_cast<std::size_t>(partition->node_begin[static_cast<std::size_t>(part)]),
                     static_cast<std::size_t>(partition->node_begin[static_cast<std::size_t>(part) + 1])};
  };
  // A loop over each part's nodes, then a dot product of what it wrote, in one parallel region.
  const auto loop_then_dot = [&](auto&& loop, auto&& term) {
    PartitionedSum sum(nodes, *partition);
    for_each_part_twice(
        *partition,
        [&](int part) {
          const auto [begin, end] = node_range(part);
          loop(begin, end);
        },
        [&](int part) { sum.add_part(part, term); });
    return sum.total();
  };
  const auto zero_fixed = [&](std::size_t i, Vec<dim>& value) {
    for (int d = 0; d < dim; ++d) {
      if (!free_component(i, d)) value[d] = 0.0;
    }
  };
  // The Jacobi preconditioner z = r / diag(M + k C'), or z = B^-1 r with B node i's block of
  // M + k C' (on a node's free components: its fixed ones keep a zero residual).
  if (blocks) {
    constexpr unsigned all_components = (1u << dim) - 1u;
    for_each_node_range(*partition, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        const SymmetricBlock<dim> block{Vec<dim>::Constant(body.mass[i]) + k * buffers.diagonal[i], k * buffers.off_diagonal[i]};
        const SymmetricBlock<dim> inverse = block.restricted_to(~static_cast<unsigned>(body.fixed[i]) & all_components).inverse();
        buffers.inverse_diagonal[i] = inverse.diagonal;
        buffers.inverse_off[i] = inverse.off;
      }
    });
  }
  const auto precondition = [&](std::size_t i) {
    if (blocks) {
      buffers.preconditioned[i] = SymmetricBlock<dim>{buffers.inverse_diagonal[i], buffers.inverse_off[i]}.apply(buffers.residual[i]);
      return;
    }
    const Vec<dim> diagonal = Vec<dim>::Constant(body.mass[i]) + k * buffers.diagonal[i];
    buffers.preconditioned[i] = buffers.residual[i].cwiseQuotient(diagonal);
  };
  const auto residual_dot_preconditioned = [&](std::size_t i) { return buffers.residual[i].dot(buffers.preconditioned[i]); };
  // The Newmark correction's known part k w_K K v = -k f_K(v) joins the right-hand side; for a
  // body whose stiffness is not taken implicitly f_K is zero and the kick is the viscosity's
  // alone, bit for bit.
  const bool with_stiffness = stiffness_weight > 0.0;
  if (with_stiffness) sum_implicit_forces(b, v, true, buffers.stiffness_force);
  // The initial guess: v, or with implicit_extrapolation v + (k / k_prev) (v - v_prev), the last
  // kick's velocity change scaled to this one (w holds v_prev on entry: the integrator's spare
  // velocity buffer). With it the right-hand side's preconditioned norm, for the stopping test.
  const bool extrapolate = options_.implicit_extrapolation && previous_kick_ > 0.0;
  const double ratio = extrapolate ? k / previous_kick_ : 0.0;
  const double rhs_norm_squared = loop_then_dot(
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
          w[i] = extrapolate ? Vec<dim>(v[i] + ratio * (v[i] - w[i])) : v[i];
          zero_fixed(i, w[i]);
          buffers.residual[i] = body.mass[i] * v[i] + k * forces_[b][i];
          if (with_stiffness) buffers.residual[i] -= k * buffers.stiffness_force[i];
          zero_fixed(i, buffers.residual[i]);
          precondition(i);
        }
      },
      residual_dot_preconditioned);
  // A p = M p + k C p = M p - k f_visc(p) on the free components; r0 = rhs - A w0. The stop:
  // the preconditioned residual norm at implicit_tolerance of the right-hand side's.
  const auto as_norms = [](double rz) { return ConjugateGradientNorms{rz, rz}; };
  const ConjugateGradientOutcome outcome = solve_conjugate_gradients(
      ConjugateGradientSteps{
          [&] {
            sum_implicit_forces(b, w, false, buffers.implicit_force);
            return as_norms(loop_then_dot(
                [&](std::size_t begin, std::size_t end) {
                  for (std::size_t i = begin; i < end; ++i) {
                    // r0 = M (v - w0) + k (f + f_C'(w0) - f_K(v)), C' = C + w_K K; for w0 = v the
                    // stiffness parts cancel to k (f + f_C(v)).
                    buffers.residual[i] = k * (forces_[b][i] + buffers.implicit_force[i]);
                    if (with_stiffness) buffers.residual[i] -= k * buffers.stiffness_force[i];
                    if (extrapolate) buffers.residual[i] += body.mass[i] * (v[i] - w[i]);
                    zero_fixed(i, buffers.residual[i]);
                    precondition(i);
                    buffers.direction[i] = buffers.preconditioned[i];
                    buffers.applied_force[i] = buffers.implicit_force[i];
                  }
                },
                residual_dot_preconditioned));
          },
          [&] {
            sum_implicit_forces(b, buffers.direction, false, buffers.implicit_force);
            return loop_then_dot(
                [&](std::size_t begin, std::size_t end) {
                  for (std::size_t i = begin; i < end; ++i) {
                    buffers.product[i] = body.mass[i] * buffers.direction[i] - k * buffers.implicit_force[i];
                    zero_fixed(i, buffers.product[i]);
                  }
                },
                [&](std::size_t i) { return buffers.direction[i].dot(buffers.product[i]); });
          },
          [&](double alpha) {
            return as_norms(loop_then_dot(
                [&](std::size_t begin, std::size_t end) {
                  for (std::size_t i = begin; i < end; ++i) {
                    w[i] += alpha * buffers.direction[i];
                    buffers.applied_force[i] += alpha * buffers.implicit_force[i];  // f_C'(w), as w is updated
                    buffers.residual[i] -= alpha * buffers.product[i];
                    precondition(i);
                  }
                },
                residual_dot_preconditioned));
          },
          [&](double beta) {
            for_each_node_range(*partition, [&](std::size_t begin, std::size_t end) {
              for (std::size_t i = begin; i < end; ++i) buffers.direction[i] = buffers.preconditioned[i] + beta * buffers.direction[i];
            });
          }},
      options_.implicit_tolerance * options_.implicit_tolerance * rhs_norm_squared, options_.implicit_max_iterations);
  const int iterations = outcome.iterations;
  const bool converged = outcome.converged;
  const double rz = outcome.residual_dot_preconditioned;
  buffers.iterations = iterations;
  // The ledger's viscous work: -v . F and -w . F, F = f_C'(w) - f_K(v) the force applied. The
  // operator is linear, so f_C'(w) = f_C'(w0) + sum alpha f_C'(p) was accumulated alongside w
  // (equal up to round-off, which only the ledger sees): no apply of its own.
  if (with_stiffness) {
    for_each_node_range(*partition, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) buffers.applied_force[i] -= buffers.stiffness_force[i];
    });
  }
  v_dot_cw -= deterministic_sum(nodes, *partition, [&](std::size_t i) { return v[i].dot(buffers.applied_force[i]); });
  w_dot_cw -= deterministic_sum(nodes, *partition, [&](std::size_t i) { return w[i].dot(buffers.applied_force[i]); });
  return converged && std::isfinite(rz);
}

template <int dim>
bool ExplicitIntegrator<dim>::kick_implicit_bodies(double k, double drift_dt, std::vector<double>& v_dot_cw,
                                                   std::vector<double>& w_dot_cw) {
  const std::size_t bodies = state_.bodies.size();
  v_dot_cw.assign(bodies, 0.0);
  w_dot_cw.assign(bodies, 0.0);
  std::array<std::size_t, 2> pair{};
  std::size_t implicit_bodies = 0;
  for (std::size_t b = 0; b < bodies; ++b) {
    if (implicit_terms_[b].empty()) continue;
    if (implicit_bodies < pair.size()) pair[implicit_bodies] = b;
    ++implicit_bodies;
  }
  const auto kick_body = [&](std::size_t b) {
    return implicit_kick(b, k, drift_dt, state_.bodies[b].v, spare_v_[b], v_dot_cw[b], w_dot_cw[b]);
  };
  // Side by side only where each kick's own parallel loops then run on its thread alone (nesting
  // off): with nesting on they would each start a team of their own on the same two cores.
  const bool side_by_side = implicit_bodies == 2 && omp_get_max_threads() >= 2 && !omp_in_parallel() &&
                            omp_get_max_active_levels() <= 1;
  if (!side_by_side) {
    bool converged = true;
    for (std::size_t b = 0; b < bodies; ++b) {
      if (!implicit_terms_[b].empty()) converged = kick_body(b) && converged;
    }
    return converged;
  }
  std::array<bool, 2> converged{false, false};
  std::array<std::exception_ptr, 2> errors{};
#pragma omp parallel num_threads(2)
  {
    const int slot = omp_get_thread_num();
    if (slot < 2) {
      try {
        converged[slot] = kick_body(pair[slot]);
      } catch (...) {
        errors[slot] = std::current_exception();
      }
    }
  }
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }
  return converged[0] && converged[1];
}

template <int dim>
void ExplicitIntegrator<dim>::compute_forces() {
  for (auto& body_forces : forces_) {
    std::fill(body_forces.begin(), body_forces.end(), Vec<dim>::Zero());
  }
  for (std::size_t t = 0; t < terms_.size(); ++t) evaluations_[t] = terms_[t]->add_forces_and_evaluate(state_, forces_);
}

template <int dim>
void ExplicitIntegrator<dim>::evaluate_limits() {
  limits_.clear();
  for (const auto& term : terms_) {
    for (const StepLimit& limit : term->step_limits(state_)) limits_.push_back(limit);
  }
  binding_ = StepLimit{};
  for (const StepLimit& limit : limits_) {
    if (limit.dt < binding_.dt) binding_ = limit;
  }
  steps_since_limits_ = 0;
}

template <int dim>
double ExplicitIntegrator<dim>::choose_dt() const {
  if (options_.fixed_dt > 0.0) return options_.fixed_dt;
  return options_.safety * binding_.dt;
}

template <int dim>
void ExplicitIntegrator<dim>::prepare() {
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
void ExplicitIntegrator<dim>::start() {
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
    if (!implicit_terms_[b].empty()) continue;  // booked with its implicit half kick below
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
  implicit_iterations_ = 0;
  pending_implicit_dissipation_ = 0.0;
  for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
    BodyState<dim>& body = state_.bodies[b];
    if (!implicit_terms_[b].empty()) {
      double v_dot_cw = 0.0;
      double w_dot_cw = 0.0;
      const bool converged = implicit_kick(b, half, state_.dt, body.v, spare_v_[b], v_dot_cw, w_dot_cw);
      count_kick(b);
      if (!converged) {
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
      previous_kick_ = half;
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
void ExplicitIntegrator<dim>::fail(const std::string& what, int body, int element) {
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
void ExplicitIntegrator<dim>::step() {
  const double dt = state_.dt;
  // Drift: x^(n+1) = x^n + dt v^(n+1/2), into the spare buffer, then swapped in.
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

  // Terms with a field of their own (the director) advance it to t^(n+1) before the forces.
  for (auto& term : terms_) term->advance(state_, dt);
  compute_forces();
  if (++steps_since_limits_ >= options_.limit_check_interval) evaluate_limits();
  const double next_dt = choose_dt();

  // Energies at x^(n+1); dissipation over the step with v^(n+1/2).
  double stored = 0.0;
  double dissipation_rate = 0.0;
  double external_work = 0.0;
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const TermEnergy& energy = evaluations_[t].energy;  // from compute_forces, at this state
    ledger_.stored_by_term[t] = energy.stored;
    stored += energy.stored;
    dissipation_rate += energy.dissipation_rate;
    external_work += energy.external_work;
  }

  // Kick: v^(n+3/2) = v^(n+1/2) + (dt + next_dt)/2 f / m, into the spare buffer, swapped in.
  const double kick = 0.5 * (dt + next_dt);
  double kinetic = 0.0;
  double plain_kinetic = 0.0;  // 1/2 m |v^(n+3/2)|^2: grows in an unstable linear mode too
  bool finite = std::isfinite(stored) && std::isfinite(dissipation_rate);
  int bad_body = -1;
  // Implicit viscosity: the viscous work over this step, J (see pending_implicit_dissipation).
  // The leapfrog kinetic form changes by 1/2 v^(n+1/2) . (k_n F_n + k_(n+1) F_(n+1)), so the
  // implicit force -C w books 1/2 k_(n+1) v^(n+1/2) . C_(n+1) v^(n+3/2) now and half the
  // previous kick's k_n w_n . C_n w_n (pending from the last step).
  double implicit_work = 0.0;
  bool implicit_converged = true;
  if (options_.implicit_viscosity) {
    implicit_work = pending_implicit_dissipation_;
    pending_implicit_dissipation_ = 0.0;
    std::vector<double>& v_dot_cw = kick_v_dot_cw_;
    std::vector<double>& w_dot_cw = kick_w_dot_cw_;
    // A step that is no longer finite (every limit NaN: the state has left what the terms can
    // measure) builds no operator; the checks below name the failure.
    if (next_dt > 0.0 && std::isfinite(next_dt)) implicit_converged = kick_implicit_bodies(kick, next_dt, v_dot_cw, w_dot_cw);
    implicit_iterations_ = 0;
    for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
      if (implicit_terms_[b].empty()) continue;
      count_kick(b);
      implicit_work += 0.5 * kick * v_dot_cw[b];
      pending_implicit_dissipation_ += 0.5 * kick * w_dot_cw[b];
    }
    previous_kick_ = kick;
  }
  for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
    BodyState<dim>& body = state_.bodies[b];
    const std::vector<Vec<dim>>& force = forces_[b];
    std::vector<Vec<dim>>& next = spare_v_[b];
    if (implicit_terms_[b].empty()) {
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
    plain_kinetic += 0.5 * deterministic_sum(body.x.size(), [&](std::size_t i) {
      return body.mass[i] * body.v[i].squaredNorm();
    });
    if (!std::isfinite(body_kinetic) && bad_body < 0) bad_body = static_cast<int>(b);
    kinetic += body_kinetic;
  }
  finite = finite && std::isfinite(kinetic) && std::isfinite(implicit_work);
  if (!implicit_converged && finite) {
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
    fail("non-finite energy", bad_body, -1);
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

  ledger_.kinetic = kinetic;
  ledger_.stored = stored;
  ledger_.external_work = external_work;  // each term reports its cumulative work
  // Trapezoidal in time: the rate over the step is the mean of its ends, which matches the
  // half-step velocities the kick uses (the rectangle rule is off by rate' dt / 2).
  ledger_.dissipated += 0.5 * dt * (dissipation_rate + previous_dissipation_rate_) + implicit_work;
  previous_dissipation_rate_ = dissipation_rate;
  ledger_.residual = kinetic + stored + ledger_.dissipated - ledger_.external_work - ledger_.initial_total;
  // Energy can only enter as external work and leave as dissipation, so the scale a stable
  // run's residual is measured against is the initial energy plus both.
  ledger_.scale = initial_scale_ + ledger_.dissipated + std::fabs(ledger_.external_work);
  if (ledger_.scale > 0.0 && std::fabs(ledger_.residual) > options_.energy_growth_bound * ledger_.scale) {
    fail("energy grew past its bound (balance residual " + format_number(ledger_.residual) + " J against " +
             format_number(ledger_.scale) + " J): the step is unstable, binding limit " + binding_.mechanism +
             " at " + format_number(binding_.dt) + " s",
         binding_.body, binding_.element);
  }
  // For a linear system the leapfrog energy stays constant even when the step is unstable (the
  // unstable mode flips sign each step, so its kinetic form is negative): the plain kinetic
  // energy catches it (see IntegratorOptions::kinetic_blowup_factor).
  if (ledger_.scale > 0.0 && plain_kinetic > options_.kinetic_blowup_factor * ledger_.scale) {
    fail("kinetic energy grew past its bound (" + format_number(plain_kinetic) + " J against an energy scale of " +
             format_number(ledger_.scale) + " J): the step is unstable, binding limit " + binding_.mechanism +
             " at " + format_number(binding_.dt) + " s",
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
  const double released = std::max(0.0, ledger_.initial_total - stored);
  const double energy_present = initial_scale_ + std::fabs(ledger_.external_work) + released;
  if (energy_present > 0.0 && kinetic < -options_.kinetic_blowup_factor * energy_present) {
    fail("the velocities flip sign and grow every step (kinetic form " + format_number(kinetic) +
             " J against an energy present of " + format_number(energy_present) +
             " J): the step is unstable, binding limit " + binding_.mechanism + " at " + format_number(binding_.dt) + " s",
         binding_.body, binding_.element);
  }
  // Checked last, where the buffers swapped in this step let fail() restore the good state.
  if (binding_.dt < options_.step_collapse_fraction * initial_binding_dt_) {
    fail("the critical step collapsed to " + format_number(binding_.dt) + " s (" +
             format_number(binding_.dt / initial_binding_dt_) + " of its initial " +
             format_number(initial_binding_dt_) + " s, " + binding_.mechanism + "): an element is degenerating",
         binding_.body, binding_.element);
  }
  state_.dt = next_dt;
}

template <int dim>
void ExplicitIntegrator<dim>::count_kick(std::size_t b) {
  const int iterations = kick_buffers_[b].iterations;
  implicit_iterations_ = std::max(implicit_iterations_, iterations);
  implicit_kicks_ += 1;
  implicit_iterations_total_ += iterations;
  implicit_kicks_by_body_[b] += 1;
  implicit_iterations_by_body_[b] += iterations;
}

template <int dim>
std::vector<std::optional<double>> ExplicitIntegrator<dim>::implicit_iterations_per_kick_by_body() const {
  if (!by_body_counts_cover_run_) return {};
  std::vector<std::optional<double>> means(implicit_kicks_by_body_.size());
  for (std::size_t b = 0; b < means.size(); ++b) {
    if (implicit_kicks_by_body_[b] > 0) {
      means[b] = static_cast<double>(implicit_iterations_by_body_[b]) / static_cast<double>(implicit_kicks_by_body_[b]);
    }
  }
  return means;
}

template <int dim>
IntegratorState ExplicitIntegrator<dim>::saved_state() const {
  IntegratorState saved{ledger_,           limits_, binding_, initial_scale_, previous_dissipation_rate_, steps_since_limits_,
                        initial_binding_dt_, pending_implicit_dissipation_, 0.0, {}, implicit_kicks_,
                        implicit_iterations_total_, {}, {}};
  if (by_body_counts_cover_run_) {
    saved.implicit_kicks_by_body = implicit_kicks_by_body_;
    saved.implicit_iterations_by_body = implicit_iterations_by_body_;
  }
  if (options_.implicit_extrapolation && previous_kick_ > 0.0) {
    // The spare velocity buffer of a body with implicit terms holds v^(n-1/2), the extrapolation's
    // v_prev (the kick swapped it out).
    saved.previous_kick = previous_kick_;
    saved.previous_velocities.resize(state_.bodies.size());
    for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
      if (!implicit_terms_[b].empty()) saved.previous_velocities[b] = flatten_vectors<dim>(spare_v_[b]);
    }
  }
  return saved;
}

template <int dim>
void ExplicitIntegrator<dim>::resume(const IntegratorState& saved) {
  if (saved.ledger.stored_by_term.size() != terms_.size()) {
    throw std::invalid_argument("ExplicitIntegrator::resume: the checkpoint has " +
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
  implicit_kicks_ = saved.implicit_kicks;
  implicit_iterations_total_ = saved.implicit_iterations_total;
  by_body_counts_cover_run_ = saved.implicit_kicks_by_body.size() == state_.bodies.size() &&
                              saved.implicit_iterations_by_body.size() == state_.bodies.size();
  if (by_body_counts_cover_run_) {
    implicit_kicks_by_body_ = saved.implicit_kicks_by_body;
    implicit_iterations_by_body_ = saved.implicit_iterations_by_body;
  } else {
    std::fill(implicit_kicks_by_body_.begin(), implicit_kicks_by_body_.end(), 0);
    std::fill(implicit_iterations_by_body_.begin(), implicit_iterations_by_body_.end(), 0);
  }
  // Without the previous velocities (extrapolation off when saved, or an older checkpoint) the
  // next kick starts from v, as the first kick of a run does.
  previous_kick_ = 0.0;
  if (options_.implicit_extrapolation && saved.previous_kick > 0.0 &&
      saved.previous_velocities.size() == state_.bodies.size()) {
    bool complete = true;
    for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
      const std::size_t expected = implicit_terms_[b].empty() ? 0 : state_.bodies[b].x.size() * dim;
      complete = complete && saved.previous_velocities[b].size() == expected;
    }
    if (complete) {
      for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
        if (!implicit_terms_[b].empty()) spare_v_[b] = unflatten_vectors<dim>(saved.previous_velocities[b]);
      }
      previous_kick_ = saved.previous_kick;
    }
  }
}

template class ExplicitIntegrator<2>;
template class ExplicitIntegrator<3>;

}  // namespace cellspread
