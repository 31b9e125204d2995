// Verification: the substrate's traction output (observe/traction.hpp) and the substrate's
// plane-strain Q1 St. Venant-Kirchhoff solid against the Fourier solution of a linear elastic
// layer under a pressure patch, the problem a traction force microscopy inversion solves.
//
// The layer 0 <= x <= L, -H <= z <= 0 has its bottom fixed and its sides on rollers (u_x = 0,
// no shear), the top free but for the pressure p on 0 <= x <= b (a patch of half-width b centred
// on the roller x = 0). With rollers the exact solution is the cosine series on the period 2L,
// k_n = n pi / L:
//   u_x = sum_n U_n(z) sin(k_n x),   u_z = sum_n W_n(z) cos(k_n x),
//   p(x) = p_0 + sum_n p_n cos(k_n x),   p_0 = p b / L,   p_n = 2 p sin(k_n b) / (k_n L).
// Navier's equations give per mode (Kolosov's kappa = 3 - 4 nu)
//   U = (A + B z) e^{k z} + (C + D s) e^{-k s},
//   W = (-A + kappa B / k - B z) e^{k z} + (C + kappa D / k + D s) e^{-k s},   s = z + H,
// (each exponential bounded by 1 in the layer, so the 4 x 4 system below stays well conditioned),
// with U = W = 0 at z = -H, and at z = 0 no shear, U' - k W = 0, and the normal stress
// lambda k U + (lambda + 2 mu) W' = -p_n. The uniform mode is uniaxial strain,
// W_0(0) = -p_0 H / (lambda + 2 mu). The series converges as 1 / n^2 (20,000 terms: 1e-5 here).
//
// The FE layer takes the consistent nodal loads of the patch (p h / 2 at each end of a loaded
// top segment) and is solved for its static equilibrium from rest by conjugate gradients on its
// tangent at rest (matrix-free: central differences of its forces, exact for the quadratic part
// of the energy to their round-off). At p = 1e-4 E the finite-strain law differs from the linear
// one by 1e-4 relative. Checked, on h = L / 60 = b / 10 (nu = 0.3):
//   - u_z on the top away from the patch (1.5 b <= x <= 3 b) within 2 % of the series;
//   - the traction output gives t = -p n at the patch's interior nodes and F = -p b e_z;
//   - U = 1/2 sum f . u equals the elastic energy the substrate stores (Clapeyron's theorem).
// At the paper's nu = 0.493 the fully integrated Q1 needs finer meshes near the patch
// (axisymmetric_lame_cylinder.cpp: a 19x larger error constant), so nu = 0.3 is the check here.

#include "check.hpp"
#include "helpers/bodies.hpp"
#include "mesh/box.hpp"
#include "observe/traction.hpp"
#include "substrate/elastic_term.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

constexpr double kLength = 15e-6;     // L, m
constexpr double kThickness = 5e-6;   // H, m
constexpr double kHalfPatch = 2.5e-6; // b, m
constexpr double kYoungs = 2.2e5;     // Pa, the paper's substrate (Sec. 3.1)
constexpr double kPoisson = 0.3;
constexpr double kPressure = 1e-4 * kYoungs;  // Pa: strains ~1e-4, the small-strain regime

