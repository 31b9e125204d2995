// Verification: a uniform director produces no molecular field and no torque, and rigid
// rotations carry the nematic stress, the dipole and the director without creating a dipole
// (Eq. 25, 29, 43-44; core/cell/nematic_term.hpp). hex8 cube-sphere, n = 4, L = 2,
// r = 5 um, the paper's nematic constants.
//
// 1. Uniform h: lap h = 0, so s = -eta lap h = 0 and the only stress is -xi h (x) h, which is
//    symmetric: every element's dipole m = e_ijk sigma_jk (Eq. 43) is zero.
// 2. Frame indifference of the stress. The same body rotated rigidly, x = Q X, with the
//    radial director anchored to the surface (h -> Q h): every element's stress must be
//    Q sigma Q^T, its dipole Q m, and its polarization p = m - R m0 (Eq. 44 carried by the
//    element rotation R, nematic_term.hpp) must vanish: no spurious dipole.
// 3. Objectivity in time (Eq. 29). The uniform-director cell spun rigidly at omega about a
//    tilted axis: l = Omega (skew) at every point, d = 0, so Eq. 26 with Eq. 29 reduces to
//    Dh/Dt = Omega h and h turns with the body at omega. The term's Cayley update turns it
//    by 2 atan(omega dt / 2) a step: after N steps the lag behind omega t is
//    N (omega dt - 2 atan(omega dt / 2)) ~ N (omega dt)^3 / 12, and |h| stays 1.
//
// Scales for the round-off tolerances: eta / l^2 (l the smallest element) is the size of each
// term that (K h)_a / M_a sums; |sigma| the largest element stress of case 2.

#include "helpers/bodies.hpp"
#include "cell/nematic_term.hpp"
#include "check.hpp"
#include "mesh/generators.hpp"
#include "mesh/quality.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <vector>

namespace {

using namespace cellspread;
using fixtures::single_body;

}  // namespace

