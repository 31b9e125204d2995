#pragma once
// The substrate's Young's modulus as a field along one horizontal axis (a stiffness gradient or
// step, the scene of durotaxis), at a fixed Poisson ratio. Not in the paper, whose substrates
// I-III are uniform (Eq. 49-51).
//
// At fixed nu both Lame constants (Eq. 47-48) scale with E, and the stresses of both substrate
// laws are linear in (lambda, mu): an element of modulus E_e = s_e E stores s_e times the energy
// of one of modulus E at the same strain. The kernel therefore takes s_e as a factor on the
// element's Gauss weights (substrate/elastic_kernel.hpp), and its P-wave speed c sqrt(s_e) into
// its critical step (the stiffest element binds). Each element takes the modulus at its
// reference centroid.
//   uniform: E(x) = E
//   linear:  E(x) = E + G (x_a - x_0)
//   step:    E(x) = E for x_a < x_0, E_step for x_a >= x_0
// with x_a the coordinate along `axis` (0 = x, 1 = y in 3D).

#include "mesh/mesh.hpp"

#include <string>
#include <vector>

namespace cellspread {

struct ModulusProfile {
  enum class Kind { uniform, linear, step };
  Kind kind = Kind::uniform;
  double youngs_modulus = 0.0;  ///< E at x_0 (and on the step's low side), Pa
  double gradient = 0.0;        ///< G = dE/dx_a of the linear profile, Pa/m
  double step_youngs = 0.0;     ///< E_step on the step's high side, Pa
  double origin = 0.0;          ///< x_0, m
  int axis = 0;                 ///< 0 = x, 1 = y (3D)
};

/// "uniform", "linear", "step" as a Kind; throws std::invalid_argument for another name.
ModulusProfile::Kind modulus_profile_kind(const std::string& name);

/// E at the coordinate x_a along the profile's axis, Pa (may be <= 0 for a linear profile
/// reaching too far: the caller checks its range).
double youngs_modulus_at(const ModulusProfile& profile, double coordinate);

/// s_e = E(centroid_e) / profile.youngs_modulus per element of `reference`. Throws
/// std::invalid_argument when an element's modulus is not > 0 (the message names the element's
/// centroid along the axis and its E) or the axis is not horizontal for the mesh.
template <int dim>
std::vector<double> element_stiffness_scales(const Mesh<dim>& reference, const ModulusProfile& profile);

}  // namespace cellspread
