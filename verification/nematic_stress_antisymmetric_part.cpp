// Verification: the antisymmetric part of the stress the nematic term assembles into nodal
// forces equals that of Eq. 25's terms (core/cell/nematic_term.hpp), quad4 and hex8.
//
// Why the torque measures it. For any element, sum_a x_a (x) grad N_a = 1 at every point
// (isoparametric), so the element's nodal forces f_a = -int sigma grad N_a dV have the net
// moment sum_a x_a x f_a = int e_ijk sigma_jk dV = int m dV (Eq. 43): only the antisymmetric
// part of the assembled stress survives. Its mean over the element, (1/V) sum_a x_a x f_a,
// is compared with m = e_ijk sigma_jk of Eq. 25 evaluated analytically. The symmetric
// couplings (lambda/2 (h(x)s + s(x)h), -xi h(x)h) are switched on so a leak of them into the
// antisymmetric part would show.
//
// The field. On a uniform box (spacings dx != dy != dz) take
//   3D: h = (1 + a y, b x, c x^2),   lap h = (0, 0, 2c),   s = -eta lap h = (0, 0, -2 c eta),
//   2D: h = (1 + a y, c x^2),        lap h = (0, 2c),      s = (0, -2 c eta),
// so m = e_ijk sigma_jk = -(h x s) = s x h (the -1/2 (h(x)s - s(x)h) term):
//   3D: m = (2 c eta b x, -2 c eta (1 + a y), 0);   2D: m_3 = 2 c eta (1 + a y).
// m involves only the components of h that are linear, which Q1 interpolates exactly, and
// s is constant; the lumped Laplacian of a quadratic on a uniform grid is exact at interior
// nodes, so on elements away from the box's faces (the sampled ones) the discrete and
// analytic values agree to round-off. m is linear: its element mean is its value at the centre.
//
// Tolerance: relative to max |m| over the samples, 1e-10: (K h)_a cancels terms ~(L/dx)^2 = 36
// times larger than M_a lap(h)_a, so the molecular field carries ~1e-14 relative round-off.

#include "cell/nematic_term.hpp"
#include "check.hpp"
#include "mesh/box.hpp"
#include "mesh/quality.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using namespace cellspread;

template <int dim>
DipoleMoment<dim> analytic_dipole(const Vec<dim>& x, double a, double b, double c, double eta) {
  DipoleMoment<dim> m;
  if constexpr (dim == 3) {
    m << 2.0 * c * eta * b * x.x(), -2.0 * c * eta * (1.0 + a * x.y()), 0.0;
  } else {
    (void)b;
    m << 2.0 * c * eta * (1.0 + a * x.y());
  }
  return m;
}

template <int dim>
void run_case(verification::Checks& checks, const char* element_name) {
  const double length = 5.0e-6;  // m, box side along x
  Vec<dim> upper;
  std::array<int, dim> cells;
  if constexpr (dim == 3) {
    upper << length, 0.8 * length, 0.7 * length;
    cells = {6, 5, 4};
  } else {
    upper << length, 0.8 * length;
    cells = {6, 5};
  }
  const Mesh<dim> mesh = make_box<dim>(Vec<dim>::Zero(), upper, cells);
  NematicParams constants;  // the paper's, but
  constants.xi = 1.0e3;     // xi large: a leak would show
  const double a = 0.3 / length;
  const double b = 0.5 / length;
  const double c = 1.0 / (length * length);
  std::vector<Vec<dim>> h(mesh.nodes.size());
  for (std::size_t i = 0; i < h.size(); ++i) {
    const Vec<dim>& x = mesh.nodes[i];
    if constexpr (dim == 3) {
      h[i] = Vec<3>(1.0 + a * x.y(), b * x.x(), c * x.x() * x.x());
    } else {
      h[i] = Vec<2>(1.0 + a * x.y(), c * x.x() * x.x());
    }
  }
  NematicTerm<dim> term(0, mesh, {}, constants, h);
  const std::vector<Vec<dim>> s = term.nodal_molecular_field(mesh.nodes, h);

  // Interior elements: all corners off the box's faces, where the lumped Laplacian is exact.
  const auto interior = [&](const Vec<dim>& x) {
    for (int d = 0; d < dim; ++d) {
      if (x[d] < 1e-3 * length || x[d] > upper[d] - 1e-3 * length) return false;
    }
    return true;
  };
  double worst = 0.0;
  double scale = 0.0;
  double net_force = 0.0;
  double force_scale = 0.0;
  int sampled = 0;
  for (int e = 0; e < mesh.element_count(); ++e) {
    const auto forces = term.element_forces(mesh.nodes, h, s, e);
    Vec<dim> net = Vec<dim>::Zero();
    for (int k = 0; k < Q1<dim>::node_count; ++k) {
      net += forces.col(k);
      force_scale = std::max(force_scale, forces.col(k).norm());
    }
    net_force = std::max(net_force, net.norm());
    bool inside = true;
    Vec<dim> centre = Vec<dim>::Zero();
    for (const int node : mesh.elements[e]) {
      inside = inside && interior(mesh.nodes[node]);
      centre += mesh.nodes[node] / Q1<dim>::node_count;
    }
    if (!inside) continue;
    DipoleMoment<dim> torque = DipoleMoment<dim>::Zero();
    for (int k = 0; k < Q1<dim>::node_count; ++k) {
      const Vec<dim>& x = mesh.nodes[mesh.elements[e][k]];
      if constexpr (dim == 3) {
        torque += x.cross(Vec<3>(forces.col(k)));
      } else {
        torque[0] += x.x() * forces(1, k) - x.y() * forces(0, k);
      }
    }
    const DipoleMoment<dim> measured = torque / element_volume<dim>(mesh, e);
    const DipoleMoment<dim> expected = analytic_dipole<dim>(centre, a, b, c, constants.eta);
    worst = std::max(worst, (measured - expected).norm());
    scale = std::max(scale, expected.norm());
    ++sampled;
  }
  std::printf("%s: %d interior elements sampled, max |m| = %.6e Pa\n", element_name, sampled, scale);
  const std::string tag = std::string(element_name) + " ";
  checks.absolute(tag + "max |torque/V - m(Eq. 25)| / max |m|", worst / scale, 0.0, 1e-10,
                  "round-off of (K h)_a / M_a, which cancels terms 36x larger than the result");
  checks.absolute(tag + "max |sum_a f_a| / max |f_a| per element", net_force / force_scale, 0.0, 1e-12,
                  "sum_a grad N_a = 0 at every point: no net force, round-off");
}

}  // namespace

int main() {
  verification::Checks checks("nematic_stress_antisymmetric_part");
  run_case<2>(checks, "quad4");
  run_case<3>(checks, "hex8");
  return checks.exit_code();
}