int main() {
  verification::Checks checks("director_uniform_no_torque");
  const double radius = 5.0e-6;
  const Mesh<3> mesh = make_ball<3>({radius, 4, 2, 0.4, 1.0}, Vec<3>::Zero());
  const NematicParams constants;  // the paper's (params/parameters.hpp defaults)
  const double smallest = mesh_quality<3>(mesh).min_characteristic_length;
  const double field_scale = constants.eta / (smallest * smallest);  // Pa
  const Vec<3> uniform = Vec<3>(1.0, 2.0, 2.0) / 3.0;

  // 1. Uniform director, no anchoring: no molecular field, no dipole.
  {
    NematicTerm<3> term(0, mesh, {}, constants, std::vector<Vec<3>>(mesh.nodes.size(), uniform));
    SystemState<3> state = single_body(mesh);
    const auto nodal = term.nodal_fields(state);
    double largest_s = 0.0;
    for (const Vec<3>& s : nodal.molecular_field) largest_s = std::max(largest_s, s.norm());
    const auto fields = term.element_fields(state);
    double largest_m = 0.0;
    for (const auto& m : fields.dipole) largest_m = std::max(largest_m, m.norm());
    checks.absolute("uniform h: max |s| / (eta / l^2)", largest_s / field_scale, 0.0, 1e-12,
                    "(K h)_a of a constant field cancels terms of size eta / l^2 to round-off");
    checks.absolute("uniform h: max |m| / (eta / l^2) (no torque)", largest_m / field_scale, 0.0, 1e-12,
                    "m = s x h with s at round-off");
  }

  // 2. Rigid rotation of the anchored radial state.
  {
    const Eigen::Matrix3d rotation = Eigen::AngleAxisd(0.7, Vec<3>(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
    const std::vector<Vec<3>> radial = NematicTerm<3>::radial_director(mesh.nodes, Vec<3>::Zero());
    NematicTerm<3> term(0, mesh, mesh.face_sets.at("outer"), constants, radial);
    SystemState<3> state = single_body(mesh);
    const auto before = term.element_fields(state);
    std::vector<Vec<3>> rotated_h = term.director();
    for (auto& h : rotated_h) h = rotation * h;
    for (auto& x : state.bodies[0].x) x = rotation * x;
    term.set_director(rotated_h);
    const auto after = term.element_fields(state);
    double stress_scale = 0.0;
    double stress_error = 0.0;
    double dipole_error = 0.0;
    double polarization = 0.0;
    double initial_dipole = 0.0;
    for (std::size_t e = 0; e < before.stress.size(); ++e) {
      stress_scale = std::max(stress_scale, before.stress[e].norm());
      stress_error = std::max(stress_error,
                              (after.stress[e] - rotation * before.stress[e] * rotation.transpose()).norm());
      dipole_error = std::max(dipole_error, (after.dipole[e] - rotation * before.dipole[e]).norm());
      polarization = std::max(polarization, after.polarization[e].norm());
      initial_dipole = std::max(initial_dipole, before.dipole[e].norm());
    }
    std::printf("radial state: max |sigma_nematic| %.4e Pa, max |m0| %.4e Pa (discrete; 0 in the paper)\n",
                stress_scale, initial_dipole);
    checks.absolute("rotated: max |sigma(Qx) - Q sigma Q^T| / max |sigma|", stress_error / stress_scale, 0.0, 1e-12,
                    "the same arithmetic in a rotated frame: round-off");
    checks.absolute("rotated: max |m(Qx) - Q m| / max |sigma|", dipole_error / stress_scale, 0.0, 1e-12,
                    "m is an axial vector of a frame-indifferent stress: round-off");
    checks.absolute("rotated: max |p| / max |sigma| (no spurious dipole)", polarization / stress_scale, 0.0, 1e-12,
                    "p = m - R m0 with R = Q exactly for a rigid rotation: round-off");
  }

  // 3. Rigid spin of the uniform-director cell.
  {
    NematicTerm<3> term(0, mesh, {}, constants, std::vector<Vec<3>>(mesh.nodes.size(), uniform));
    SystemState<3> state = single_body(mesh);
    const Vec<3> axis = Vec<3>(-1.0, 0.5, 2.0).normalized();
    const double omega = 1.0e7;  // rad/s: kinematics only; omega dt = 1e-3
    const double dt = 1.0e-10;   // s: below the director_diffusion limit of this mesh
    const int steps = 1000;
    Eigen::Matrix3d spin;
    spin << 0.0, -axis.z(), axis.y(), axis.z(), 0.0, -axis.x(), -axis.y(), axis.x(), 0.0;
    spin *= omega;
    std::printf("spin: omega dt = %.1e, director_diffusion limit %.3e s, dt %.1e s\n", omega * dt,
                term.step_limits(state)[0].dt, dt);
    for (int n = 0; n < steps; ++n) {
      // advance() takes x^(n+1) and v^(n+1/2) and forms x^(n+1/2) = x^(n+1) - dt/2 v: set the
      // midpoint on the rigid motion so l = Omega exactly there.
      const Eigen::Matrix3d midpoint = Eigen::AngleAxisd(omega * (n + 0.5) * dt, axis).toRotationMatrix();
      auto& body = state.bodies[0];
      for (std::size_t i = 0; i < body.x.size(); ++i) {
        const Vec<3> x_mid = midpoint * mesh.nodes[i];
        body.v[i] = spin * x_mid;
        body.x[i] = x_mid + 0.5 * dt * body.v[i];
      }
      term.advance(state, dt);
    }
    const double expected_angle = omega * dt * steps;
    const Vec<3> target = Eigen::AngleAxisd(expected_angle, axis) * uniform;
    double worst_angle = 0.0;
    double worst_length = 0.0;
    for (const Vec<3>& h : term.director()) {
      const double angle = std::atan2(h.cross(target).norm(), h.dot(target));
      worst_angle = std::max(worst_angle, angle);
      worst_length = std::max(worst_length, std::fabs(h.norm() - 1.0));
    }
    const double cayley_lag = steps * (omega * dt - 2.0 * std::atan(0.5 * omega * dt));
    // The lag is about the axis; uniform is not perpendicular to it, so the angle between h
    // and its target is the lag times sin(angle between uniform and the axis).
    const double sin_axis = uniform.cross(axis).norm();
    const auto fields = term.element_fields(state);
    double largest_m = 0.0;
    for (const auto& m : fields.dipole) largest_m = std::max(largest_m, m.norm());
    std::printf("spin: turned %.3f rad, Cayley lag predicted %.3e rad (times sin = %.3f)\n", expected_angle,
                cayley_lag, sin_axis);
    checks.absolute("spin: angle of h behind the body (rad)", worst_angle, cayley_lag * sin_axis,
                    1e-3 * cayley_lag + 1e-12,
                    "the Cayley lag N (omega dt)^3 / 12 exactly, to its O((omega dt)^5) remainder and round-off");
    checks.absolute("spin: max ||h| - 1|", worst_length, 0.0, 1e-12, "the Cayley rotation is orthogonal");
    checks.absolute("spin: max |m| / (eta / l^2) after the turn", largest_m / field_scale, 0.0, 1e-12,
                    "the director stays uniform: s and m at round-off");
  }
  return checks.exit_code();
}
