#pragma once
// The exact equilibrium of the model's sessile drop of revolution on a rigid flat substrate:
// the reference the twin's sessile drop is measured against (axisymmetric_sessile_cap.cpp).
//
// The model. With gamma_cs = gamma_cm = gamma, the local-gap adhesion (adhesion/
// local_gap_adhesion.hpp) and a substrate that stays flat at z = 0, the cell's surface energy
// (interfaces/tension_term.hpp) and its adhesion energy are, per ring of the meridian (r(s),
// z(s)) with tangent angle phi (r' = cos phi, z' = sin phi, arc length s from the bottom pole),
//   E = Int 2 pi r [gamma + V(z) cos phi] ds,   V(z) = U_c(z) - Gamma w(z),
// U_c the flat surface-surface law with the pair cutoff (Eq. 9-11; flat_energy_with_cutoff),
// w(z) the contact weight of the tension term, Gamma = gamma_ms (+ gamma_actin when on): the
// -Gamma w (a . e_up) of the tension term and the U_c (-a . e_up) of the adhesion are both
// V times the projected area 2 pi r cos phi ds. By the divergence theorem the V term is the
// volume integral of -V'(z): a body potential. Stationary at fixed volume (Lagrange
// multiplier p, the pressure), the normal balance is the augmented Young-Laplace equation
//   gamma (phi' + sin phi / r) = p + V'(z),
// a drop under a height-dependent body force, whose flat film z_f solves p + V'(z_f) = 0. Far
// above the band (V' = 0) the meridian is a sphere of radius 2 gamma / p; at the band the
// film bends into it. In plane strain the same equation without sin phi / r has a first
// integral that is Young's law, cos theta = 1 + V(z_f) / gamma, exactly (with V(z_f) = -(Gamma
// + w) this is the study's effective angle). On a curved contact line it has none: the band of
// width ~sigma0 adds a line energy and the cap's angle differs from Young's by a term of order
// sigma0 / a (a the contact radius), which this solution contains and Young's law does not.
//
// How it is solved (to about 1e-10 in the angle, far below the FE errors measured against it):
// - the film. Linearised about z_f, delta = z - z_f obeys delta'' + delta' / r = delta / xi^2,
//   xi = sqrt(gamma / V''(z_f)), so delta = delta_0 I_0(r / xi): the film is a saddle that
//   amplifies an error in delta_0 by e^{a / xi} (e^20 here, e^150 on the large drops of the
//   sharp-line series). The bottom shot therefore starts on the film's own linear solution at
//   a radius r_1 where delta = delta_s = 1e-6 sigma0 (slope delta_s I_1 / (xi I_0)), integrating
//   delta itself, not z, so no digit of the film height is lost; r_1 < 0 means the pole with
//   delta_0 = delta_s e^{r_1 / xi}.
// - the top. A shot from the top pole (z_top, curvature (p + V'(z_top)) / (2 gamma) there).
// - matching. Both shots meet at half height; r and phi must agree there and the volume
//   (Int pi r^2 dz over both) must be the drop's: Newton on (r_1, z_top, p) with a difference
//   Jacobian. Each shot is GSL's Runge-Kutta-Prince-Dormand 8(9) with relative and absolute
//   tolerances 1e-12, the matching height hit by Newton on the arc length.
// The two ends are regular, so no shot passes a singular point.
//
// Read from the solution as from the FE drop: the sphere with its centre on the axis fitted
// to the meridian at given heights above the film (fit_cap_on_axis's rule, axisymmetric_case.hpp).

#include "adhesion/lennard_jones.hpp"
#include "adhesion/surface_energy_kernel.hpp"
#include "interfaces/tension_term.hpp"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>
#include <gsl/gsl_sf_bessel.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace verification {

/// The drop's binding potential V(z) = U_c(z) - Gamma w(z) per projected area (see above).
struct BindingPotential {
  cellspread::FlatGapLaw law;  ///< the adhesion's densities and pair (its sigma0)
  double cutoff_m = 0.0;       ///< the pair cutoff rc, m
  double contact_gap_m = 0.0;  ///< g_c of the contact weight, m
  double transition_m = 0.0;   ///< T of the contact weight, m
  double pulled_tension_N_per_m = 0.0;  ///< Gamma = gamma_ms (+ gamma_actin), N/m
  /// gamma_cs - gamma_cm, N/m: the cell's own tension is G(z) = gamma_cm + (gamma_cs - gamma_cm) w(z)
  /// (the tension term's first bracket); 0 for gamma_cs = gamma_cm.
  double contact_tension_change_N_per_m = 0.0;

