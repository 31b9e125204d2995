#include "io/hdf5.hpp"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>

namespace cellspread::io {

static_assert(std::is_same_v<hid_t, Hid>, "cellspread::io::Hid must be HDF5's hid_t");
static_assert(sizeof(hsize_t) == sizeof(std::uint64_t), "hsize_t must be 64-bit");

namespace {

// ------------------------------------------------------------------------------------------------
// Errors

/// Turns off HDF5's automatic error-stack printing for the calling thread (the Debian build is
/// thread-safe, where this setting is per thread), so failures surface only as our exceptions.
void quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

herr_t innermost_description(unsigned n, const H5E_error2_t* error, void* client) noexcept {
  if (n == 0 && error != nullptr && error->desc != nullptr) {
    try {
      *static_cast<std::string*>(client) = error->desc;
    } catch (...) {
      return -1;
    }
  }
  return 0;
}

/// The most specific message on HDF5's error stack (then clears it); empty if there is none.
/// A failed system call's message (HDF5 writes "... errno = 28, error message = 'No space left
/// on device', buf = ..." over several lines) is cut to the system's own words.
std::string hdf5_reason() {
  std::string reason;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, innermost_description, &reason);
  H5Eclear2(H5E_DEFAULT);
  const std::string marker = "error message = '";
  if (const std::size_t at = reason.find(marker); at != std::string::npos) {
    const std::size_t start = at + marker.size();
    const std::size_t end = reason.find('\'', start);
    const std::size_t colon = reason.find(':');
    const std::string operation = colon == std::string::npos ? std::string("system call failed") : reason.substr(0, colon);
    return operation + ": " + reason.substr(start, end == std::string::npos ? std::string::npos : end - start);
  }
  return reason.substr(0, reason.find_first_of("\r\n"));
}

[[noreturn]] void fail(const std::filesystem::path& file, std::string_view object,
                       std::string_view what) {
  const std::string reason = hdf5_reason();
  std::string message = file.string();
  message += ": ";
  if (!object.empty()) {
    message += object;
    message += ": ";
  }
  message += what;
  if (!reason.empty()) message += " (HDF5: " + reason + ")";
  throw std::runtime_error(message);
}

// ------------------------------------------------------------------------------------------------
// RAII handle for any HDF5 identifier

class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept
      : id_(std::exchange(other.id_, H5I_INVALID_HID)), closer_(other.closer_) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
      closer_ = other.closer_;
    }
    return *this;
  }
  ~Handle() { reset(); }

  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  /// Gives up ownership: the caller closes the identifier.
  hid_t release() noexcept { return std::exchange(id_, H5I_INVALID_HID); }
  void reset() noexcept {
    if (id_ >= 0 && closer_ != nullptr) closer_(id_);
    id_ = H5I_INVALID_HID;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

/// Wraps a freshly returned identifier, throwing (file, object, what) if it is invalid.
Handle checked(hid_t id, Handle::Closer closer, const std::filesystem::path& file,
               std::string_view object, std::string_view what) {
  if (id < 0) fail(file, object, what);
  return Handle(id, closer);
}

void check(herr_t status, const std::filesystem::path& file, std::string_view object,
           std::string_view what) {
  if (status < 0) fail(file, object, what);
}

Handle property_list(hid_t cls, const std::filesystem::path& file) {
  return checked(H5Pcreate(cls), H5Pclose, file, "", "cannot create HDF5 property list");
}

/// Link-creation property list that creates missing intermediate groups.
Handle intermediate_groups_lcpl(const std::filesystem::path& file) {
  Handle lcpl = property_list(H5P_LINK_CREATE, file);
  check(H5Pset_create_intermediate_group(lcpl.get(), 1), file, "",
        "cannot set intermediate-group creation");
  return lcpl;
}

// ------------------------------------------------------------------------------------------------
// Paths

std::string normalize(const std::string& path) {
  if (path.empty()) throw std::runtime_error("empty HDF5 object path");
  std::string out = path.front() == '/' ? path : "/" + path;
  while (out.size() > 1 && out.back() == '/') out.pop_back();
  return out;
}

std::string join(const std::string& group, const std::string& name) {
  const std::string base = normalize(group);
  return base == "/" ? base + name : base + "/" + name;
}

std::vector<std::string> components(const std::string& normalized) {
  std::vector<std::string> parts;
  std::size_t start = 1;
  while (start < normalized.size()) {
    const std::size_t end = normalized.find('/', start);
    const std::size_t stop = end == std::string::npos ? normalized.size() : end;
    if (stop > start) parts.push_back(normalized.substr(start, stop - start));
    start = stop + 1;
  }
  return parts;
}

void check_link_name(const std::filesystem::path& file, const std::string& object,
                     const std::string& name) {
  if (name.empty() || name == "." || name.find('/') != std::string::npos) {
    throw std::runtime_error(file.string() + ": " + object + ": invalid HDF5 name '" + name +
                             "' (must be non-empty, without '/', not '.')");
  }
}

// ------------------------------------------------------------------------------------------------
// Element types

template <class T>
struct TypeInfo;
template <>
struct TypeInfo<double> {
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static hid_t file() { return H5T_IEEE_F64LE; }
  static constexpr const char* name = "double";
};
template <>
struct TypeInfo<std::int32_t> {
  static hid_t memory() { return H5T_NATIVE_INT32; }
  static hid_t file() { return H5T_STD_I32LE; }
  static constexpr const char* name = "int32";
};
template <>
struct TypeInfo<std::int64_t> {
  static hid_t memory() { return H5T_NATIVE_INT64; }
  static hid_t file() { return H5T_STD_I64LE; }
  static constexpr const char* name = "int64";
};

std::string describe_type(hid_t type) {
  const H5T_class_t cls = H5Tget_class(type);
  const std::string bits = std::to_string(8 * H5Tget_size(type));
  switch (cls) {
    case H5T_INTEGER:
      return (H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int") + bits;
    case H5T_FLOAT:
      return "float" + bits;
    case H5T_STRING:
      return "string";
    default:
      return "non-numeric type";
  }
}

/// Throws unless a stored value of type `stored` converts to T without truncation.
template <class T>
void check_readable_as(hid_t stored, const std::filesystem::path& file, std::string_view object) {
  const H5T_class_t cls = H5Tget_class(stored);
  bool ok = false;
  if constexpr (std::is_floating_point_v<T>) {
    ok = cls == H5T_FLOAT || cls == H5T_INTEGER;
  } else {
    if (cls == H5T_INTEGER) {
      const std::size_t size = H5Tget_size(stored);
      const bool is_unsigned = H5Tget_sign(stored) == H5T_SGN_NONE;
      ok = is_unsigned ? size < sizeof(T) : size <= sizeof(T);
    }
  }
  if (!ok) {
    fail(file, object,
         "stored as " + describe_type(stored) + ", cannot read as " + TypeInfo<T>::name);
  }
}

std::uint64_t element_count(const Dims& dims, const std::filesystem::path& file,
                            std::string_view object) {
  std::uint64_t total = 1;
  for (const std::uint64_t d : dims) {
    if (d != 0 && total > std::numeric_limits<std::uint64_t>::max() / d) {
      fail(file, object, "dataset dimensions overflow");
    }
    total *= d;
  }
  return total;
}

std::string dims_text(const Dims& dims) {
  std::string text = "(";
  for (std::size_t i = 0; i < dims.size(); ++i) {
    if (i > 0) text += " x ";
    text += std::to_string(dims[i]);
  }
  return text + ")";
}

/// The shape of a dataspace: empty for scalar and null dataspaces. `points` gets the element count.
Dims space_dims(hid_t space, std::uint64_t& points, const std::filesystem::path& file,
                std::string_view object) {
  const H5S_class_t cls = H5Sget_simple_extent_type(space);
  if (cls == H5S_SCALAR) {
    points = 1;
    return {};
  }
  if (cls == H5S_NULL) {
    points = 0;
    return {};
  }
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0) fail(file, object, "cannot read dataspace");
  std::vector<hsize_t> raw(static_cast<std::size_t>(rank));
  if (H5Sget_simple_extent_dims(space, raw.data(), nullptr) < 0) {
    fail(file, object, "cannot read dataspace dimensions");
  }
  Dims dims(raw.begin(), raw.end());
  points = element_count(dims, file, object);
  return dims;
}

Handle dataspace_for(const Dims& dims, const std::filesystem::path& file, std::string_view object) {
  if (dims.empty()) {
    return checked(H5Screate(H5S_SCALAR), H5Sclose, file, object, "cannot create dataspace");
  }
  if (dims.size() > H5S_MAX_RANK) fail(file, object, "rank exceeds HDF5's maximum of 32");
  const std::vector<hsize_t> raw(dims.begin(), dims.end());
  return checked(H5Screate_simple(static_cast<int>(raw.size()), raw.data(), nullptr), H5Sclose,
                 file, object, "cannot create dataspace " + dims_text(dims));
}

Handle utf8_string_type(std::size_t size, const std::filesystem::path& file,
                        std::string_view object) {
  Handle type = checked(H5Tcopy(H5T_C_S1), H5Tclose, file, object, "cannot create string type");
  check(H5Tset_size(type.get(), size), file, object, "cannot set string size");
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), file, object, "cannot set UTF-8 encoding");
  return type;
}

