// Verification: Young's angle of the 2D droplet (studies/droplet2d.toml: plane-strain cell
// fluid with tensions, Eq. 13/24/32-42, and the coarse-grained adhesion, Eq. 9-12, above an
// elastic substrate) for theta = 60, 90 and 120 deg on a refinement series of the cell mesh.
//
// The study derives gamma_ms from the requested angle with the adhesion's work w counted:
//   cos theta = (gamma_ms - gamma_cs + w) / gamma_cm,
// the effective Young law of a drop held by a finite-range adhesion (reference/calibration.md).
// The drop starts as a circle 0.5 sigma0 above the substrate, adheres, spreads and settles; its
// angle is measured by a circle fit of the free surface above the adhesion's band against the
// cell's flat bottom (core/observe/contact_line.hpp), averaged over the last 1 us of 20 us.
// The shared settings and their reasons are in droplet_case.hpp.
//
// Refinement series: disk cores of 6, 8 and 12 cells with 3, 4 and 6 shell layers (the shipped
// study has 10 and 5), i.e. 24, 32 and 48 surface segments; sigma0 / r = 0.2 throughout (the
// paper's sigma0 = 1 um, r = 5 um). Asserted: the finest mesh within 2 deg of the requested
// angle (the tolerance, for a sharp-interface law applied to a model whose interface
// has the width of the adhesion's range). Printed: the error per mesh and the observed order
// between successive meshes, p = ln(e_coarse / e_fine) / ln(n_fine / n_coarse) (meaningful
// only while the errors keep their sign).
//
//   young_angle_droplet2d [--data FILE.csv] [--adhesion-sweep]
// --data writes every run as CSV (the chart of paper/figures is made from it by
// tools/plot_young.py); --adhesion-sweep adds the 90 deg droplet on the middle mesh at w /
// gamma_cm = 0.025 ... 0.8, where the angle error against adhesion strength is charted.

#include "check.hpp"
#include "droplet_case.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace {

using verification::DropletMesh;
using verification::DropletResult;

struct Row {
  double requested_deg;
  double work_over_gamma_cm;
  DropletMesh mesh;
  DropletResult result;
};

std::string angle_override(double degrees) {
  char text[64];
  std::snprintf(text, sizeof text, "interface.theta_young_deg=%.17g", degrees);
  return text;
}

void print_row(const Row& row) {
  const DropletResult& r = row.result;
  std::printf("  theta %5.1f  w/gamma_cm %5.3f  core %2d shell %d  h_min %.3e m  measured %8.3f  error %+7.3f deg"
              "  drift(last 2 us) %+.3f  width %.3f um  min J %.3f  wall %.1f s  exit %d\n",
              row.requested_deg, row.work_over_gamma_cm, row.mesh.core_cells, row.mesh.shell_layers,
              r.smallest_element_m, r.measured_deg, r.measured_deg - r.expected_deg, r.drift_deg,
              r.contact_width_m * 1e6, r.min_scaled_jacobian, r.wall_s, r.exit_code);
  std::fflush(stdout);
}

void write_csv(const std::string& path, const std::vector<Row>& rows) {
  std::FILE* file = std::fopen(path.c_str(), "w");
  if (!file) {
    std::fprintf(stderr, "young_angle_droplet2d: cannot write %s\n", path.c_str());
    return;
  }
  std::fprintf(file, "requested_deg,work_over_gamma_cm,core_cells,shell_layers,smallest_element_m,"
                     "expected_deg,measured_deg,error_deg,drift_deg,contact_width_m,min_scaled_jacobian,wall_s\n");
  for (const Row& row : rows) {
    const DropletResult& r = row.result;
    std::fprintf(file, "%.6g,%.6g,%d,%d,%.6e,%.6f,%.6f,%.6f,%.6f,%.6e,%.4f,%.3f\n", row.requested_deg,
                 row.work_over_gamma_cm, row.mesh.core_cells, row.mesh.shell_layers, r.smallest_element_m,
                 r.expected_deg, r.measured_deg, r.measured_deg - r.expected_deg, r.drift_deg, r.contact_width_m,
                 r.min_scaled_jacobian, r.wall_s);
  }
  std::fclose(file);
  std::printf("wrote %s\n", path.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  std::string data_path;
  bool adhesion_sweep = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--data") == 0 && i + 1 < argc) {
      data_path = argv[++i];
    } else if (std::strcmp(argv[i], "--adhesion-sweep") == 0) {
      adhesion_sweep = true;
    } else {
      std::fprintf(stderr, "usage: young_angle_droplet2d [--data FILE.csv] [--adhesion-sweep]\n");
      return 2;
    }
  }

  verification::Checks checks("Young's angle of the 2D droplet (refinement series, sigma0 / r = 0.2)");
  const std::vector<DropletMesh> meshes = {{6, 3}, {8, 4}, {12, 6}};
  const std::vector<std::string> base = verification::young_overrides();
  std::vector<Row> rows;
  for (const double requested : {60.0, 90.0, 120.0}) {
    std::vector<double> errors;
    for (const DropletMesh& mesh : meshes) {
      std::vector<std::string> overrides = verification::with_mesh(base, mesh);
      overrides.push_back(angle_override(requested));
      Row row{requested, verification::kWorkOverGammaCm, mesh, verification::run_droplet(overrides)};
      print_row(row);
      errors.push_back(row.result.measured_deg - row.result.expected_deg);
      rows.push_back(row);
    }
    for (std::size_t i = 1; i < errors.size(); ++i) {
      const bool same_sign = errors[i] * errors[i - 1] > 0.0;
      const double order = std::log(std::fabs(errors[i - 1] / errors[i])) /
                           std::log(static_cast<double>(meshes[i].core_cells) / meshes[i - 1].core_cells);
      std::printf("  theta %5.1f  observed order between core %d and %d: %s%.2f\n", requested,
                  meshes[i - 1].core_cells, meshes[i].core_cells, same_sign ? "" : "(errors change sign) ", order);
    }
    const Row& finest = rows.back();
    checks.absolute("theta = " + std::to_string(static_cast<int>(requested)) + " deg, finest mesh (core 12)",
                    finest.result.measured_deg, finest.result.expected_deg, 2.0,
                    "deg, the issue's tolerance for Young's law on a model whose interface is sigma0 wide");
    checks.absolute("theta = " + std::to_string(static_cast<int>(requested)) + " deg, settled (drift over last 2 us)",
                    finest.result.drift_deg, 0.0, 0.1,
                    "deg: the creep left at t_end is small against the 2 deg asked");
  }

  if (adhesion_sweep) {
    const DropletMesh mesh = meshes[1];
    for (const double ratio : {0.025, 0.05, 0.1, 0.2, 0.4, 0.8}) {
      std::vector<std::string> overrides = verification::with_mesh(verification::young_overrides(ratio), mesh);
      overrides.push_back(angle_override(90.0));
      Row row{90.0, ratio, mesh, verification::run_droplet(overrides)};
      print_row(row);
      rows.push_back(row);
    }
  }
  if (!data_path.empty()) write_csv(data_path, rows);
  return checks.exit_code();
}
