#pragma once
// Every strain energy law of the substrate, as one table: SubstrateLawList. The choice
// `substrate.material` lists their names in this order, and the kernel (substrate/elastic_kernel)
// runs the one a study names.
//
// Adding a law: a header with a struct like NeoHookean (substrate/neo_hookean_law.hpp) --
//   static constexpr std::string_view name, description;   // the choice and its help text
//   template <int dim, bool with_energy>
//   static Matrix<dim, dim> point(const SvkMaterial&, const Matrix<dim, dim>& H, double& energy);
//     // first Piola-Kirchhoff stress P (Pa) at H = F - I; W (J per reference m^3) into energy
//   template <int dim> static Matrix<dim, dim> volumetric_rate_direction(const Matrix<dim, dim>& F);
//     // D with d(the volumetric measure) = D : dF: the implicit volumetric operator's rows
// -- its tests (the stress against the energy's derivative, the small-strain limit), and one
// entry in SubstrateLawList below.

#include "substrate/neo_hookean_law.hpp"
#include "substrate/svk_law.hpp"

#include <array>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>

namespace cellspread {

/// The table. The first is the default (the paper's).
using SubstrateLawList = std::tuple<StVenantKirchhoff, NeoHookean>;

inline constexpr std::size_t kSubstrateLawCount = std::tuple_size_v<SubstrateLawList>;

/// The laws' names, in the table's order.
inline constexpr std::array<std::string_view, kSubstrateLawCount> substrate_law_names() {
  return []<std::size_t... i>(std::index_sequence<i...>) {
    return std::array<std::string_view, kSubstrateLawCount>{std::tuple_element_t<i, SubstrateLawList>::name...};
  }(std::make_index_sequence<kSubstrateLawCount>{});
}

/// The laws' descriptions, in the table's order.
inline constexpr std::array<std::string_view, kSubstrateLawCount> substrate_law_descriptions() {
  return []<std::size_t... i>(std::index_sequence<i...>) {
    return std::array<std::string_view, kSubstrateLawCount>{
        std::tuple_element_t<i, SubstrateLawList>::description...};
  }(std::make_index_sequence<kSubstrateLawCount>{});
}

/// The index of the law called `name` (SvkMaterial::law); std::invalid_argument for no such law.
inline std::size_t substrate_law_index(std::string_view name) {
  const auto names = substrate_law_names();
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return i;
  }
  throw std::invalid_argument("no substrate law '" + std::string(name) + "'");
}

/// The index of law Law in the table.
template <class Law>
constexpr std::size_t substrate_law_index_of() {
  return []<std::size_t... i>(std::index_sequence<i...>) {
    std::size_t index = kSubstrateLawCount;
    ((std::is_same_v<Law, std::tuple_element_t<i, SubstrateLawList>> ? index = i : index), ...);
    return index;
  }(std::make_index_sequence<kSubstrateLawCount>{});
}

/// Calls visitor.template operator()<Law>() with the law of index `law`; std::invalid_argument
/// for an index past the table.
template <class Visitor>
decltype(auto) visit_substrate_law(std::size_t law, Visitor&& visitor) {
  if (law >= kSubstrateLawCount) throw std::invalid_argument("no substrate law of index " + std::to_string(law));
  return [&]<std::size_t... i>(std::index_sequence<i...>) -> decltype(auto) {
    using Result = decltype(visitor.template operator()<std::tuple_element_t<0, SubstrateLawList>>());
    if constexpr (std::is_void_v<Result>) {
      ((law == i ? (visitor.template operator()<std::tuple_element_t<i, SubstrateLawList>>(), true) : false) || ...);
    } else {
      Result result{};
      ((law == i ? (result = visitor.template operator()<std::tuple_element_t<i, SubstrateLawList>>(), true) : false) ||
       ...);
      return result;
    }
  }(std::make_index_sequence<kSubstrateLawCount>{});
}

/// The implicit volumetric operator's direction D at F for the law of index `law` (each law's
/// volumetric_rate_direction): d(the volumetric measure) = D : dF, tr E for St. Venant-Kirchhoff
/// (D = F), ln J for neo-Hookean (D = F^-T). The operator (a time.scheme with the substrate's
/// bulk) keeps the tangent's part of order lambda, (K_lambda w)_a = lambda sum_q (D_q : grad_X w)
/// D_q grad_X N_a w_q det J0_q, symmetric positive semidefinite, and drops the one of order the
/// pressure. std::invalid_argument for an index past the table.
template <int dim>
Eigen::Matrix<double, dim, dim> volumetric_rate_direction(std::size_t law, const Eigen::Matrix<double, dim, dim>& F) {
  return visit_substrate_law(law, [&]<class Law>() { return Law::template volumetric_rate_direction<dim>(F); });
}

}  // namespace cellspread