herr_t collect_attribute_name(hid_t, const char* name, const H5A_info_t*, void* client) noexcept {
  try {
    static_cast<std::vector<std::string>*>(client)->emplace_back(name);
  } catch (...) {
    return -1;
  }
  return 0;
}

}  // namespace

// ================================================================================================
// H5File

H5File::H5File(Hid id, std::filesystem::path path, bool writable, bool swmr_read)
    : id_(id), path_(std::move(path)), writable_(writable), swmr_read_(swmr_read) {}

H5File H5File::create(const std::filesystem::path& path, FileOptions options) {
  quiet();
  const std::filesystem::path folder = path.parent_path();
  if (!folder.empty() && !std::filesystem::is_directory(folder)) {
    throw std::runtime_error(path.string() + ": cannot create HDF5 file: folder " +
                             folder.string() + " does not exist");
  }
  Handle fapl = property_list(H5P_FILE_ACCESS, path);
  if (options.swmr_compatible) {
    check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_LATEST, H5F_LIBVER_LATEST), path, "",
          "cannot select the latest file format");
  }
  const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get());
  if (id < 0) fail(path, "", "cannot create HDF5 file");
  return H5File(id, path, true, false);
}

namespace {

hid_t open_existing(const std::filesystem::path& path, unsigned flags) {
  quiet();
  std::error_code error;
  if (!std::filesystem::exists(path, error)) {
    throw std::runtime_error(path.string() + ": cannot open HDF5 file: no such file");
  }
  if (std::filesystem::is_directory(path, error)) {
    throw std::runtime_error(path.string() + ": cannot open HDF5 file: is a folder");
  }
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 == 0) {
    H5Eclear2(H5E_DEFAULT);
    throw std::runtime_error(path.string() + ": cannot open HDF5 file: not an HDF5 file");
  }
  if (is_hdf5 < 0) fail(path, "", "cannot open HDF5 file");
  const hid_t id = H5Fopen(path.c_str(), flags, H5P_DEFAULT);
  if (id < 0) fail(path, "", "cannot open HDF5 file");
  return id;
}

}  // namespace

H5File H5File::open_read_only(const std::filesystem::path& path, ReadMode mode) {
  const bool swmr = mode == ReadMode::swmr;
  const unsigned flags = H5F_ACC_RDONLY | (swmr ? H5F_ACC_SWMR_READ : 0u);
  return H5File(open_existing(path, flags), path, false, swmr);
}