  /// G(z), N/m, for the free tension gamma (= gamma_cm).
  double tension(double gamma, double z) const {
    return gamma + contact_tension_change_N_per_m * cellspread::contact_weight(z, contact_gap_m, transition_m).w;
  }
  /// G'(z), N/m^2.
  double tension_slope(double z) const {
    return contact_tension_change_N_per_m * cellspread::contact_weight(z, contact_gap_m, transition_m).dw_dg;
  }
  double value(double z) const {
    return cellspread::flat_energy_with_cutoff(law, z, cutoff_m, 3) -
           pulled_tension_N_per_m * cellspread::contact_weight(z, contact_gap_m, transition_m).w;
  }
  /// V'(z), Pa: the traction with the cutoff (dU_c/dz) and the weight's slope.
  double slope(double z) const {
    return cellspread::flat_traction_with_cutoff(law, z, cutoff_m, 3) -
           pulled_tension_N_per_m * cellspread::contact_weight(z, contact_gap_m, transition_m).dw_dg;
  }
};

/// One solved drop: the film, the pressure and the meridian from the bottom pole to the top.
struct SessileProfile {
  double pressure_Pa = 0.0;
  double film_height_m = 0.0;   ///< z_f: the flat film's height above the substrate
  double top_height_m = 0.0;
  double healing_length_m = 0.0;  ///< xi
  double volume_m3 = 0.0;
  double matching_error = 0.0;  ///< max of the scaled residuals at the solution
  std::vector<double> r, z;     ///< the meridian, z increasing, from the film's edge to the top
};