/// The top's vertical displacement u_z(x) of the linear elastic layer (the series above), m.
double layer_top_displacement(double x, double lambda, double mu, int terms) {
  const double kappa = 3.0 - 4.0 * kPoisson;
  double w = -kPressure * kHalfPatch / kLength * kThickness / (lambda + 2.0 * mu);
  for (int n = 1; n <= terms; ++n) {
    const double k = n * std::numbers::pi / kLength;
    const double load = 2.0 * kPressure * std::sin(k * kHalfPatch) / (k * kLength);
    const double decay = std::exp(-k * kThickness);  // e^{kz} at z = -H, and e^{-ks} at s = H (z = 0)
    // Unknowns (A, B, C, D). Rows: U(-H) = 0, W(-H) = 0, U'(0) - k W(0) = 0, lambda k U(0) + (lambda + 2 mu) W'(0) = -p_n.
    Eigen::Matrix4d m;
    Eigen::Vector4d rhs(0.0, 0.0, 0.0, -load);
    const double z = -kThickness;
    // At z = -H (s = 0): e^{kz} = decay, e^{-ks} = 1.
    m(0, 0) = decay;
    m(0, 1) = z * decay;
    m(0, 2) = 1.0;
    m(0, 3) = 0.0;
    m(1, 0) = -decay;
    m(1, 1) = (kappa / k - z) * decay;
    m(1, 2) = 1.0;
    m(1, 3) = kappa / k;
    // At z = 0 (s = H): e^{kz} = 1, e^{-ks} = decay. Derivatives:
    //   U' = (k A + B) + (-k C + D - k D H) decay,  family 2: d/ds[(C + D s) e^{-ks}] = (D - k (C + D s)) e^{-ks}
    //   W' = (-k A + kappa B - B) + (-k C - kappa D + D - k D H) decay
    const double s = kThickness;
    const double u_a = 1.0, u_b = 0.0, u_c = decay, u_d = s * decay;
    const double w_a = -1.0, w_b = kappa / k, w_c = decay, w_d = (kappa / k + s) * decay;
    const double du_a = k, du_b = 1.0, du_c = -k * decay, du_d = (1.0 - k * s) * decay;
    const double dw_a = -k, dw_b = kappa - 1.0, dw_c = -k * decay, dw_d = (1.0 - kappa - k * s) * decay;
    m(2, 0) = du_a - k * w_a;
    m(2, 1) = du_b - k * w_b;
    m(2, 2) = du_c - k * w_c;
    m(2, 3) = du_d - k * w_d;
    m(3, 0) = lambda * k * u_a + (lambda + 2.0 * mu) * dw_a;
    m(3, 1) = lambda * k * u_b + (lambda + 2.0 * mu) * dw_b;
    m(3, 2) = lambda * k * u_c + (lambda + 2.0 * mu) * dw_c;
    m(3, 3) = lambda * k * u_d + (lambda + 2.0 * mu) * dw_d;
    // Partial pivoting: full pivoting's rank test would take the columns of B and D (scale 1/k
    // against the others' k) for zero.
    const Eigen::Vector4d c = m.partialPivLu().solve(rhs);
    w += (c[0] * w_a + c[1] * w_b + c[2] * w_c + c[3] * w_d) * std::cos(k * x);
  }
  return w;
}

struct Layer {
  SystemState<2> state;
  std::vector<std::array<int, 2>> top;
  std::vector<Vec<2>> load;          // N/m per node
  std::vector<std::uint8_t> fixed;   // bit d: component d held
};

Layer make_layer(int cells_x, int cells_z) {
  Layer layer;
  Mesh<2> mesh = make_box<2>(Vec<2>(0.0, -kThickness), Vec<2>(kLength, 0.0), {cells_x, cells_z});
  layer.top = mesh.face_sets.at("y+");
  layer.state.bodies.push_back(fixtures::body_at_rest<2>("substrate", mesh, 1.0));
  const int nodes = mesh.node_count();
  layer.fixed.assign(static_cast<std::size_t>(nodes), 0);
  for (const int node : mesh.node_sets.at("y-")) layer.fixed[node] = 0x3;
  for (const char* side : {"x-", "x+"}) {
    for (const int node : mesh.node_sets.at(side)) layer.fixed[node] |= 0x1;
  }
  layer.load.assign(static_cast<std::size_t>(nodes), Vec<2>::Zero());
  for (const auto& face : layer.top) {
    const Vec<2>& a = mesh.nodes[face[0]];
    const Vec<2>& b = mesh.nodes[face[1]];
    const double mid = 0.5 * (a[0] + b[0]);
    if (mid > kHalfPatch) continue;  // the patch's edge lies on a node (b a multiple of h)
    const double half = 0.5 * kPressure * std::fabs(b[0] - a[0]);
    layer.load[face[0]][1] -= half;
    layer.load[face[1]][1] -= half;
  }
  return layer;
}