H5File H5File::open_read_write(const std::filesystem::path& path) {
  return H5File(open_existing(path, H5F_ACC_RDWR), path, true, false);
}

H5File::H5File(H5File&& other) noexcept
    : id_(std::exchange(other.id_, H5I_INVALID_HID)),
      path_(std::move(other.path_)),
      writable_(other.writable_),
      swmr_read_(other.swmr_read_) {}

H5File& H5File::operator=(H5File&& other) noexcept {
  if (this != &other) {
    if (id_ >= 0) H5Fclose(id_);
    id_ = std::exchange(other.id_, H5I_INVALID_HID);
    path_ = std::move(other.path_);
    writable_ = other.writable_;
    swmr_read_ = other.swmr_read_;
  }
  return *this;
}

H5File::~H5File() {
  if (id_ >= 0) {
    quiet();
    H5Fclose(id_);
  }
}

Hid H5File::id() const {
  require_open();
  return id_;
}

void H5File::require_open() const {
  quiet();
  if (id_ < 0) throw std::runtime_error(path_.string() + ": HDF5 file is not open");
}

void H5File::require_writable(const std::string& object) const {
  require_open();
  if (!writable_) {
    throw std::runtime_error(path_.string() + ": " + object +
                             ": cannot write, file is open read-only");
  }
}

void H5File::flush() {
  require_open();
  check(H5Fflush(id_, H5F_SCOPE_GLOBAL), path_, "", "cannot flush HDF5 file");
}

void H5File::close() {
  if (id_ < 0) return;
  quiet();
  const herr_t status = H5Fclose(std::exchange(id_, H5I_INVALID_HID));
  check(status, path_, "", "cannot close HDF5 file");
}

void H5File::start_swmr_write() {
  require_writable("/");
  check(H5Fstart_swmr_write(id_), path_, "",
        "cannot start SWMR write (was the file created with swmr_compatible = true?)");
}

// --- structure ----------------------------------------------------------------------------------

bool H5File::exists(const std::string& path) const {
  require_open();
  const std::string normalized = normalize(path);
  std::string prefix;
  for (const std::string& part : components(normalized)) {
    prefix += "/" + part;
    if (H5Lexists(id_, prefix.c_str(), H5P_DEFAULT) <= 0 ||
        H5Oexists_by_name(id_, prefix.c_str(), H5P_DEFAULT) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      return false;
    }
  }
  return true;
}

ObjectKind H5File::kind(const std::string& path) const {
  if (!exists(path)) return ObjectKind::missing;
  const std::string normalized = normalize(path);
  const Handle object = checked(H5Oopen(id_, normalized.c_str(), H5P_DEFAULT), H5Oclose, path_,
                                normalized, "cannot open object");
  switch (H5Iget_type(object.get())) {
    case H5I_GROUP:
      return ObjectKind::group;
    case H5I_DATASET:
      return ObjectKind::dataset;
    default:
      return ObjectKind::other;
  }
}

void H5File::create_group(const std::string& path) {
  const std::string normalized = normalize(path);
  require_writable(normalized);
  const ObjectKind existing = kind(normalized);
  if (existing == ObjectKind::group) return;
  if (existing != ObjectKind::missing) {
    throw std::runtime_error(path_.string() + ": " + normalized +
                             ": cannot create group, another object has this name");
  }
  const Handle lcpl = intermediate_groups_lcpl(path_);
  checked(H5Gcreate2(id_, normalized.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
          path_, normalized, "cannot create group");
}

void H5File::remove(const std::string& path) {
  const std::string normalized = normalize(path);
  require_writable(normalized);
  if (!exists(normalized)) return;
  check(H5Ldelete(id_, normalized.c_str(), H5P_DEFAULT), path_, normalized, "cannot remove object");
}

std::vector<std::string> H5File::children(const std::string& path) const {
  const std::string normalized = normalize(path);
  if (kind(normalized) != ObjectKind::group) {
    throw std::runtime_error(path_.string() + ": " + normalized + ": no such group");
  }
  const Handle group = checked(H5Gopen2(id_, normalized.c_str(), H5P_DEFAULT), H5Gclose, path_,
                               normalized, "cannot open group");
  H5G_info_t info{};
  check(H5Gget_info(group.get(), &info), path_, normalized, "cannot read group info");
  std::vector<std::string> names;
  names.reserve(info.nlinks);
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t length = H5Lget_name_by_idx(group.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i,
                                              nullptr, 0, H5P_DEFAULT);
    if (length < 0) fail(path_, normalized, "cannot read link name");
    std::string name(static_cast<std::size_t>(length) + 1, '\0');
    if (H5Lget_name_by_idx(group.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(),
                           name.size(), H5P_DEFAULT) < 0) {
      fail(path_, normalized, "cannot read link name");
    }
    name.resize(static_cast<std::size_t>(length));
    names.push_back(std::move(name));
  }
  std::sort(names.begin(), names.end());
  return names;
}

// --- datasets -----------------------------------------------------------------------------------