namespace detail {

struct ShotSettings {
  double gamma;
  const BindingPotential* potential;
  double pressure;
  double film;        // z_f
  double stiffness;   // V''(z_f), Pa/m
  double linear_gap;  // |delta| below which p + V'(z_f + delta) = V'' delta (no cancellation)
  double sign;        // +1: bottom shot (s increasing), -1: top shot (the meridian backwards)
  double length;      // L = sigma0: the state is (r / L, delta / L, phi, volume / L^3), t = s / L
};

/// The body force p + V'(z) at z = z_f + delta, without the cancellation at small delta.
inline double load(const ShotSettings& shot, double delta) {
  if (std::fabs(delta) < shot.linear_gap) return shot.stiffness * delta;
  return shot.pressure + shot.potential->slope(shot.film + delta);
}

/// y = (r, delta, phi, volume) in units of L (ShotSettings::length); t = s / L (bottom) or
/// -s / L (top).
inline int meridian_rates(double /*t*/, const double y[], double dydt[], void* settings) {
  const ShotSettings& shot = *static_cast<const ShotSettings*>(settings);
  const double r = y[0], phi = y[2];
  const double hoop = r > 0.0 ? std::sin(phi) / r : 0.0;
  const double z = shot.film + shot.length * y[1];
  dydt[0] = shot.sign * std::cos(phi);
  dydt[1] = shot.sign * std::sin(phi);
  // G (phi' + sin phi / r) = p + V'(z) + G'(z) cos phi (the header's balance with the tension G(z)).
  const double tension = shot.potential->tension(shot.gamma, z);
  const double tension_force = shot.potential->tension_slope(z) * std::cos(phi);
  dydt[2] = shot.sign * (shot.length * (load(shot, shot.length * y[1]) + tension_force) / tension - hoop);
  dydt[3] = shot.sign * std::numbers::pi * r * r * std::sin(phi);
  return GSL_SUCCESS;
}

/// Integrates y (scaled, see meridian_rates) from t = 0 until delta / L reaches `target`
/// (monotone along the meridian of a drop that curves one way) and returns the state there;
/// `trace` receives (r, z) in m along the way. Throws if the meridian turns back.
inline std::array<double, 4> shoot_to(ShotSettings shot, std::array<double, 4> y, double target, double step,
                                      std::vector<std::array<double, 2>>* trace) {
  gsl_odeiv2_system system{meridian_rates, nullptr, 4, &shot};
  gsl_odeiv2_driver* driver = gsl_odeiv2_driver_alloc_y_new(&system, gsl_odeiv2_step_rk8pd, 1e-3 * step, 1e-14, 1e-12);
  const auto release = [&] { gsl_odeiv2_driver_free(driver); };
  const auto reached = [&](const std::array<double, 4>& state) {
    return shot.sign > 0.0 ? state[1] >= target : state[1] <= target;
  };
  double t = 0.0;
  for (int i = 0; i < 1000000 && !reached(y); ++i) {
    const std::array<double, 4> before = y;
    const double t_before = t;
    if (gsl_odeiv2_driver_apply(driver, &t, t + step, y.data()) != GSL_SUCCESS) {
      release();
      throw std::runtime_error("sessile_profile: the integrator failed");
    }
    if (!(y[0] >= 0.0) || (shot.sign > 0.0 ? y[1] < before[1] : y[1] > before[1]) || y[2] < -1.0 ||
        y[2] > std::numbers::pi + 1.0) {
      release();
      throw std::runtime_error("sessile_profile: the meridian turned back before the matching height");
    }
    if (reached(y)) {
      // Newton on the step length from the state before the crossing: d delta / dt = sign sin phi.
      double h = (t - t_before) * (target - before[1]) / (y[1] - before[1]);
      for (int k = 0; k < 8; ++k) {
        std::array<double, 4> trial = before;
        double tt = t_before;
        gsl_odeiv2_driver_reset(driver);
        if (h > 0.0 && gsl_odeiv2_driver_apply(driver, &tt, t_before + h, trial.data()) != GSL_SUCCESS) {
          release();
          throw std::runtime_error("sessile_profile: the integrator failed near the matching height");
        }
        const double rate = shot.sign * std::sin(trial[2]);
        y = trial;
        if (std::fabs(trial[1] - target) <= 1e-14 * std::fabs(target) || rate == 0.0) break;
        h += (target - trial[1]) / rate;
      }
      break;
    }
    if (trace) trace->push_back({shot.length * y[0], shot.film + shot.length * y[1]});
  }
  release();
  if (std::fabs(y[1] - target) > 1e-12 * std::max(1.0, std::fabs(target))) {
    throw std::runtime_error("sessile_profile: the meridian did not reach the matching height");
  }
  return y;
}

}  // namespace detail

