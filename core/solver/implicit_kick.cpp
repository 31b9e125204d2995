#include "solver/implicit_kick.hpp"

#include "fem/nodal_block.hpp"
#include "solver/conjugate_gradients.hpp"
#include "solver/deterministic_sum.hpp"
#include "solver/leapfrog_integrator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace cellspread {

template <int dim>
ImplicitKick<dim>::ImplicitKick(const SystemState<dim>& state, ForceTerms<dim>& terms, const IntegratorOptions& options)
    : state_(state), options_(options) {
  if (options_.implicit_bulk && !options_.implicit_viscosity) {
    throw std::invalid_argument("LeapfrogIntegrator: implicit_bulk needs implicit_viscosity (one solve takes both)");
  }
  if (options_.implicit_substrate_bulk && !options_.implicit_viscosity) {
    throw std::invalid_argument("LeapfrogIntegrator: implicit_substrate_bulk needs implicit_viscosity (the kick solves it)");
  }
  if ((options_.implicit_bulk || options_.implicit_substrate_bulk) && !(options_.implicit_bulk_theta >= 0.25)) {
    throw std::invalid_argument("LeapfrogIntegrator: implicit_bulk_theta must be >= 1/4 (Newmark's stability bound)");
  }
  const std::size_t bodies = state_.bodies.size();
  implicit_terms_.resize(bodies);
  stiffness_implicit_.assign(bodies, 0);
  kicks_by_body_.assign(bodies, 0);
  iterations_by_body_.assign(bodies, 0);
  if (!options_.implicit_viscosity) return;
  for (const auto& term : terms) {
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
    if (!kicks_body(b)) continue;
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

template <int dim>
void ImplicitKick<dim>::sum_implicit_forces(std::size_t b, const std::vector<Vec<dim>>& w, bool stiffness_only,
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
bool ImplicitKick<dim>::kick(std::size_t b, double k, double drift_dt, const std::vector<Vec<dim>>& force,
                             const std::vector<Vec<dim>>& v, std::vector<Vec<dim>>& w, double& v_dot_cw,
                             double& w_dot_cw) {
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
    return loop_then_sums(
        nodes, *partition,
        [&](int part) {
          const auto [begin, end] = node_range(part);
          loop(begin, end);
        },
        term)[0];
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
          buffers.residual[i] = body.mass[i] * v[i] + k * force[i];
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
                    buffers.residual[i] = k * (force[i] + buffers.implicit_force[i]);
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
bool ImplicitKick<dim>::kick_bodies(double k, double drift_dt, const BodyForces<dim>& forces,
                                    std::vector<std::vector<Vec<dim>>>& w) {
  const std::size_t bodies = state_.bodies.size();
  v_dot_cw_.assign(bodies, 0.0);
  w_dot_cw_.assign(bodies, 0.0);
  // One body after the other, each with the whole team over its own partition. Not side by side
  // (one thread per body): the cell's kick takes about 30 conjugate-gradient iterations to the
  // substrate's 7, so the substrate's thread waited for most of the cell's solve (the
  // paper-resolution implicit-director study: 159.8 s side by side, 119.7 s one after the other).
  bool converged = true;
  for (std::size_t b = 0; b < bodies; ++b) {
    if (kicks_body(b)) converged = kick(b, k, drift_dt, forces[b], state_.bodies[b].v, w[b], v_dot_cw_[b], w_dot_cw_[b]) && converged;
  }
  return converged;
}

template <int dim>
bool ImplicitKick<dim>::start_body(std::size_t b, double k, double drift_dt, const std::vector<Vec<dim>>& force,
                                   const std::vector<Vec<dim>>& v, std::vector<Vec<dim>>& w, double& w_dot_cw) {
  double v_dot_cw = 0.0;
  const bool converged = kick(b, k, drift_dt, force, v, w, v_dot_cw, w_dot_cw);
  count_kick(b);
  if (converged) previous_kick_ = k;
  return converged;
}

template <int dim>
void ImplicitKick<dim>::finish_step(double k) {
  for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
    if (kicks_body(b)) count_kick(b);
  }
  previous_kick_ = k;
}

template <int dim>
void ImplicitKick<dim>::count_kick(std::size_t b) {
  const int iterations = kick_buffers_[b].iterations;
  kicks_ += 1;
  iterations_total_ += iterations;
  kicks_by_body_[b] += 1;
  iterations_by_body_[b] += iterations;
}

template <int dim>
int ImplicitKick<dim>::iterations() const {
  int most = 0;
  for (std::size_t b = 0; b < kick_buffers_.size(); ++b) {
    if (kicks_body(b)) most = std::max(most, kick_buffers_[b].iterations);
  }
  return most;
}

template <int dim>
std::vector<std::optional<double>> ImplicitKick<dim>::iterations_per_kick_by_body() const {
  if (!by_body_counts_cover_run_) return {};
  std::vector<std::optional<double>> means(kicks_by_body_.size());
  for (std::size_t b = 0; b < means.size(); ++b) {
    if (kicks_by_body_[b] > 0) {
      means[b] = static_cast<double>(iterations_by_body_[b]) / static_cast<double>(kicks_by_body_[b]);
    }
  }
  return means;
}

template <int dim>
void ImplicitKick<dim>::save(IntegratorState& saved, const std::vector<std::vector<Vec<dim>>>& previous_velocities) const {
  saved.implicit_kicks = kicks_;
  saved.implicit_iterations_total = iterations_total_;
  if (by_body_counts_cover_run_) {
    saved.implicit_kicks_by_body = kicks_by_body_;
    saved.implicit_iterations_by_body = iterations_by_body_;
  }
  if (options_.implicit_extrapolation && previous_kick_ > 0.0) {
    saved.previous_kick = previous_kick_;
    saved.previous_velocities.resize(state_.bodies.size());
    for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
      if (kicks_body(b)) saved.previous_velocities[b] = flatten_vectors<dim>(previous_velocities[b]);
    }
  }
}

template <int dim>
void ImplicitKick<dim>::resume(const IntegratorState& saved, std::vector<std::vector<Vec<dim>>>& previous_velocities) {
  kicks_ = saved.implicit_kicks;
  iterations_total_ = saved.implicit_iterations_total;
  by_body_counts_cover_run_ = saved.implicit_kicks_by_body.size() == state_.bodies.size() &&
                              saved.implicit_iterations_by_body.size() == state_.bodies.size();
  if (by_body_counts_cover_run_) {
    kicks_by_body_ = saved.implicit_kicks_by_body;
    iterations_by_body_ = saved.implicit_iterations_by_body;
  } else {
    std::fill(kicks_by_body_.begin(), kicks_by_body_.end(), 0);
    std::fill(iterations_by_body_.begin(), iterations_by_body_.end(), 0);
  }
  previous_kick_ = 0.0;
  if (options_.implicit_extrapolation && saved.previous_kick > 0.0 &&
      saved.previous_velocities.size() == state_.bodies.size()) {
    bool complete = true;
    for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
      const std::size_t expected = kicks_body(b) ? state_.bodies[b].x.size() * dim : 0;
      complete = complete && saved.previous_velocities[b].size() == expected;
    }
    if (complete) {
      for (std::size_t b = 0; b < state_.bodies.size(); ++b) {
        if (kicks_body(b)) previous_velocities[b] = unflatten_vectors<dim>(saved.previous_velocities[b]);
      }
      previous_kick_ = saved.previous_kick;
    }
  }
}

template class ImplicitKick<2>;
template class ImplicitKick<3>;

}  // namespace cellspread