template <class T>
void H5File::write_dataset_impl(const std::string& path, std::span<const T> data,
                                const Dims& dims) {
  const std::string normalized = normalize(path);
  require_writable(normalized);
  if (normalized == "/") throw std::runtime_error(path_.string() + ": /: not a dataset name");
  const std::uint64_t count = element_count(dims, path_, normalized);
  if (count != data.size()) {
    throw std::runtime_error(path_.string() + ": " + normalized + ": " +
                             std::to_string(data.size()) + " values do not fill dimensions " +
                             dims_text(dims));
  }
  switch (kind(normalized)) {
    case ObjectKind::missing:
      break;
    case ObjectKind::dataset:
      check(H5Ldelete(id_, normalized.c_str(), H5P_DEFAULT), path_, normalized,
            "cannot replace existing dataset");
      break;
    default:
      throw std::runtime_error(path_.string() + ": " + normalized +
                               ": cannot write dataset, a group has this name");
  }
  const Handle space = dataspace_for(dims, path_, normalized);
  const Handle lcpl = intermediate_groups_lcpl(path_);
  const Handle dataset = checked(H5Dcreate2(id_, normalized.c_str(), TypeInfo<T>::file(),
                                            space.get(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT),
                                 H5Dclose, path_, normalized, "cannot create dataset");
  if (count > 0) {
    check(H5Dwrite(dataset.get(), TypeInfo<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT,
                   data.data()),
          path_, normalized, "cannot write dataset");
  }
}

void H5File::write_dataset(const std::string& path, std::span<const double> data,
                           const Dims& dims) {
  write_dataset_impl<double>(path, data, dims);
}
void H5File::write_dataset(const std::string& path, std::span<const std::int32_t> data,
                           const Dims& dims) {
  write_dataset_impl<std::int32_t>(path, data, dims);
}
void H5File::write_dataset(const std::string& path, std::span<const std::int64_t> data,
                           const Dims& dims) {
  write_dataset_impl<std::int64_t>(path, data, dims);
}

namespace {

Handle open_dataset(hid_t file_id, const std::filesystem::path& file,
                    const std::string& normalized) {
  const hid_t id = H5Dopen2(file_id, normalized.c_str(), H5P_DEFAULT);
  if (id < 0) fail(file, normalized, "cannot open dataset (missing, or not a dataset)");
  return Handle(id, H5Dclose);
}

}  // namespace

template <class T>
DatasetData<T> H5File::read_dataset(const std::string& path) const {
  require_open();
  const std::string normalized = normalize(path);
  const Handle dataset = open_dataset(id_, path_, normalized);
  if (swmr_read_) check(H5Drefresh(dataset.get()), path_, normalized, "cannot refresh dataset");
  const Handle type = checked(H5Dget_type(dataset.get()), H5Tclose, path_, normalized,
                              "cannot read dataset type");
  check_readable_as<T>(type.get(), path_, normalized);
  const Handle space = checked(H5Dget_space(dataset.get()), H5Sclose, path_, normalized,
                               "cannot read dataspace");
  DatasetData<T> result;
  std::uint64_t points = 0;
  result.dims = space_dims(space.get(), points, path_, normalized);
  result.data.resize(points);
  if (points > 0) {
    check(H5Dread(dataset.get(), TypeInfo<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT,
                  result.data.data()),
          path_, normalized, "cannot read dataset");
  }
  return result;
}

template DatasetData<double> H5File::read_dataset<double>(const std::string&) const;
template DatasetData<std::int32_t> H5File::read_dataset<std::int32_t>(const std::string&) const;
template DatasetData<std::int64_t> H5File::read_dataset<std::int64_t>(const std::string&) const;

Dims H5File::dataset_dims(const std::string& path) const {
  require_open();
  const std::string normalized = normalize(path);
  const Handle dataset = open_dataset(id_, path_, normalized);
  if (swmr_read_) check(H5Drefresh(dataset.get()), path_, normalized, "cannot refresh dataset");
  const Handle space = checked(H5Dget_space(dataset.get()), H5Sclose, path_, normalized,
                               "cannot read dataspace");
  std::uint64_t points = 0;
  return space_dims(space.get(), points, path_, normalized);
}

// --- attributes ---------------------------------------------------------------------------------

namespace {

Handle open_object(hid_t file_id, const std::filesystem::path& file,
                   const std::string& normalized) {
  const hid_t id = H5Oopen(file_id, normalized.c_str(), H5P_DEFAULT);
  if (id < 0) fail(file, normalized, "no such object");
  return Handle(id, H5Oclose);
}

std::string attribute_label(const std::string& object, const std::string& name) {
  return object + " @" + name;
}

/// Replaces attribute `name` on `object` by one of the given type and space, then writes `buffer`.
void put_attribute(hid_t file_id, const std::filesystem::path& file, const std::string& object,
                   const std::string& name, hid_t file_type, hid_t memory_type, hid_t space,
                   const void* buffer) {
  const std::string label = attribute_label(object, name);
  if (name.empty()) fail(file, label, "empty attribute name");
  const Handle target = open_object(file_id, file, object);
  const htri_t present = H5Aexists(target.get(), name.c_str());
  if (present < 0) fail(file, label, "cannot query attribute");
  if (present > 0) {
    check(H5Adelete(target.get(), name.c_str()), file, label, "cannot replace attribute");
  }
  const Handle attribute =
      checked(H5Acreate2(target.get(), name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, file, label, "cannot create attribute");
  if (buffer != nullptr) {
    check(H5Awrite(attribute.get(), memory_type, buffer), file, label, "cannot write attribute");
  }
}

}  // namespace

void H5File::write_attribute(const std::string& object, const std::string& name, double value) {
  const std::string normalized = normalize(object);
  require_writable(attribute_label(normalized, name));
  const Handle space = dataspace_for({}, path_, normalized);
  put_attribute(id_, path_, normalized, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, space.get(),
                &value);
}

void H5File::write_attribute(const std::string& object, const std::string& name,
                             std::int64_t value) {
  const std::string normalized = normalize(object);
  require_writable(attribute_label(normalized, name));
  const Handle space = dataspace_for({}, path_, normalized);
  put_attribute(id_, path_, normalized, name, H5T_STD_I64LE, H5T_NATIVE_INT64, space.get(),
                &value);
}

void H5File::write_attribute(const std::string& object, const std::string& name, bool value) {
  const std::string normalized = normalize(object);
  require_writable(attribute_label(normalized, name));
  const Handle space = dataspace_for({}, path_, normalized);
  const std::int8_t stored = value ? 1 : 0;
  put_attribute(id_, path_, normalized, name, H5T_STD_I8LE, H5T_NATIVE_INT8, space.get(),
                &stored);
}

void H5File::write_attribute(const std::string& object, const std::string& name,
                             std::string_view value, StringStorage storage) {
  const std::string normalized = normalize(object);
  const std::string label = attribute_label(normalized, name);
  require_writable(label);
  if (value.find('\0') != std::string_view::npos) {
    throw std::runtime_error(path_.string() + ": " + label +
                             ": string attributes cannot contain NUL characters");
  }
  const Handle space = dataspace_for({}, path_, normalized);
  const std::string text(value);
  if (storage == StringStorage::variable_length) {
    const Handle type = utf8_string_type(H5T_VARIABLE, path_, label);
    const char* pointer = text.c_str();
    put_attribute(id_, path_, normalized, name, type.get(), type.get(), space.get(), &pointer);
  } else {
    const Handle type = utf8_string_type(std::max<std::size_t>(text.size(), 1), path_, label);
    check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), path_, label, "cannot set string padding");
    const std::string padded = text.empty() ? std::string(1, '\0') : text;
    put_attribute(id_, path_, normalized, name, type.get(), type.get(), space.get(),
                  padded.data());
  }
}

