#include "observe/measures.hpp"

#include <array>

namespace cellspread {

template <int dim>
std::span<const CellMeasure<dim>> cell_measures() {
  using Observation = CellObservation<dim>;
  static constexpr auto table = std::to_array<CellMeasure<dim>>({
      {"contact_radius_m", "m", [](const Observation& o) { return o.contact.contact_radius_m; }},
      {"spreading_area_m2", "m^2 (m in plane strain: the contact width)",
       [](const Observation& o) { return o.contact.spreading_area_m2; }},
      {"contact_face_area_m2", "m^2 (m in plane strain)", [](const Observation& o) { return o.contact.contact_face_area_m2; }},
      {"contact_radius_interpolated_m", "m (NaN: no substrate)",
       [](const Observation& o) { return o.contact.contact_radius_interpolated_m; }},
      {"spreading_area_interpolated_m2", "m^2 (m in plane strain: the contact width; NaN: no substrate)",
       [](const Observation& o) { return o.contact.spreading_area_interpolated_m2; }},
      {"contact_angle_deg", "deg (NaN: no contact)", [](const Observation& o) { return o.contact.contact_angle_deg; }},
      {"contact_angle_local_deg", "deg (NaN: no contact)",
       [](const Observation& o) { return o.contact.contact_angle_local_deg; }},
      {"min_scaled_jacobian", "-", [](const Observation& o) { return o.min_scaled_jacobian; }},
  });
  return table;
}

template std::span<const CellMeasure<2>> cell_measures<2>();
template std::span<const CellMeasure<3>> cell_measures<3>();

}  // namespace cellspread
