// Verification: a weakly polarised cell crawls at a speed linear in its asymmetry. The crawling
// scene of studies/crawl2d.toml (plane strain, contact friction 5000 Pa s/m, the adhesion's
// quadrature of order 5) settles for 10 us with the actin tension off; from then on the actin
// tension gamma_actin (1 + a) at the front and (1 - a) at the rear pulls it along +x with the net
// 2 a gamma_actin, which the friction takes. For small a the response is linear: the speed over a
// fixed window divided by a is the same for every a. Three runs, a = 0.05, 0.1 and 0.2, each to
// 25 us, the speed the centre of mass's mean over 12-25 us.
// The substrate is 10x the study's (E = 2.2 MPa): on the study's 220 kPa the cell's pull raises a
// ridge under each contact line, and that ridge's response on the substrate's mesh is not
// converged (crawl2d.toml's header: twice the top elements move a = 0.05 / 0.1 / 0.2 by +40 / -17
// / +6 %) and not linear (a = 0.05 stalls at 22 us). The stiffer substrate deforms a tenth as
// much and leaves the pull and the friction, which this case checks.
// Asserted: the largest over the smallest of v / a below 1.10 (the 10 %), each run reaching
// t_end, every speed positive (along the polarity, +x).

#include "check.hpp"
#include "droplet_case.hpp"

#include "params/study.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace {

constexpr double kWindowStart = 12e-6;  // s: 2 us after the actin tension switches on
constexpr double kWindowEnd = 25e-6;    // s: t_end

struct Crawl {
  double asymmetry = 0.0;
  int exit_code = -1;
  double speed_m_per_s = std::nan("");
  double wall_s = 0.0;
};

/// x of the centre of mass at time t, linear between the series' rows.
double centroid_x_at(const verification::CentroidTrack& track, double t) {
  const std::vector<double>& time = track.time_s;
  const auto after = std::lower_bound(time.begin(), time.end(), t);
  if (after == time.begin()) return track.x_m.front();
  if (after == time.end()) return track.x_m.back();
  const std::size_t i = static_cast<std::size_t>(after - time.begin());
  const double w = (t - time[i - 1]) / (time[i] - time[i - 1]);
  return (1.0 - w) * track.x_m[i - 1] + w * track.x_m[i];
}

Crawl run_and_measure(double asymmetry) {
  char value[64];
  std::snprintf(value, sizeof value, "%.17g", asymmetry);
  const cellspread::Study study = cellspread::load_study(
      "embedded:crawl2d.toml", {std::string("interface.actin_asymmetry=") + value, "interface.actin_on_time=1e-5",
                                "substrate.youngs_modulus=2.2e6", "time.t_end=2.5e-5"});
  const verification::CentroidTrack track = verification::run_and_track_centroid(study, "crawl-linear-" + std::string(value));
  Crawl crawl;
  crawl.asymmetry = asymmetry;
  crawl.exit_code = track.exit_code;
  crawl.wall_s = track.wall_s;
  if (track.exit_code == 0) {
    crawl.speed_m_per_s =
        (centroid_x_at(track, kWindowEnd) - centroid_x_at(track, kWindowStart)) / (kWindowEnd - kWindowStart);
  }
  return crawl;
}

}  // namespace

int main() {
  verification::Checks checks("the crawling speed is linear in a small asymmetry (2D, a = 0.05, 0.1, 0.2)");
  std::vector<Crawl> crawls;
  for (const double a : {0.05, 0.1, 0.2}) crawls.push_back(run_and_measure(a));
  double lowest = std::numeric_limits<double>::infinity(), highest = -lowest;
  for (const Crawl& crawl : crawls) {
    const double per_a = crawl.speed_m_per_s / crawl.asymmetry;
    std::printf("  a = %.2f: speed %.4e m/s over 12-25 us, %.4f m/s per unit a, wall %.1f s, exit %d\n", crawl.asymmetry,
                crawl.speed_m_per_s, per_a, crawl.wall_s, crawl.exit_code);
    char name[64];
    std::snprintf(name, sizeof name, "a = %.2f", crawl.asymmetry);
    checks.absolute(std::string(name) + ": the run reaches t_end", crawl.exit_code, 0, 0, "exit code of the run");
    checks.at_least(std::string(name) + ": speed along the polarity (m/s)", crawl.speed_m_per_s, 0.0,
                    "the pull is along +x");
    lowest = std::min(lowest, per_a);
    highest = std::max(highest, per_a);
  }
  checks.absolute("largest / smallest of speed / a, minus 1", highest / lowest - 1.0, 0.0, 0.10,
                  "the issue's bound: linear in a within 10 %");
  return checks.exit_code();
}