void H5File::write_attribute(const std::string& object, const std::string& name,
                             std::span<const double> values) {
  const std::string normalized = normalize(object);
  require_writable(attribute_label(normalized, name));
  const Handle space =
      values.empty() ? checked(H5Screate(H5S_NULL), H5Sclose, path_, normalized,
                               "cannot create dataspace")
                     : dataspace_for({values.size()}, path_, normalized);
  put_attribute(id_, path_, normalized, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, space.get(),
                values.empty() ? nullptr : values.data());
}

namespace {

/// Reads a numeric attribute into a vector of T (flattened), checking the stored type.
template <class T>
std::vector<T> read_numeric_attribute(hid_t attribute, const std::filesystem::path& file,
                                      const std::string& label) {
  const Handle type =
      checked(H5Aget_type(attribute), H5Tclose, file, label, "cannot read attribute type");
  check_readable_as<T>(type.get(), file, label);
  const Handle space =
      checked(H5Aget_space(attribute), H5Sclose, file, label, "cannot read attribute space");
  std::uint64_t points = 0;
  space_dims(space.get(), points, file, label);
  std::vector<T> values(points);
  if (points > 0) {
    check(H5Aread(attribute, TypeInfo<T>::memory(), values.data()), file, label,
          "cannot read attribute");
  }
  return values;
}

template <class T>
T single(const std::vector<T>& values, const std::filesystem::path& file,
         const std::string& label) {
  if (values.size() != 1) {
    throw std::runtime_error(file.string() + ": " + label + ": expected one value, found " +
                             std::to_string(values.size()));
  }
  return values.front();
}

std::string read_string_attribute(hid_t attribute, const std::filesystem::path& file,
                                  const std::string& label) {
  const Handle type =
      checked(H5Aget_type(attribute), H5Tclose, file, label, "cannot read attribute type");
  if (H5Tget_class(type.get()) != H5T_STRING) {
    fail(file, label, "stored as " + describe_type(type.get()) + ", cannot read as string");
  }
  const Handle space =
      checked(H5Aget_space(attribute), H5Sclose, file, label, "cannot read attribute space");
  std::uint64_t points = 0;
  space_dims(space.get(), points, file, label);
  if (points != 1) {
    throw std::runtime_error(file.string() + ": " + label + ": expected one string, found " +
                             std::to_string(points));
  }
  const htri_t variable = H5Tis_variable_str(type.get());
  if (variable < 0) fail(file, label, "cannot inspect string type");
  const H5T_cset_t cset = H5Tget_cset(type.get());
  if (variable > 0) {
    const Handle memory = utf8_string_type(H5T_VARIABLE, file, label);
    check(H5Tset_cset(memory.get(), cset), file, label, "cannot set string encoding");
    char* pointer = nullptr;
    check(H5Aread(attribute, memory.get(), &pointer), file, label, "cannot read attribute");
    struct Reclaim {
      hid_t type;
      hid_t space;
      char** pointer;
      ~Reclaim() { H5Dvlen_reclaim(type, space, H5P_DEFAULT, pointer); }
    } reclaim{memory.get(), space.get(), &pointer};
    return pointer == nullptr ? std::string() : std::string(pointer);
  }
  const std::size_t size = H5Tget_size(type.get());
  if (size == 0) fail(file, label, "cannot read string size");
  const Handle memory = utf8_string_type(size, file, label);
  check(H5Tset_cset(memory.get(), cset), file, label, "cannot set string encoding");
  const H5T_str_t pad = H5Tget_strpad(type.get());
  check(H5Tset_strpad(memory.get(), pad == H5T_STR_ERROR ? H5T_STR_NULLPAD : pad), file, label,
        "cannot set string padding");
  std::string buffer(size, '\0');
  check(H5Aread(attribute, memory.get(), buffer.data()), file, label, "cannot read attribute");
  if (pad == H5T_STR_SPACEPAD) {
    const std::size_t end = buffer.find_last_not_of(' ');
    buffer.resize(end == std::string::npos ? 0 : end + 1);
  } else {
    const std::size_t end = buffer.find('\0');
    if (end != std::string::npos) buffer.resize(end);
  }
  return buffer;
}

}  // namespace

template <class T>
T H5File::read_attribute(const std::string& object, const std::string& name) const {
  require_open();
  const std::string normalized = normalize(object);
  const std::string label = attribute_label(normalized, name);
  const Handle target = open_object(id_, path_, normalized);
  const htri_t present = H5Aexists(target.get(), name.c_str());
  if (present < 0) fail(path_, label, "cannot query attribute");
  if (present == 0) throw std::runtime_error(path_.string() + ": " + label + ": no such attribute");
  const Handle attribute = checked(H5Aopen(target.get(), name.c_str(), H5P_DEFAULT), H5Aclose,
                                   path_, label, "cannot open attribute");
  if constexpr (std::is_same_v<T, double> || std::is_same_v<T, std::int64_t>) {
    return single(read_numeric_attribute<T>(attribute.get(), path_, label), path_, label);
  } else if constexpr (std::is_same_v<T, bool>) {
    const std::int64_t value =
        single(read_numeric_attribute<std::int64_t>(attribute.get(), path_, label), path_, label);
    if (value != 0 && value != 1) {
      throw std::runtime_error(path_.string() + ": " + label + ": value " +
                               std::to_string(value) + " is not a bool (0 or 1)");
    }
    return value == 1;
  } else if constexpr (std::is_same_v<T, std::string>) {
    return read_string_attribute(attribute.get(), path_, label);
  } else {
    static_assert(std::is_same_v<T, std::vector<double>>, "unsupported attribute type");
    return read_numeric_attribute<double>(attribute.get(), path_, label);
  }
}

