#pragma once
// A small RAII layer over the HDF5 C API (1.10) for cellspread's results, meshes and checkpoints.
//
// Conventions
//  * Paths are HDF5 paths from the file root ("/mesh/cell/coordinates"; a leading '/' is optional).
//    Writing a dataset or group creates the missing intermediate groups.
//  * Every failure throws std::runtime_error("<file>: <object>: <what> (<HDF5 reason>)"). HDF5's
//    automatic error-stack printing is switched off on every call into this layer, so a user sees
//    that one line and not a stack dump.
//  * On-disk types are little-endian: double -> IEEE F64LE, int32 -> STD_I32LE, int64 -> STD_I64LE.
//    Datasets are row-major (C order); dims are given slowest-varying first, as in h5py/numpy.
//  * Attribute types: double (F64LE scalar), int64 (I64LE scalar), bool (I8LE scalar holding 0 or 1;
//    h5py reads it as numpy.int8), string (UTF-8, variable length by default, fixed length on
//    request; both read back), vector<double> (1-D F64LE; empty vectors use a null dataspace).
//  * Writing an existing dataset or attribute replaces it (HDF5 does not reclaim the old space;
//    use h5repack to compact a file that was rewritten many times).
//
// Another process reading a file while it is being written
//  * flush() (and SeriesAppender::flush()) write all data and metadata to disk. HDF5 1.10 locks a
//    file opened for writing, so the reader must disable locking (HDF5_USE_FILE_LOCKING=FALSE in
//    its environment) and re-open the file to see new rows; or
//  * SWMR: create the file with FileOptions{.swmr_compatible = true}, create every dataset,
//    call start_swmr_write(), then only append (SeriesAppender) and flush; readers open with
//    H5File::open_read_only(path, ReadMode::swmr) and see rows as they are flushed. No new
//    groups, datasets or attributes can be created in SWMR-write mode.

