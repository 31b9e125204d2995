#pragma once
// XDMF 3 index for snapshots stored in an HDF5 file, for ParaView's "XDMF Reader" (Xdmf3).
//
// Layout written:
//   Domain / Grid "TimeSeries" (Collection, Temporal)
//     Grid "snapshot_<k>" (Collection, Spatial) with <Time Value=t>, one per snapshot
//       Grid <body name> (Uniform), also carrying <Time Value=t>
//         Topology Quadrilateral (dim 2) | Hexahedron (dim 3), DataItem E x 2^dim Int 8
//         Geometry XY (dim 2) | XYZ (dim 3, or a dim-2 body placed in 3D space: an axisymmetric
//           run's meridian as points (r, 0, z), which ParaView's Rotational Extrusion revolves
//           about its default z axis), DataItem N x space_dim Float 8
//         Attribute per field, Center Node | Cell, DataItem N (or E) [x components]
// Every DataItem is Format="HDF" with text "<h5_file_name>:<dataset>"; h5_file_name is resolved
// by readers relative to the folder of the .xdmf file, so pass the bare file name when both sit
// in one folder. Attribute type from the component count: 1 Scalar, 2 or 3 Vector, 6 Tensor6,
// 9 Tensor, anything else Matrix. Field datasets are double (Float, Precision 8); topology is
// int64 (Int, Precision 8); coordinates double.

#include <filesystem>
#include <string>
#include <vector>

namespace cellspread::io {

struct XdmfField {
  std::string name;
  bool on_nodes = true;  ///< true: Center="Node" (node_count rows); false: Center="Cell"
  int components = 1;
  std::string dataset;  ///< HDF5 path of a double dataset, e.g. "/snapshots/3/cell/displacement"
};

struct XdmfBody {
  std::string name;
  int dim = 3;
  long node_count = 0;
  long element_count = 0;
  std::string coordinates_dataset;  ///< N x space_dim double (see io::write_mesh)
  std::string topology_dataset;     ///< E x 2^dim int64
  std::vector<XdmfField> fields;
  /// Columns of the coordinates: 0 means dim (XY or XYZ); 3 with dim 2 places the quads in 3D
  /// space (XYZ), as an axisymmetric run's index does. Last, so brace lists without it keep
  /// meaning what they did.
  int space_dim = 0;
};

struct XdmfSnapshot {
  double time = 0.0;  ///< s
  std::vector<XdmfBody> bodies;
};

/// Renders the XDMF document (exposed for tests and tools). Throws std::runtime_error on an
/// invalid description (dim not 2/3, space_dim neither 0, dim nor 3, negative counts, empty
/// names or dataset paths, non-finite time, components < 1).
std::string xdmf_document(const std::string& h5_file_name,
                          const std::vector<XdmfSnapshot>& snapshots);

/// Writes xdmf_document(...) to `xdmf_path` atomically (temporary sibling, fsync, rename), so a
/// reader never sees a half-written index. Call again after each snapshot to extend the index.
void write_xdmf(const std::filesystem::path& xdmf_path, const std::string& h5_file_name,
                const std::vector<XdmfSnapshot>& snapshots);

}  // namespace cellspread::io