/// Solves the drop of `volume_m3` under surface tension `gamma` (N/m) and `potential`, starting
/// Newton from the spherical cap of `initial_angle_rad`. Throws std::runtime_error when Newton
/// does not converge.
inline SessileProfile solve_sessile_profile(double gamma, const BindingPotential& potential, double volume_m3,
                                            double initial_angle_rad) {
  constexpr double pi = std::numbers::pi;
  const double sigma0 = potential.law.lj.sigma0;
  const auto film_height = [&](double p) {
    // p + V'(z) = 0 on the repulsive side of the well, where the contact weight is 1.
    const double g_star = cellspread::flat_equilibrium_gap_with_cutoff(potential.law, potential.cutoff_m, 3);
    double lo = 0.5 * g_star, hi = g_star;
    for (int i = 0; i < 200 && hi - lo > 1e-16 * hi; ++i) {
      const double mid = 0.5 * (lo + hi);
      (p + potential.slope(mid) > 0.0 ? hi : lo) = mid;
    }
    return 0.5 * (lo + hi);
  };
  const auto stiffness_at = [&](double z) {
    const double h = 1e-5 * sigma0;
    return (potential.slope(z + h) - potential.slope(z - h)) / (2.0 * h);
  };
  const double delta_s = 1e-6 * sigma0;

  struct Evaluation {
    std::array<double, 3> residual{};
    SessileProfile profile;
  };
  const auto evaluate = [&](const std::array<double, 3>& u, bool keep_trace) {
    const double q = u[0], z_top = u[1], p = u[2];
    Evaluation e;
    SessileProfile& out = e.profile;
    out.pressure_Pa = p;
    out.film_height_m = film_height(p);
    out.top_height_m = z_top;
    const double k = stiffness_at(out.film_height_m);
    const double film_tension = potential.tension(gamma, out.film_height_m);  // gamma_cs where w = 1
    const double xi = std::sqrt(film_tension / k);
    out.healing_length_m = xi;
    const double radius = 2.0 * gamma / p;
    const double z_match = 0.5 * (out.film_height_m + z_top);
    const double L = sigma0;
    // The linear branch of the load below 1e-9 sigma0: there z_f + delta keeps 7 digits of delta.
    detail::ShotSettings bottom{gamma, &potential, p, out.film_height_m, k, 1e-9 * sigma0, 1.0, L};
    // The film's pole height delta_0 = delta_s e^{-q}. For q > 1 the shot starts on the film's
    // linear solution where delta = delta_s: r_1 solves I_0(r_1 / xi) = e^q (its log, by Newton);
    // else at the pole itself. One smooth family either way: the parameter is delta_0.
    std::array<double, 4> y{};
    double r1 = 0.0;
    if (q > 1.0) {
      double x = q;  // ln I_0(x) = x + ln I_0_scaled(x) ~ x for large x
      for (int iteration = 0; iteration < 60; ++iteration) {
        const double f = x + std::log(gsl_sf_bessel_I0_scaled(x)) - q;
        const double slope = gsl_sf_bessel_I1_scaled(x) / gsl_sf_bessel_I0_scaled(x);
        x = std::max(1e-3, x - f / slope);
        if (std::fabs(f) < 1e-15 * q) break;
      }
      r1 = x * xi;
      const double ratio = gsl_sf_bessel_I1_scaled(x) / gsl_sf_bessel_I0_scaled(x);
      y = {r1 / L, delta_s / L, std::atan(delta_s * ratio / xi), 0.0};
    } else {
      // From the pole: curvature k delta_0 / (2 gamma); start a hair off the axis on the pole's series.
      const double delta0 = delta_s * std::exp(-q);
      const double kappa = k * delta0 / (2.0 * film_tension);
      const double s = 1e-6 * xi;
      y = {s / L, (delta0 + 0.5 * kappa * s * s) / L, kappa * s, 0.0};
    }
    std::vector<std::array<double, 2>> lower, upper;
    const double fineness = keep_trace ? 0.001 : 0.01;  // the traced solution: its chords within 1e-7 R
    const double step = fineness * std::min(radius, 20.0 * xi) / L;
    const std::array<double, 4> from_below =
        detail::shoot_to(bottom, y, (z_match - out.film_height_m) / L, step, keep_trace ? &lower : nullptr);
    detail::ShotSettings top = bottom;
    top.sign = -1.0;
    const double kappa_top = (p + potential.slope(z_top)) / (2.0 * potential.tension(gamma, z_top));
    const double s = 1e-6 * radius;
    // The top shot runs the meridian backwards (t = -s / L): its volume rate -pi r^2 sin phi
    // accumulates minus the cap above it (the pole's own cap, pi kappa s^4 / 4, to start).
    const std::array<double, 4> yt = {s / L, (z_top - out.film_height_m - 0.5 * kappa_top * s * s) / L,
                                      pi - kappa_top * s, -0.25 * pi * kappa_top * s * s * s * s / (L * L * L)};
    const std::array<double, 4> from_above = detail::shoot_to(top, yt, (z_match - out.film_height_m) / L,
                                                              fineness * radius / L, keep_trace ? &upper : nullptr);
    const double film_part = pi * std::max(r1, 0.0) * std::max(r1, 0.0) * delta_s;  // below r1: < 1e-6 sigma0 thick
    const double volume = (from_below[3] - from_above[3]) * L * L * L + film_part;
    out.volume_m3 = volume;
    e.residual = {(from_below[0] - from_above[0]) * L / radius, from_below[2] - from_above[2],
                  (volume - volume_m3) / volume_m3};
    if (keep_trace) {
      for (const auto& point : lower) {
        out.r.push_back(point[0]);
        out.z.push_back(point[1]);
      }
      out.r.push_back(from_below[0] * L);
      out.z.push_back(z_match);
      for (auto it = upper.rbegin(); it != upper.rend(); ++it) {
        out.r.push_back((*it)[0]);
        out.z.push_back((*it)[1]);
      }
      out.r.push_back(0.0);
      out.z.push_back(z_top);
    }
    return e;
  };

  // Initial guess: the spherical cap of the initial angle with the drop's volume.
  const double c = std::cos(initial_angle_rad);
  const double radius0 = std::cbrt(3.0 * volume_m3 / (pi * (2.0 - 3.0 * c + c * c * c)));
  const double p0 = 2.0 * gamma / radius0;
  const double film0 = film_height(p0);
  const double xi0 = std::sqrt(potential.tension(gamma, film0) / stiffness_at(film0));
  // The film's edge where its linear growth from delta_s reaches 0.3 sigma0: r_1 = a - xi ln(..).
  const double r1_guess = radius0 * std::sin(initial_angle_rad) - xi0 * std::log(0.3 * sigma0 / delta_s);
  const double x_guess = r1_guess / xi0;
  std::array<double, 3> u = {x_guess > 0.0 ? x_guess + std::log(gsl_sf_bessel_I0_scaled(x_guess)) : -x_guess,
                             film0 + radius0 * (1.0 - c), p0};
  const auto norm = [](const std::array<double, 3>& f) {
    return std::max({std::fabs(f[0]), std::fabs(f[1]), std::fabs(f[2])});
  };
  Evaluation current = evaluate(u, false);
  for (int iteration = 0; iteration < 60 && norm(current.residual) > 1e-11; ++iteration) {
    const std::array<double, 3> steps = {1e-6, 1e-8 * radius0, 1e-8 * p0};
    double jacobian[3][3];
    for (int j = 0; j < 3; ++j) {
      std::array<double, 3> plus = u, minus = u;
      plus[j] += steps[j];
      minus[j] -= steps[j];
      const std::array<double, 3> fp = evaluate(plus, false).residual, fm = evaluate(minus, false).residual;
      for (int i = 0; i < 3; ++i) jacobian[i][j] = (fp[i] - fm[i]) / (2.0 * steps[j]);
    }
    // Solve J d = -F by Cramer's rule (3 x 3).
    const auto det3 = [](const double m[3][3]) {
      return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
             m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    };
    const double det = det3(jacobian);
    if (!(std::fabs(det) > 0.0)) throw std::runtime_error("sessile_profile: singular Newton matrix");
    std::array<double, 3> delta{};
    for (int j = 0; j < 3; ++j) {
      double m[3][3];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) m[a][b] = b == j ? -current.residual[a] : jacobian[a][b];
      delta[j] = det3(m) / det;
    }
    // Damped: halve the step until the residual falls (or the shots fail less far out).
    double lambda = 1.0;
    for (int halving = 0; halving < 30; ++halving, lambda *= 0.5) {
      const std::array<double, 3> trial = {u[0] + lambda * delta[0], u[1] + lambda * delta[1],
                                           u[2] + lambda * delta[2]};
      try {
        Evaluation next = evaluate(trial, false);
        if (norm(next.residual) < norm(current.residual)) {
          u = trial;
          current = std::move(next);
          break;
        }
      } catch (const std::runtime_error&) {
        // a shot turned back: a shorter step
      }
    }
  }
  if (!(norm(current.residual) <= 1e-9)) throw std::runtime_error("sessile_profile: Newton did not converge");
  Evaluation solved = evaluate(u, true);
  solved.profile.matching_error = norm(solved.residual);
  return solved.profile;
}

/// The meridian's radius at height z (linear between the traced points; z increasing).
inline double profile_radius_at(const SessileProfile& profile, double z) {
  const auto it = std::lower_bound(profile.z.begin(), profile.z.end(), z);
  if (it == profile.z.begin() || it == profile.z.end()) return NAN;
  const std::size_t i = static_cast<std::size_t>(it - profile.z.begin());
  const double t = (z - profile.z[i - 1]) / (profile.z[i] - profile.z[i - 1]);
  return profile.r[i - 1] + t * (profile.r[i] - profile.r[i - 1]);
}

}  // namespace verification