#include "mesh/mesh.hpp"

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace cellspread::io {

/// Dataset dimensions, slowest-varying first. An empty Dims is a scalar (one element).
using Dims = std::vector<std::uint64_t>;

/// A dataset read back: flat row-major data and its dimensions.
template <class T>
struct DatasetData {
  std::vector<T> data;
  Dims dims;
};

enum class ObjectKind { missing, group, dataset, other };
enum class StringStorage { variable_length, fixed_length };

/// Options for H5File::create.
struct FileOptions {
  /// Use the latest file format (HDF5 1.10), required for SWMR; older HDF5 (< 1.10) cannot read it.
  bool swmr_compatible = false;
};

/// How H5File::open_read_only opens a file.
enum class ReadMode {
  normal,  ///< ordinary read-only open (takes HDF5's file lock)
  swmr     ///< single-writer/multiple-reader: reads while another process appends
};

/// Raw HDF5 identifier (hid_t is int64_t since HDF5 1.10).
using Hid = std::int64_t;

/// An open HDF5 file. Move-only; the destructor closes it (errors on close are swallowed, call
/// close() to see them).
class H5File {
 public:
  /// Creates (truncating) `path`.
  static H5File create(const std::filesystem::path& path, FileOptions options = {});
  /// Opens an existing file read-only. Throws if it does not exist or is not HDF5.
  static H5File open_read_only(const std::filesystem::path& path, ReadMode mode = ReadMode::normal);
  /// Opens an existing file for reading and writing.
  static H5File open_read_write(const std::filesystem::path& path);

  /// No file (is_open() false); assign one of the factories' results to it.
  H5File() = default;
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;
  H5File(H5File&& other) noexcept;
  H5File& operator=(H5File&& other) noexcept;
  ~H5File();

  const std::filesystem::path& path() const { return path_; }
  bool is_open() const { return id_ >= 0; }
  bool writable() const { return writable_; }
  /// The raw file identifier, for HDF5 calls this layer does not wrap. Do not close it.
  Hid id() const;

  /// Writes all buffers of this file to disk (H5Fflush, global scope).
  void flush();
  /// Closes the file now, throwing if HDF5 reports an error. Idempotent.
  void close();
  /// Switches a file created with swmr_compatible = true to SWMR-write mode.
  void start_swmr_write();

  // --- structure ------------------------------------------------------------------------------
  /// True if every component of `path` exists (false, not an exception, for missing parents).
  bool exists(const std::string& path) const;
  ObjectKind kind(const std::string& path) const;
  /// Creates a group and any missing parents; no-op if the group exists.
  void create_group(const std::string& path);
  /// Unlinks a group or dataset (and everything below it); no-op if it does not exist.
  void remove(const std::string& path);
  /// Names of the links directly inside group `path`, sorted by name.
  std::vector<std::string> children(const std::string& path) const;

  // --- datasets -------------------------------------------------------------------------------
  /// Writes a dataset of shape `dims` from row-major `data` (data.size() must equal the product
  /// of dims). Creates intermediate groups; replaces an existing dataset.
  void write_dataset(const std::string& path, std::span<const double> data, const Dims& dims);
  void write_dataset(const std::string& path, std::span<const std::int32_t> data, const Dims& dims);
  void write_dataset(const std::string& path, std::span<const std::int64_t> data, const Dims& dims);

  /// Reads a whole dataset. T is double, std::int32_t or std::int64_t. Integer datasets read as
  /// double are converted; reading a floating-point dataset as an integer, or an integer dataset
  /// wider than T, throws instead of silently truncating.
  template <class T>
  DatasetData<T> read_dataset(const std::string& path) const;
  Dims dataset_dims(const std::string& path) const;

  // --- attributes (on "/" , a group or a dataset) ---------------------------------------------
  void write_attribute(const std::string& object, const std::string& name, double value);
  void write_attribute(const std::string& object, const std::string& name, std::int64_t value);
  void write_attribute(const std::string& object, const std::string& name, bool value);
  void write_attribute(const std::string& object, const std::string& name, std::string_view value,
                       StringStorage storage = StringStorage::variable_length);
  void write_attribute(const std::string& object, const std::string& name,
                       std::span<const double> values);
  /// String literals are strings (not bools).
  void write_attribute(const std::string& object, const std::string& name, const char* value) {
    write_attribute(object, name, std::string_view(value));
  }
  /// Any other integer type is stored as int64.
  template <class I>
    requires(std::is_integral_v<I> && !std::is_same_v<I, bool> && !std::is_same_v<I, std::int64_t>)
  void write_attribute(const std::string& object, const std::string& name, I value) {
    write_attribute(object, name, static_cast<std::int64_t>(value));
  }

  /// Reads an attribute. T is double, std::int64_t, bool, std::string or std::vector<double>.
  /// Integer attributes read as double are converted; bool accepts any integer attribute equal
  /// to 0 or 1; std::vector<double> accepts a scalar or an array of any rank (flattened).
  template <class T>
  T read_attribute(const std::string& object, const std::string& name) const;
  bool has_attribute(const std::string& object, const std::string& name) const;
  /// Attribute names of `object`, sorted.
  std::vector<std::string> attribute_names(const std::string& object) const;

 private:
  H5File(Hid id, std::filesystem::path path, bool writable, bool swmr_read);
  void require_open() const;
  void require_writable(const std::string& object) const;
  template <class T>
  void write_dataset_impl(const std::string& path, std::span<const T> data, const Dims& dims);

  Hid id_ = -1;
  std::filesystem::path path_;
  bool writable_ = false;
  bool swmr_read_ = false;
};

/// Appends one value (1-D dataset, row_width == 0) or one fixed-length row (2-D N x row_width)
/// per call to a chunked dataset with unlimited first dimension, e.g. /series/time and
/// /series/cell_extent_m (N x 3). If the dataset exists it is reopened and appending continues
/// after its last row (checkpoint/resume); its shape must match. Move-only; holds the dataset
/// open (HDF5 keeps the file open until the appender is destroyed too).
/// T is double, std::int32_t or std::int64_t.
template <class T>
class BasicSeriesAppender {
 public:
  BasicSeriesAppender(H5File& file, const std::string& path, std::uint64_t row_width = 0,
                      std::uint64_t chunk_rows = 1024);
  BasicSeriesAppender(const BasicSeriesAppender&) = delete;
  BasicSeriesAppender& operator=(const BasicSeriesAppender&) = delete;
  BasicSeriesAppender(BasicSeriesAppender&& other) noexcept;
  BasicSeriesAppender& operator=(BasicSeriesAppender&& other) noexcept;
  ~BasicSeriesAppender();

  /// Appends one value to a 1-D series.
  void append(T value);
  /// Appends one row to a 2-D series (row.size() == row_width); to a 1-D series, appends
  /// row.size() values.
  void append(std::span<const T> row);
  /// Drops rows beyond `rows` (resume from a checkpoint taken at an earlier step).
  void truncate(std::uint64_t rows);
  /// Flushes the dataset and the file so another process can read every appended row.
  void flush();

  std::uint64_t rows() const { return rows_; }
  std::uint64_t row_width() const { return row_width_; }
  const std::string& dataset_path() const { return path_; }

 private:
  void close_noexcept() noexcept;
  void write_rows(const T* data, std::uint64_t count);

  Hid dataset_ = -1;
  std::filesystem::path file_path_;
  std::string path_;
  std::uint64_t row_width_ = 0;
  std::uint64_t rows_ = 0;
};

using SeriesAppender = BasicSeriesAppender<double>;
using IntSeriesAppender = BasicSeriesAppender<std::int64_t>;

/// Writes a mesh under `group` (created if missing):
///   group/coordinates          N x dim  double, attribute units = "m"
///   group/topology             E x 2^dim int64, VTK node order, attribute cell_type =
///                              "Quadrilateral" | "Hexahedron" (the XDMF topology name)
///   group/face_sets/<name>     F x 2^(dim-1) int64, one group face_sets even if empty
///   group/node_sets/<name>     M int64
///   attributes on group:       dim, node_count, element_count (int64)
/// Set names must be valid HDF5 link names (non-empty, no '/', not ".").
/// dim is 2 or 3 (explicitly instantiated).
template <int dim>
void write_mesh(H5File& file, const std::string& group, const Mesh<dim>& mesh);

/// Reads a mesh written by write_mesh, checking its dim, shapes and that every node index is in
/// range. Throws std::runtime_error naming the file and the offending dataset otherwise.
template <int dim>
Mesh<dim> read_mesh(const H5File& file, const std::string& group);

}  // namespace cellspread::io
