// Regression references: the headline numbers of every study in studies/ (what `cellspread
// params` derives: angles, adhesion law, meshes, critical steps, warning count) against
// reference/derived_physics.txt, so a change that moves any of them is seen.
//
// Regenerate after an intended change (and say why in the commit):
//   CELLSPREAD_REGENERATE=1 ./build/release/tests/cellspread_unit_tests --gtest_filter='Regression*'

#include "scene/derived_physics.hpp"
#include "params/study.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

const fs::path kSource = CELLSPREAD_SOURCE_DIR;
const fs::path kReference = kSource / "reference" / "derived_physics.txt";
// Closed forms and mesh geometry: only round-off (and libm differences across machines) can
// move them, so a relative 1e-9 catches every real change.
constexpr double kRelativeTolerance = 1e-9;

using Quantities = std::vector<std::pair<std::string, double>>;

Quantities headline_numbers(const cellspread::DerivedPhysics& d) {
  Quantities q{
      {"cos_theta_young", d.young.cosine},
      {"cos_theta_modified", d.modified.cosine},
      {"cos_theta_effective", d.effective.cosine},
      {"cos_theta_effective_modified", d.effective_modified.cosine},
      {"flat_gap_m", d.flat_gap_m},
      {"adhesion_work_J_per_m2", d.adhesion_work_J_per_m2},
      {"peak_traction_Pa", d.peak_traction_Pa},
      {"cell_elements", static_cast<double>(d.cell_mesh.elements)},
      {"cell_nodes", static_cast<double>(d.cell_mesh.nodes)},
      {"cell_min_characteristic_length_m", d.cell_mesh.quality.min_characteristic_length},
      {"cell_min_scaled_jacobian", d.cell_mesh.quality.min_scaled_jacobian},
      {"dt_used_s", d.dt_used_s},
      {"warning_count", static_cast<double>(d.warnings.size())},
  };
  if (d.substrate_mesh) {
    q.emplace_back("substrate_elements", d.substrate_mesh->elements);
    q.emplace_back("substrate_nodes", d.substrate_mesh->nodes);
    q.emplace_back("substrate_min_characteristic_length_m", d.substrate_mesh->quality.min_characteristic_length);
  }
  for (const auto& step : d.critical_steps) q.emplace_back("dt_critical_" + step.mechanism + "_s", step.dt);
  return q;
}

std::vector<std::string> study_files() {
  std::vector<std::string> names;
  for (const auto& entry : fs::recursive_directory_iterator(kSource / "studies")) {
    if (entry.path().extension() == ".toml") {
      names.push_back(fs::relative(entry.path(), kSource / "studies").generic_string());
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::map<std::string, double> read_reference() {
  std::map<std::string, double> values;
  std::ifstream in(kReference);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string study, quantity;
    double value = 0.0;
    if (fields >> study >> quantity >> value) values[study + " " + quantity] = value;
  }
  return values;
}

TEST(Regression, DerivedPhysicsOfEveryStudyMatchesReference) {
  std::map<std::string, Quantities> measured;
  for (const std::string& name : study_files()) {
    const auto study = cellspread::load_study((kSource / "studies" / name).string());
    measured[name] = headline_numbers(cellspread::derive_physics(study.parameters));
  }

  if (std::getenv("CELLSPREAD_REGENERATE")) {
    std::ofstream out(kReference);
    out << "# Headline numbers of every study in studies/ (what `cellspread params` derives).\n"
           "# Checked by tests/test_regression.cpp at relative tolerance 1e-9: closed forms and\n"
           "# mesh geometry, which only round-off can move.\n"
           "# Regenerate: CELLSPREAD_REGENERATE=1 ./build/release/tests/cellspread_unit_tests "
           "--gtest_filter='Regression*'\n"
           "# study quantity value\n";
    out.precision(12);
    for (const auto& [name, quantities] : measured) {
      for (const auto& [quantity, value] : quantities) out << name << " " << quantity << " " << value << "\n";
    }
    GTEST_SKIP() << "regenerated " << kReference;
  }

  const auto reference = read_reference();
  ASSERT_FALSE(reference.empty()) << "no reference at " << kReference;
  for (const auto& [name, quantities] : measured) {
    for (const auto& [quantity, value] : quantities) {
      const auto found = reference.find(name + " " + quantity);
      if (found == reference.end()) {
        ADD_FAILURE() << name << " " << quantity << " = " << value << " has no reference (regenerate)";
        continue;
      }
      const double scale = std::max(std::fabs(found->second), 1e-300);
      EXPECT_LE(std::fabs(value - found->second) / scale, kRelativeTolerance)
          << name << " " << quantity << ": " << value << " against reference " << found->second;
    }
  }
}

}  // namespace
