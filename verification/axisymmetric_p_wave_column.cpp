// Verification: the P-wave speed along the axis of the axisymmetric substrate
// (substrate/axisymmetric_elastic_term.hpp), c_p = sqrt((lambda + 2 mu) / rho).
//
// A column 0 <= r <= a, 0 <= z <= L of the paper's substrate (E = 220 kPa, nu = 0.493), 3 x 40
// quads, every node held radially (u_r = 0), the base z = 0 fixed, the top free: uniaxial
// strain, so each layer of nodal rings moves as one (force and lumped mass of a node are both
// the same integral over r of its ring's share, 2 pi R weighted: their ratio is the layer's),
// and the column is the fixed-free chain of wave_speed_bar. Its fundamental
// u_z = A sin(pi Z / (2 L)) is one discrete mode, of angular frequency
//   semi-discrete   omega_h = (2 c_p / h) sin(pi / (4 N)),   leapfrog  sin(omega_dt dt / 2) = omega_h dt / 2,
// measured from the period of the modal amplitude (zero crossings, bar_case.hpp). Checked:
// c = 4 L / T against c_p within 1 % (the requirement) and omega against omega_dt (the sharper
// check that the hoop-weighted element and masses do exactly what the analysis says).

#include "bar_case.hpp"
#include "check.hpp"
#include "mesh/box.hpp"
#include "substrate/axisymmetric_elastic_term.hpp"

#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>

namespace {

using namespace cellspread;

constexpr double kLength = 1e-3;  // m: the column's height
constexpr double kRadius = 0.1e-3;
constexpr int kCells = 40;

/// The modal amplitude sum_i m_i u_z,i phi_i / sum_i m_i phi_i^2, phi = sin(pi Z / (2 L)).
double modal_amplitude(const BodyState<2>& body) {
  double projection = 0.0, norm = 0.0;
  for (std::size_t i = 0; i < body.x.size(); ++i) {
    const double phi = std::sin(std::numbers::pi * body.reference.nodes[i][1] / (2.0 * kLength));
    projection += body.mass[i] * (body.x[i][1] - body.reference.nodes[i][1]) * phi;
    norm += body.mass[i] * phi * phi;
  }
  return projection / norm;
}

}  // namespace

int main() {
  verification::Checks checks("axisymmetric_p_wave_column (c_p along the axis, fixed-free column, u_r = 0)");
  const SvkMaterial material = svk_from_young_poisson(220.0e3, 0.493);
  const double density = 1000.0;
  const double wave_speed = svk_wave_speed(material, density);
  const Mesh<2> mesh = make_box<2>(Vec<2>(0.0, 0.0), Vec<2>(kRadius, kLength), {3, kCells});

  SystemState<2> state;
  BodyState<2> body;
  body.name = "column";
  body.x = mesh.nodes;
  body.v.assign(mesh.nodes.size(), Vec<2>::Zero());
  body.fixed.assign(mesh.nodes.size(), 1u);  // u_r = 0 everywhere
  for (std::size_t i = 0; i < mesh.nodes.size(); ++i) {
    if (mesh.nodes[i][1] == 0.0) body.fixed[i] = 3u;  // the base, both components
  }
  auto term = std::make_unique<AxisymmetricSubstrateTerm>(0, mesh, material, density);
  body.mass = term->lumped_masses();
  body.reference = mesh;
  state.bodies.push_back(std::move(body));
  ForceTerms<2> terms;
  terms.push_back(std::move(term));

  // Amplitude 1e-6 L: the SVK frequency shift, of order strain^2, is ~1e-12 relative.
  const double amplitude = 1e-6 * kLength;
  for (std::size_t i = 0; i < state.bodies[0].x.size(); ++i) {
    const double z = mesh.nodes[i][1];
    state.bodies[0].x[i][1] = z + amplitude * std::sin(std::numbers::pi * z / (2.0 * kLength));
  }
  const IntegratorOptions options;  // automatic dt: 0.5 x the term's h / c_p
  LeapfrogIntegrator<2> integrator(state, terms, options);
  integrator.initialize();
  const double dt = state.dt;
  verification::Samples samples{{state.time}, {modal_amplitude(state.bodies[0])}};
  const std::size_t wanted = 2 * 5 + 1;  // five periods
  std::size_t sign_changes = 0, last_change = 0;
  while (sign_changes < wanted || samples.value.size() < last_change + 3) {
    integrator.step();
    samples.time.push_back(state.time);
    samples.value.push_back(modal_amplitude(state.bodies[0]));
    const std::size_t n = samples.value.size();
    if ((samples.value[n - 2] > 0.0) != (samples.value[n - 1] > 0.0)) {
      ++sign_changes;
      last_change = n - 2;
    }
  }
  const std::vector<double> crossings = verification::zero_crossings(samples);
  const std::size_t count = std::min(crossings.size(), wanted);
  const double middle = 0.5 * static_cast<double>(count - 1);
  double covariance = 0.0, variance = 0.0;
  for (std::size_t k = 0; k < count; ++k) {
    covariance += (static_cast<double>(k) - middle) * crossings[k];
    variance += (static_cast<double>(k) - middle) * (static_cast<double>(k) - middle);
  }
  const double omega = std::numbers::pi * variance / covariance;  // half period = covariance / variance
  const double h = kLength / kCells;
  const double omega_h = 2.0 * wave_speed / h * std::sin(std::numbers::pi / (4.0 * kCells));
  const double omega_dt = 2.0 / dt * std::asin(omega_h * dt / 2.0);
  std::printf("column: N = %d, h = %.4g m, c_p = %.9g m/s, dt = %.6g s, %lld steps\n", kCells, h, wave_speed, dt,
              state.step);
  checks.relative("wave speed 4 L / T vs c_p", 2.0 * kLength * omega / std::numbers::pi, wave_speed, 1e-2,
                  "requirement; the lumped chain and leapfrog together are ~1e-4 off at N = 40");
  checks.relative("omega vs discrete leapfrog omega_dt", omega, omega_dt, 1e-9,
                  "one discrete mode of the revolved chain: interpolation, SVK (strain^2), round-off < 1e-10");
  return checks.exit_code();
}
