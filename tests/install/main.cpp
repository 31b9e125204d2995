// A program outside the project, built against the installed package (find_package(cellspread)):
// loads a study compiled into the library, derives its physics, and checks two numbers.
// Exit 0 when both hold; tests/install/check_install.cmake builds and runs it.

#include "adhesion/lennard_jones.hpp"
#include "scene/derived_physics.hpp"
#include "params/study.hpp"

#include <cmath>
#include <cstdio>
#include <exception>

int main() {
  try {
    const cellspread::Study study = cellspread::load_study("embedded:droplet2d.toml", {});
    const cellspread::Parameters& p = study.parameters;
    const cellspread::DerivedPhysics physics = cellspread::derive_physics(p);

    // droplet2d.toml asks for an effective angle (adhesion work counted) through gamma_ms.
    const double asked = p.interface.theta_young_deg;
    if (!physics.young.degrees || !std::isfinite(*physics.young.degrees) ||
        !physics.effective.degrees || std::abs(*physics.effective.degrees - asked) > 1e-6) {
      std::fprintf(stderr, "FAIL: droplet2d angles: young %s, effective %s, asked %.6g deg\n",
                   physics.young.degrees ? std::to_string(*physics.young.degrees).c_str() : "none",
                   physics.effective.degrees ? std::to_string(*physics.effective.degrees).c_str()
                                             : "none",
                   asked);
      return 1;
    }

    // Eq. 11 at s = sigma0: psi = -(5/9) eps.
    const cellspread::LennardJones lj{p.adhesion.epsilon, p.adhesion.sigma0};
    const double psi_s0 = cellspread::psi(lj, lj.sigma0);
    const double closed = -5.0 / 9.0 * lj.epsilon;
    if (!(std::abs(psi_s0 - closed) <= 1e-12 * std::abs(closed))) {
      std::fprintf(stderr, "FAIL: psi(sigma0) = %.17g J, closed form %.17g J\n", psi_s0, closed);
      return 1;
    }

    std::printf("%s: theta_young %.6f deg, effective %.6f deg (asked %.6g), "
                "psi(sigma0) = %.6e J = -(5/9) eps\n",
                study.source.c_str(), *physics.young.degrees, *physics.effective.degrees, asked,
                psi_s0);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "FAIL: %s\n", e.what());
    return 1;
  }
}