template double H5File::read_attribute<double>(const std::string&, const std::string&) const;
template std::int64_t H5File::read_attribute<std::int64_t>(const std::string&,
                                                           const std::string&) const;
template bool H5File::read_attribute<bool>(const std::string&, const std::string&) const;
template std::string H5File::read_attribute<std::string>(const std::string&,
                                                         const std::string&) const;
template std::vector<double> H5File::read_attribute<std::vector<double>>(const std::string&,
                                                                         const std::string&) const;

bool H5File::has_attribute(const std::string& object, const std::string& name) const {
  require_open();
  const std::string normalized = normalize(object);
  const Handle target = open_object(id_, path_, normalized);
  const htri_t present = H5Aexists(target.get(), name.c_str());
  if (present < 0) fail(path_, attribute_label(normalized, name), "cannot query attribute");
  return present > 0;
}

std::vector<std::string> H5File::attribute_names(const std::string& object) const {
  require_open();
  const std::string normalized = normalize(object);
  const Handle target = open_object(id_, path_, normalized);
  std::vector<std::string> names;
  hsize_t index = 0;
  check(H5Aiterate2(target.get(), H5_INDEX_NAME, H5_ITER_INC, &index, collect_attribute_name,
                    &names),
        path_, normalized, "cannot list attributes");
  std::sort(names.begin(), names.end());
  return names;
}

// ================================================================================================
// BasicSeriesAppender

template <class T>
BasicSeriesAppender<T>::BasicSeriesAppender(H5File& file, const std::string& path,
                                            std::uint64_t row_width, std::uint64_t chunk_rows)
    : file_path_(file.path()), path_(normalize(path)), row_width_(row_width) {
  quiet();
  if (!file.writable()) {
    throw std::runtime_error(file_path_.string() + ": " + path_ +
                             ": cannot append, file is open read-only");
  }
  const hid_t file_id = file.id();
  const int rank = row_width_ == 0 ? 1 : 2;
  if (file.exists(path_)) {
    Handle dataset = open_dataset(file_id, file_path_, path_);
    const Handle type = checked(H5Dget_type(dataset.get()), H5Tclose, file_path_, path_,
                                "cannot read dataset type");
    check_readable_as<T>(type.get(), file_path_, path_);
    const Handle dcpl = checked(H5Dget_create_plist(dataset.get()), H5Pclose, file_path_, path_,
                                "cannot read dataset creation properties");
    const Handle space = checked(H5Dget_space(dataset.get()), H5Sclose, file_path_, path_,
                                 "cannot read dataspace");
    std::array<hsize_t, 2> dims{};
    std::array<hsize_t, 2> max_dims{};
    const bool shape_ok =
        H5Pget_layout(dcpl.get()) == H5D_CHUNKED &&
        H5Sget_simple_extent_ndims(space.get()) == rank &&
        H5Sget_simple_extent_dims(space.get(), dims.data(), max_dims.data()) == rank &&
        max_dims[0] == H5S_UNLIMITED && (rank == 1 || dims[1] == row_width_);
    if (!shape_ok) {
      throw std::runtime_error(
          file_path_.string() + ": " + path_ + ": existing dataset is not an extendible series " +
          (rank == 1 ? std::string("(N)") : "(N x " + std::to_string(row_width_) + ")"));
    }
    rows_ = dims[0];
    dataset_ = dataset.release();
  } else {
    if (chunk_rows == 0) {
      throw std::runtime_error(file_path_.string() + ": " + path_ + ": chunk_rows must be >= 1");
    }
    const std::array<hsize_t, 2> dims{0, row_width_};
    const std::array<hsize_t, 2> max_dims{H5S_UNLIMITED, row_width_};
    const std::array<hsize_t, 2> chunk{chunk_rows, row_width_};
    const Handle space = checked(H5Screate_simple(rank, dims.data(), max_dims.data()), H5Sclose,
                                 file_path_, path_, "cannot create dataspace");
    const Handle dcpl = property_list(H5P_DATASET_CREATE, file_path_);
    check(H5Pset_chunk(dcpl.get(), rank, chunk.data()), file_path_, path_, "cannot set chunking");
    const Handle lcpl = intermediate_groups_lcpl(file_path_);
    const hid_t id = H5Dcreate2(file_id, path_.c_str(), TypeInfo<T>::file(), space.get(),
                                lcpl.get(), dcpl.get(), H5P_DEFAULT);
    if (id < 0) fail(file_path_, path_, "cannot create series dataset");
    dataset_ = id;
  }
}

template <class T>
BasicSeriesAppender<T>::BasicSeriesAppender(BasicSeriesAppender&& other) noexcept
    : dataset_(std::exchange(other.dataset_, H5I_INVALID_HID)),
      file_path_(std::move(other.file_path_)),
      path_(std::move(other.path_)),
      row_width_(other.row_width_),
      rows_(other.rows_) {}

template <class T>
BasicSeriesAppender<T>& BasicSeriesAppender<T>::operator=(BasicSeriesAppender&& other) noexcept {
  if (this != &other) {
    close_noexcept();
    dataset_ = std::exchange(other.dataset_, H5I_INVALID_HID);
    file_path_ = std::move(other.file_path_);
    path_ = std::move(other.path_);
    row_width_ = other.row_width_;
    rows_ = other.rows_;
  }
  return *this;
}

