#include "substrate/modulus_profile.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace cellspread {

ModulusProfile::Kind modulus_profile_kind(const std::string& name) {
  if (name == "uniform") return ModulusProfile::Kind::uniform;
  if (name == "linear") return ModulusProfile::Kind::linear;
  if (name == "step") return ModulusProfile::Kind::step;
  throw std::invalid_argument("modulus profile '" + name + "': expected uniform, linear or step");
}

double youngs_modulus_at(const ModulusProfile& profile, double coordinate) {
  switch (profile.kind) {
    case ModulusProfile::Kind::uniform:
      return profile.youngs_modulus;
    case ModulusProfile::Kind::linear:
      return profile.youngs_modulus + profile.gradient * (coordinate - profile.origin);
    case ModulusProfile::Kind::step:
      return coordinate < profile.origin ? profile.youngs_modulus : profile.step_youngs;
  }
  return profile.youngs_modulus;
}

template <int dim>
std::vector<double> element_stiffness_scales(const Mesh<dim>& reference, const ModulusProfile& profile) {
  if (profile.axis < 0 || profile.axis >= dim - 1) {
    throw std::invalid_argument("modulus profile: axis " + std::to_string(profile.axis) +
                                " is not horizontal in a " + std::to_string(dim) + "D mesh");
  }
  if (!(profile.youngs_modulus > 0.0)) throw std::invalid_argument("modulus profile: E must be > 0");
  std::vector<double> scales(reference.elements.size(), 1.0);
  if (profile.kind == ModulusProfile::Kind::uniform) return scales;
  for (std::size_t e = 0; e < reference.elements.size(); ++e) {
    double centroid = 0.0;
    for (const int node : reference.elements[e]) centroid += reference.nodes[node][profile.axis];
    centroid /= Mesh<dim>::nodes_per_element;
    const double modulus = youngs_modulus_at(profile, centroid);
    if (!(modulus > 0.0) || !std::isfinite(modulus)) {
      char text[160];
      std::snprintf(text, sizeof text, "modulus profile: E = %.4g Pa at %.4g m along the axis (element %zu): it must "
                    "stay > 0 over the substrate", modulus, centroid, e);
      throw std::invalid_argument(text);
    }
    scales[e] = modulus / profile.youngs_modulus;
  }
  return scales;
}

template std::vector<double> element_stiffness_scales<2>(const Mesh<2>&, const ModulusProfile&);
template std::vector<double> element_stiffness_scales<3>(const Mesh<3>&, const ModulusProfile&);

}  // namespace cellspread
