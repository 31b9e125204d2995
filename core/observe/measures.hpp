#pragma once
// The cell's measures written to /series at every series row, as one table: each row a name
// (/series/<name>), its unit and the function that computes it from one observation of the
// cell. The output writes them in one loop, in the table's order; a checkpoint counts their
// rows, a resume reopens them by name.
//
// Adding a measure is one row of cell_measures() (measures.cpp): its compute function reads
// the observation (the contact-line analysis of Sec. 3.1, Figs. 8-9, the worst element, and the
// whole system state for anything else) and returns one number in the row's unit (SI; 2D
// scenes per metre of depth where the unit is per length).

#include "observe/contact_line.hpp"
#include "solver/system.hpp"

#include <span>
#include <string_view>

namespace cellspread {

/// One instant of the cell, as the measures see it.
template <int dim>
struct CellObservation {
  const SystemState<dim>& state;           ///< every body's x and v (the cell is body 0)
  const ContactLineMeasures<dim>& contact;  ///< the contact line's analysis (observe/contact_line.hpp)
  double min_scaled_jacobian;              ///< the cell's worst element now
};

template <int dim>
struct CellMeasure {
  std::string_view name;  ///< the dataset /series/<name>
  std::string_view unit;  ///< its `units` attribute
  double (*compute)(const CellObservation<dim>& observation);
};

/// The table, in the order the columns are written.
template <int dim>
std::span<const CellMeasure<dim>> cell_measures();

}  // namespace cellspread