template <class T>
BasicSeriesAppender<T>::~BasicSeriesAppender() {
  close_noexcept();
}

template <class T>
void BasicSeriesAppender<T>::close_noexcept() noexcept {
  if (dataset_ >= 0) {
    quiet();
    H5Dclose(dataset_);
  }
  dataset_ = H5I_INVALID_HID;
}

template <class T>
void BasicSeriesAppender<T>::write_rows(const T* data, std::uint64_t count) {
  quiet();
  if (dataset_ < 0) {
    throw std::runtime_error(file_path_.string() + ": " + path_ + ": series is closed");
  }
  if (count == 0) return;
  const int rank = row_width_ == 0 ? 1 : 2;
  const std::array<hsize_t, 2> new_dims{rows_ + count, row_width_};
  check(H5Dset_extent(dataset_, new_dims.data()), file_path_, path_, "cannot extend series");
  const Handle file_space = checked(H5Dget_space(dataset_), H5Sclose, file_path_, path_,
                                    "cannot read dataspace");
  const std::array<hsize_t, 2> start{rows_, 0};
  const std::array<hsize_t, 2> block{count, row_width_};
  check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, block.data(),
                            nullptr),
        file_path_, path_, "cannot select rows");
  const Handle memory_space = checked(H5Screate_simple(rank, block.data(), nullptr), H5Sclose,
                                      file_path_, path_, "cannot create dataspace");
  if (H5Dwrite(dataset_, TypeInfo<T>::memory(), memory_space.get(), file_space.get(), H5P_DEFAULT,
               data) < 0) {
    const std::string reason = hdf5_reason();
    const std::array<hsize_t, 2> old_dims{rows_, row_width_};
    H5Dset_extent(dataset_, old_dims.data());
    H5Eclear2(H5E_DEFAULT);
    throw std::runtime_error(file_path_.string() + ": " + path_ + ": cannot append (HDF5: " +
                             reason + ")");
  }
  rows_ += count;
}

template <class T>
void BasicSeriesAppender<T>::append(T value) {
  if (row_width_ != 0) {
    throw std::runtime_error(file_path_.string() + ": " + path_ + ": series has rows of " +
                             std::to_string(row_width_) + " values, cannot append one value");
  }
  write_rows(&value, 1);
}

template <class T>
void BasicSeriesAppender<T>::append(std::span<const T> row) {
  if (row_width_ == 0) {
    write_rows(row.data(), row.size());
    return;
  }
  if (row.size() != row_width_) {
    throw std::runtime_error(file_path_.string() + ": " + path_ + ": row of " +
                             std::to_string(row.size()) + " values, series has rows of " +
                             std::to_string(row_width_));
  }
  write_rows(row.data(), 1);
}

template <class T>
void BasicSeriesAppender<T>::truncate(std::uint64_t rows) {
  quiet();
  if (dataset_ < 0) {
    throw std::runtime_error(file_path_.string() + ": " + path_ + ": series is closed");
  }
  if (rows > rows_) {
    throw std::runtime_error(file_path_.string() + ": " + path_ + ": cannot truncate " +
                             std::to_string(rows_) + " rows to " + std::to_string(rows));
  }
  const std::array<hsize_t, 2> dims{rows, row_width_};
  check(H5Dset_extent(dataset_, dims.data()), file_path_, path_, "cannot truncate series");
  rows_ = rows;
}

template <class T>
void BasicSeriesAppender<T>::flush() {
  quiet();
  if (dataset_ < 0) {
    throw std::runtime_error(file_path_.string() + ": " + path_ + ": series is closed");
  }
  check(H5Dflush(dataset_), file_path_, path_, "cannot flush series");
  check(H5Fflush(dataset_, H5F_SCOPE_GLOBAL), file_path_, path_, "cannot flush file");
}

template class BasicSeriesAppender<double>;
template class BasicSeriesAppender<std::int32_t>;
template class BasicSeriesAppender<std::int64_t>;

// ================================================================================================
// Meshes

namespace {

constexpr const char* cell_type_name(int dim) { return dim == 2 ? "Quadrilateral" : "Hexahedron"; }

template <std::size_t n>
std::vector<std::int64_t> flatten(const std::vector<std::array<int, n>>& rows) {
  std::vector<std::int64_t> flat;
  flat.reserve(rows.size() * n);
  for (const auto& row : rows) flat.insert(flat.end(), row.begin(), row.end());
  return flat;
}

/// Reads an int64 table of shape (rows x n) and checks every index is in [0, node_count).
template <std::size_t n>
std::vector<std::array<int, n>> read_index_rows(const H5File& file, const std::string& path,
                                                std::size_t node_count) {
  const auto table = file.read_dataset<std::int64_t>(path);
  if (table.dims.size() != 2 || table.dims[1] != n) {
    throw std::runtime_error(file.path().string() + ": " + path + ": expected shape (E x " +
                             std::to_string(n) + "), found " + dims_text(table.dims));
  }
  std::vector<std::array<int, n>> rows(table.dims[0]);
  for (std::size_t i = 0; i < table.data.size(); ++i) {
    const std::int64_t index = table.data[i];
    if (index < 0 || static_cast<std::uint64_t>(index) >= node_count) {
      throw std::runtime_error(file.path().string() + ": " + path + ": node index " +
                               std::to_string(index) + " out of range [0, " +
                               std::to_string(node_count) + ")");
    }
    rows[i / n][i % n] = static_cast<int>(index);
  }
  return rows;
}

void expect_count(const H5File& file, const std::string& group, const char* name,
                  std::size_t actual) {
  if (!file.has_attribute(group, name)) return;
  const std::int64_t stored = file.read_attribute<std::int64_t>(group, name);
  if (stored < 0 || static_cast<std::uint64_t>(stored) != actual) {
    throw std::runtime_error(file.path().string() + ": " + group + " @" + name + " = " +
                             std::to_string(stored) + " but the datasets hold " +
                             std::to_string(actual));
  }
}

}  // namespace