/// The static equilibrium of the layer under its load, linearised at rest: K u = f by CG.
void solve_static(Layer& layer, SubstrateElasticTerm<2>& elastic) {
  BodyState<2>& body = layer.state.bodies[0];
  const std::size_t n = body.x.size();
  const auto project = [&](std::vector<Vec<2>>& v) {
    for (std::size_t i = 0; i < n; ++i) {
      for (int d = 0; d < 2; ++d) {
        if (layer.fixed[i] & (1u << d)) v[i][d] = 0.0;
      }
    }
  };
  const double probe = 1e-10;  // m: central differences at strains ~1e-4 of the probe's element size
  const auto apply = [&](const std::vector<Vec<2>>& w, std::vector<Vec<2>>& out) {
    double scale = 0.0;
    for (const Vec<2>& value : w) scale = std::max(scale, value.cwiseAbs().maxCoeff());
    BodyForces<2> plus = fixtures::zero_forces(layer.state), minus = fixtures::zero_forces(layer.state);
    const double step = probe / scale;
    for (std::size_t i = 0; i < n; ++i) body.x[i] = body.reference.nodes[i] + step * w[i];
    elastic.add_forces(layer.state, plus);
    for (std::size_t i = 0; i < n; ++i) body.x[i] = body.reference.nodes[i] - step * w[i];
    elastic.add_forces(layer.state, minus);
    for (std::size_t i = 0; i < n; ++i) out[i] = -(plus[0][i] - minus[0][i]) / (2.0 * step);
    project(out);
  };
  const auto dot = [&](const std::vector<Vec<2>>& a, const std::vector<Vec<2>>& b) {
    double sum = 0.0;
    for (std::size_t i = 0; i < n; ++i) sum += a[i].dot(b[i]);
    return sum;
  };
  std::vector<Vec<2>> u(n, Vec<2>::Zero()), r = layer.load, p, q(n);
  project(r);
  p = r;
  const double r0 = std::sqrt(dot(r, r));
  double rr = dot(r, r);
  int iterations = 0;
  for (; iterations < 20000 && std::sqrt(rr) > 1e-11 * r0; ++iterations) {
    apply(p, q);
    const double alpha = rr / dot(p, q);
    for (std::size_t i = 0; i < n; ++i) {
      u[i] += alpha * p[i];
      r[i] -= alpha * q[i];
    }
    const double rr_next = dot(r, r);
    for (std::size_t i = 0; i < n; ++i) p[i] = r[i] + (rr_next / rr) * p[i];
    rr = rr_next;
  }
  std::printf("CG: %d iterations, residual %.2e of the load\n", iterations, std::sqrt(rr) / r0);
  for (std::size_t i = 0; i < n; ++i) body.x[i] = body.reference.nodes[i] + u[i];
}

}  // namespace

int main() {
  verification::Checks checks("traction_layer_pressure_patch (plane-strain layer, fixed bottom, pressure patch)");
  const int cells_x = 60, cells_z = 20;  // h = 0.25 um = b / 10
  Layer layer = make_layer(cells_x, cells_z);
  const SvkMaterial material = svk_from_young_poisson(kYoungs, kPoisson);
  SubstrateElasticTerm<2> elastic(0, layer.state.bodies[0].reference, material, 1000.0);
  solve_static(layer, elastic);
  const BodyState<2>& body = layer.state.bodies[0];

  // The displacement away from the patch against the series.
  double worst = 0.0, worst_x = 0.0, peak = 0.0;
  for (const int node : body.reference.node_sets.at("y+")) {
    const double x = body.reference.nodes[node][0];
    const double uz = body.x[node][1] - body.reference.nodes[node][1];
    peak = std::min(peak, uz);
    if (x < 1.5 * kHalfPatch - 1e-12 || x > 3.0 * kHalfPatch + 1e-12) continue;
    const double exact = layer_top_displacement(x, material.lambda, material.mu, 20000);
    const double error = std::fabs(uz - exact) / std::fabs(exact);
    if (error > worst) {
      worst = error;
      worst_x = x;
    }
  }
  const double centre_exact = layer_top_displacement(0.0, material.lambda, material.mu, 20000);
  std::printf("u_z at x = 0: FE %.6e m, series %.6e m; worst relative error away from the patch at x = %.3g um\n",
              peak, centre_exact, worst_x * 1e6);
  checks.relative("u_z away from the patch (1.5 b..3 b), worst relative error", worst, 0.0, 0.02,
                  "Q1 at h = b / 10, second order; the patch's edge (a load jump) is 2.5 h away at least", 1.0);
  checks.relative("u_z under the patch's centre (m)", peak, centre_exact, 0.02,
                  "as away from it: the load is smooth at x = 0 (its jump at x = b is 10 h away)");

  // The traction output of the load.
  const SurfaceTraction<2> view = surface_traction<2>(body, layer.top, layer.load);
  double worst_interior = 0.0;
  for (const int node : body.reference.node_sets.at("y+")) {
    const double x = body.reference.nodes[node][0];
    if (x > kHalfPatch - 1e-12) continue;  // the edge node carries half the load on a whole area
    worst_interior = std::max(worst_interior, (view.traction[node] - Vec<2>(0.0, -kPressure)).norm() / kPressure);
  }
  checks.relative("t = -p e_z on the patch (worst node, relative)", worst_interior, 0.0, 1e-12,
                  "consistent loads on equal faces over lumped areas: exact to round-off", 1.0);
  checks.relative("net traction F_z (N/m)", view.net_force[1], -kPressure * kHalfPatch, 1e-12,
                  "the loads sum to p b exactly (round-off of 10 additions)");
  const double stored = elastic.energy(layer.state).stored;
  std::printf("U = 1/2 sum f . u = %.6e J/m, stored elastic energy %.6e J/m\n", view.strain_energy, stored);
  checks.relative("U against the substrate's stored energy (J/m)", view.strain_energy, stored, 1e-3,
                  "Clapeyron: equal for the linear solution; SVK's energy differs by O(p / E) = 1e-4, CG to 1e-11");
  return checks.exit_code();
}