template <int dim>
void write_mesh(H5File& file, const std::string& group, const Mesh<dim>& mesh) {
  using M = Mesh<dim>;
  const std::string base = normalize(group);
  for (const auto& [name, faces] : mesh.face_sets) check_link_name(file.path(), base, name);
  for (const auto& [name, nodes] : mesh.node_sets) check_link_name(file.path(), base, name);
  file.create_group(base);
  // Rewriting a mesh in place: drop old sets so none survive from the previous mesh.
  for (const char* sets : {"face_sets", "node_sets"}) {
    const std::string path = join(base, sets);
    if (file.exists(path)) {
      check(H5Ldelete(file.id(), path.c_str(), H5P_DEFAULT), file.path(), path,
            "cannot replace old sets");
    }
  }

  std::vector<double> coordinates;
  coordinates.reserve(mesh.nodes.size() * dim);
  for (const auto& node : mesh.nodes) {
    for (int d = 0; d < dim; ++d) coordinates.push_back(node[d]);
  }
  const std::string coordinates_path = join(base, "coordinates");
  file.write_dataset(coordinates_path, coordinates,
                     {mesh.nodes.size(), static_cast<std::uint64_t>(dim)});
  file.write_attribute(coordinates_path, "units", "m");

  const std::string topology_path = join(base, "topology");
  file.write_dataset(topology_path, flatten(mesh.elements),
                     {mesh.elements.size(), static_cast<std::uint64_t>(M::nodes_per_element)});
  file.write_attribute(topology_path, "cell_type", cell_type_name(dim));

  const std::string face_sets = join(base, "face_sets");
  file.create_group(face_sets);
  for (const auto& [name, faces] : mesh.face_sets) {
    file.write_dataset(join(face_sets, name), flatten(faces),
                       {faces.size(), static_cast<std::uint64_t>(M::nodes_per_face)});
  }
  const std::string node_sets = join(base, "node_sets");
  file.create_group(node_sets);
  for (const auto& [name, nodes] : mesh.node_sets) {
    const std::vector<std::int64_t> indices(nodes.begin(), nodes.end());
    file.write_dataset(join(node_sets, name), indices, {indices.size()});
  }

  file.write_attribute(base, "dim", std::int64_t{dim});
  file.write_attribute(base, "node_count", static_cast<std::int64_t>(mesh.nodes.size()));
  file.write_attribute(base, "element_count", static_cast<std::int64_t>(mesh.elements.size()));
}

template <int dim>
Mesh<dim> read_mesh(const H5File& file, const std::string& group) {
  using M = Mesh<dim>;
  const std::string base = normalize(group);
  if (file.kind(base) != ObjectKind::group) {
    throw std::runtime_error(file.path().string() + ": " + base + ": no such mesh group");
  }
  if (file.has_attribute(base, "dim")) {
    const std::int64_t stored = file.read_attribute<std::int64_t>(base, "dim");
    if (stored != dim) {
      throw std::runtime_error(file.path().string() + ": " + base + ": mesh has dim " +
                               std::to_string(stored) + ", expected " + std::to_string(dim));
    }
  }
  M mesh;
  const std::string coordinates_path = join(base, "coordinates");
  const auto coordinates = file.read_dataset<double>(coordinates_path);
  if (coordinates.dims.size() != 2 || coordinates.dims[1] != static_cast<std::uint64_t>(dim)) {
    throw std::runtime_error(file.path().string() + ": " + coordinates_path +
                             ": expected shape (N x " + std::to_string(dim) + "), found " +
                             dims_text(coordinates.dims));
  }
  if (coordinates.dims[0] > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
    throw std::runtime_error(file.path().string() + ": " + coordinates_path +
                             ": too many nodes for int indices");
  }
  mesh.nodes.resize(coordinates.dims[0]);
  for (std::size_t i = 0; i < mesh.nodes.size(); ++i) {
    for (int d = 0; d < dim; ++d) mesh.nodes[i][d] = coordinates.data[i * dim + d];
  }
  const std::size_t node_count = mesh.nodes.size();
  mesh.elements =
      read_index_rows<M::nodes_per_element>(file, join(base, "topology"), node_count);

  const std::string face_sets = join(base, "face_sets");
  if (file.exists(face_sets)) {
    for (const std::string& name : file.children(face_sets)) {
      mesh.face_sets[name] =
          read_index_rows<M::nodes_per_face>(file, join(face_sets, name), node_count);
    }
  }
  const std::string node_sets = join(base, "node_sets");
  if (file.exists(node_sets)) {
    for (const std::string& name : file.children(node_sets)) {
      const std::string path = join(node_sets, name);
      const auto set = file.read_dataset<std::int64_t>(path);
      if (set.dims.size() != 1) {
        throw std::runtime_error(file.path().string() + ": " + path +
                                 ": expected a 1-D node set, found " + dims_text(set.dims));
      }
      std::vector<int>& nodes = mesh.node_sets[name];
      nodes.reserve(set.data.size());
      for (const std::int64_t index : set.data) {
        if (index < 0 || static_cast<std::uint64_t>(index) >= node_count) {
          throw std::runtime_error(file.path().string() + ": " + path + ": node index " +
                                   std::to_string(index) + " out of range [0, " +
                                   std::to_string(node_count) + ")");
        }
        nodes.push_back(static_cast<int>(index));
      }
    }
  }
  expect_count(file, base, "node_count", mesh.nodes.size());
  expect_count(file, base, "element_count", mesh.elements.size());
  return mesh;
}

template void write_mesh<2>(H5File&, const std::string&, const Mesh<2>&);
template void write_mesh<3>(H5File&, const std::string&, const Mesh<3>&);
template Mesh<2> read_mesh<2>(const H5File&, const std::string&);
template Mesh<3> read_mesh<3>(const H5File&, const std::string&);

}  // namespace cellspread::io
