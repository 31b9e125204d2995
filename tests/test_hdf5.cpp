// HDF5 RAII layer, series appender, mesh round-trip, XDMF index and atomic file helpers.
#include "io/atomic_file.hpp"
#include "io/hdf5.hpp"
#include "io/xdmf.hpp"
#include "mesh/mesh.hpp"

#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using namespace cellspread;
using namespace cellspread::io;

/// A fresh folder under the system temp folder, removed with everything in it at scope exit.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const std::string name = std::string("cellspread_") + info->test_suite_name() + "_" +
                             info->name() + "_" + std::to_string(::getpid());
    path_ = fs::temp_directory_path() / name;
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

template <class F>
std::string error_message(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& error) {
    return error.what();
  }
  return "<no exception>";
}

// ---------------------------------------------------------------------------------------------
// Datasets

template <class T>
void round_trip_all_ranks(H5File& file, const std::string& prefix) {
  const std::vector<Dims> shapes = {{}, {5}, {3, 4}, {2, 3, 4}, {2, 1, 3, 2}, {1, 2, 1, 2, 3}};
  for (std::size_t s = 0; s < shapes.size(); ++s) {
    std::uint64_t count = 1;
    for (const auto d : shapes[s]) count *= d;
    std::vector<T> data(count);
    for (std::size_t i = 0; i < data.size(); ++i) {
      data[i] = static_cast<T>(static_cast<double>(i) * 3 - 7) * static_cast<T>(1 + (s % 2));
    }
    const std::string path = prefix + "/rank" + std::to_string(shapes[s].size());
    file.write_dataset(path, std::span<const T>(data), shapes[s]);
    const auto back = file.read_dataset<T>(path);
    EXPECT_EQ(back.dims, shapes[s]) << path;
    EXPECT_EQ(back.data, data) << path;
    EXPECT_EQ(file.dataset_dims(path), shapes[s]) << path;
  }
}

TEST(Hdf5Dataset, RoundTripsEveryTypeAndRank) {
  const TempDir dir;
  const fs::path path = dir / "datasets.h5";
  {
    auto file = H5File::create(path);
    round_trip_all_ranks<double>(file, "/double");
    round_trip_all_ranks<std::int32_t>(file, "/int32");
    round_trip_all_ranks<std::int64_t>(file, "int64");  // leading '/' optional
    const std::vector<double> extremes = {1e-300, -0.0, 6.02214076e23, 1.0 / 3.0};
    file.write_dataset("/double/extremes", extremes, {4});
    const std::vector<std::int64_t> big = {INT64_MIN, -1, 0, INT64_MAX};
    file.write_dataset("/int64/big", big, {2, 2});
    file.close();
  }
  // Values survive closing and reopening read-only.
  const auto file = H5File::open_read_only(path);
  EXPECT_EQ(file.read_dataset<double>("/double/extremes").data,
            (std::vector<double>{1e-300, -0.0, 6.02214076e23, 1.0 / 3.0}));
  EXPECT_EQ(file.read_dataset<std::int64_t>("/int64/big").data,
            (std::vector<std::int64_t>{INT64_MIN, -1, 0, INT64_MAX}));
  EXPECT_EQ(file.read_dataset<std::int32_t>("/int32/rank3").dims, (Dims{2, 3, 4}));
  // Widening and int -> double conversions are allowed.
  const auto widened = file.read_dataset<std::int64_t>("/int32/rank1");
  const auto converted = file.read_dataset<double>("/int32/rank1");
  const auto original = file.read_dataset<std::int32_t>("/int32/rank1");
  for (std::size_t i = 0; i < original.data.size(); ++i) {
    EXPECT_EQ(widened.data[i], original.data[i]);
    EXPECT_EQ(converted.data[i], original.data[i]);
  }
}

TEST(Hdf5Dataset, ZeroSizedDatasetsRoundTrip) {
  const TempDir dir;
  auto file = H5File::create(dir / "empty.h5");
  file.write_dataset("/a/empty", std::vector<double>{}, {0, 3});
  file.write_dataset("/a/empty1", std::vector<std::int64_t>{}, {0});
  const auto back = file.read_dataset<double>("/a/empty");
  EXPECT_TRUE(back.data.empty());
  EXPECT_EQ(back.dims, (Dims{0, 3}));
  EXPECT_EQ(file.read_dataset<std::int64_t>("/a/empty1").dims, (Dims{0}));
}

TEST(Hdf5Dataset, CreatesIntermediateGroupsListsChildrenAndReplaces) {
  const TempDir dir;
  auto file = H5File::create(dir / "tree.h5");
  file.write_dataset("/mesh/cell/coordinates", std::vector<double>{1, 2, 3, 4, 5, 6}, {3, 2});
  file.write_dataset("/mesh/cell/topology", std::vector<std::int64_t>{0, 1, 2, 0}, {1, 4});
  file.write_dataset("/mesh/substrate/coordinates", std::vector<double>{0}, {1, 1});
  file.create_group("/results/snapshots");
  file.create_group("/results/snapshots");  // no-op when it exists

  EXPECT_TRUE(file.exists("/"));
  EXPECT_TRUE(file.exists("/mesh"));
  EXPECT_TRUE(file.exists("/mesh/cell/coordinates"));
  EXPECT_TRUE(file.exists("mesh/cell/"));
  EXPECT_FALSE(file.exists("/mesh/cell/velocity"));
  EXPECT_FALSE(file.exists("/nowhere/deep/path"));
  EXPECT_FALSE(file.exists("/mesh/cell/coordinates/below_a_dataset"));
  EXPECT_EQ(file.kind("/mesh"), ObjectKind::group);
  EXPECT_EQ(file.kind("/mesh/cell/topology"), ObjectKind::dataset);
  EXPECT_EQ(file.kind("/missing"), ObjectKind::missing);
  EXPECT_EQ(file.children("/"), (std::vector<std::string>{"mesh", "results"}));
  EXPECT_EQ(file.children("/mesh"), (std::vector<std::string>{"cell", "substrate"}));
  EXPECT_EQ(file.children("/mesh/cell"), (std::vector<std::string>{"coordinates", "topology"}));
  EXPECT_TRUE(file.children("/results/snapshots").empty());

  // Writing again replaces the dataset, even with another type and shape.
  file.write_dataset("/mesh/cell/coordinates", std::vector<std::int32_t>{7, 8}, {2});
  const auto replaced = file.read_dataset<std::int32_t>("/mesh/cell/coordinates");
  EXPECT_EQ(replaced.data, (std::vector<std::int32_t>{7, 8}));
  EXPECT_EQ(replaced.dims, (Dims{2}));

  // A group is never silently replaced by a dataset, and a dataset never by a group.
  EXPECT_THROW(file.write_dataset("/mesh", std::vector<double>{1}, {1}), std::runtime_error);
  EXPECT_THROW(file.create_group("/mesh/cell/topology"), std::runtime_error);
  EXPECT_THROW(file.children("/mesh/cell/topology"), std::runtime_error);
}

TEST(Hdf5Dataset, RejectsBadShapesAndLossyReads) {
  const TempDir dir;
  const fs::path path = dir / "bad.h5";
  auto file = H5File::create(path);
  const std::string message = error_message(
      [&] { file.write_dataset("/x", std::vector<double>{1, 2, 3}, {2, 2}); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_NE(message.find("/x"), std::string::npos) << message;

  file.write_dataset("/real", std::vector<double>{1.5}, {1});
  file.write_dataset("/wide", std::vector<std::int64_t>{1LL << 40}, {1});
  EXPECT_THROW(file.read_dataset<std::int64_t>("/real"), std::runtime_error);
  EXPECT_THROW(file.read_dataset<std::int32_t>("/wide"), std::runtime_error);

  const std::string missing = error_message([&] { file.read_dataset<double>("/no/such"); });
  EXPECT_NE(missing.find(path.string()), std::string::npos) << missing;
  EXPECT_NE(missing.find("/no/such"), std::string::npos) << missing;
  EXPECT_EQ(missing.find('\n'), std::string::npos) << "one line: " << missing;
}

// ---------------------------------------------------------------------------------------------
// Files and errors

TEST(Hdf5File, OpeningMissingFileThrowsNamingIt) {
  const TempDir dir;
  const fs::path missing = dir / "does_not_exist.h5";
  for (const bool writable : {false, true}) {
    const std::string message = error_message([&] {
      if (writable) {
        H5File::open_read_write(missing);
      } else {
        H5File::open_read_only(missing);
      }
    });
    EXPECT_NE(message.find(missing.string()), std::string::npos) << message;
  }
  const std::string no_folder =
      error_message([&] { H5File::create(dir / "no_folder" / "x.h5"); });
  EXPECT_NE(no_folder.find("no_folder"), std::string::npos) << no_folder;
}

TEST(Hdf5File, NonHdf5FileThrowsAndHdf5PrintsNoErrorStack) {
  const TempDir dir;
  const fs::path text = dir / "notes.h5";
  std::ofstream(text) << "this is not HDF5\n";
  ::testing::internal::CaptureStderr();
  const std::string message = error_message([&] { H5File::open_read_only(text); });
  {
    auto file = H5File::create(dir / "real.h5");
    EXPECT_THROW(file.read_dataset<double>("/absent"), std::runtime_error);
    EXPECT_THROW(file.read_attribute<double>("/", "absent"), std::runtime_error);
    EXPECT_THROW(file.read_attribute<double>("/absent", "units"), std::runtime_error);
  }
  const std::string printed = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(message.find(text.string()), std::string::npos) << message;
  EXPECT_TRUE(printed.empty()) << "HDF5 printed:\n" << printed;
}

TEST(Hdf5File, ReadOnlyRefusesWritesAndFilesAreMoveOnly) {
  const TempDir dir;
  const fs::path path = dir / "ro.h5";
  {
    auto created = H5File::create(path);
    H5File moved = std::move(created);
    EXPECT_FALSE(created.is_open());  // NOLINT(bugprone-use-after-move): checking moved-from state
    EXPECT_TRUE(moved.is_open());
    moved.write_dataset("/v", std::vector<double>{1, 2}, {2});
    moved.flush();
  }
  auto file = H5File::open_read_only(path);
  EXPECT_FALSE(file.writable());
  EXPECT_THROW(file.write_dataset("/w", std::vector<double>{1}, {1}), std::runtime_error);
  EXPECT_THROW(file.write_attribute("/", "x", 1.0), std::runtime_error);
  EXPECT_THROW(SeriesAppender(file, "/series/time"), std::runtime_error);
  file.close();
  EXPECT_FALSE(file.is_open());
  EXPECT_THROW(file.read_dataset<double>("/v"), std::runtime_error);

  auto rw = H5File::open_read_write(path);
  rw.write_dataset("/w", std::vector<double>{3}, {1});
  EXPECT_EQ(rw.read_dataset<double>("/v").data, (std::vector<double>{1, 2}));
}

// ---------------------------------------------------------------------------------------------
// Attributes

TEST(Hdf5Attribute, RoundTripsEveryTypeOnRootGroupAndDataset) {
  const TempDir dir;
  const fs::path path = dir / "attributes.h5";
  {
    auto file = H5File::create(path);
    file.create_group("/params");
    file.write_dataset("/params/data", std::vector<double>{1, 2, 3}, {3});
    for (const std::string object : {"/", "/params", "/params/data"}) {
      file.write_attribute(object, "young_modulus_pa", 1.5e3);
      file.write_attribute(object, "steps", std::int64_t{1} << 40);
      file.write_attribute(object, "count", 42);  // int -> int64
      file.write_attribute(object, "converged", true);
      file.write_attribute(object, "diverged", false);
      file.write_attribute(object, "label", "cell on gel");  // literal -> string, not bool
      file.write_attribute(object, "unicode", std::string("\xc2\xb5m\xc2\xb2 (um^2)"));
      file.write_attribute(object, "fixed", "fixed length", StringStorage::fixed_length);
      file.write_attribute(object, "empty_string", "");
      file.write_attribute(object, "empty_fixed", "", StringStorage::fixed_length);
      file.write_attribute(object, "extent_m", std::vector<double>{1e-6, 2e-6, 3e-6});
      file.write_attribute(object, "no_values", std::vector<double>{});
    }
    file.write_attribute("/", "steps", std::int64_t{7});  // replaces
  }
  const auto file = H5File::open_read_only(path);
  for (const std::string object : {"/", "/params", "/params/data"}) {
    SCOPED_TRACE(object);
    EXPECT_EQ(file.read_attribute<double>(object, "young_modulus_pa"), 1.5e3);
    EXPECT_EQ(file.read_attribute<std::int64_t>(object, "steps"),
              object == "/" ? 7 : std::int64_t{1} << 40);
    EXPECT_EQ(file.read_attribute<std::int64_t>(object, "count"), 42);
    EXPECT_EQ(file.read_attribute<double>(object, "count"), 42.0);
    EXPECT_TRUE(file.read_attribute<bool>(object, "converged"));
    EXPECT_FALSE(file.read_attribute<bool>(object, "diverged"));
    EXPECT_EQ(file.read_attribute<std::int64_t>(object, "converged"), 1);  // stored as int8
    EXPECT_EQ(file.read_attribute<std::string>(object, "label"), "cell on gel");
    EXPECT_EQ(file.read_attribute<std::string>(object, "unicode"), "\xc2\xb5m\xc2\xb2 (um^2)");
    EXPECT_EQ(file.read_attribute<std::string>(object, "fixed"), "fixed length");
    EXPECT_EQ(file.read_attribute<std::string>(object, "empty_string"), "");
    EXPECT_EQ(file.read_attribute<std::string>(object, "empty_fixed"), "");
    EXPECT_EQ(file.read_attribute<std::vector<double>>(object, "extent_m"),
              (std::vector<double>{1e-6, 2e-6, 3e-6}));
    EXPECT_TRUE(file.read_attribute<std::vector<double>>(object, "no_values").empty());
    EXPECT_EQ(file.read_attribute<std::vector<double>>(object, "young_modulus_pa"),
              (std::vector<double>{1.5e3}));
    EXPECT_TRUE(file.has_attribute(object, "label"));
    EXPECT_FALSE(file.has_attribute(object, "absent"));
    EXPECT_EQ(file.attribute_names(object),
              (std::vector<std::string>{"converged", "count", "diverged", "empty_fixed",
                                        "empty_string", "extent_m", "fixed", "label",
                                        "no_values", "steps", "unicode", "young_modulus_pa"}));
  }
  // Wrong-type reads throw with the file, object and attribute named.
  const std::string message =
      error_message([&] { file.read_attribute<double>("/params", "label"); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_NE(message.find("/params"), std::string::npos) << message;
  EXPECT_NE(message.find("label"), std::string::npos) << message;
  EXPECT_THROW(file.read_attribute<std::string>("/", "steps"), std::runtime_error);
  EXPECT_THROW(file.read_attribute<bool>("/", "young_modulus_pa"), std::runtime_error);
  EXPECT_THROW(file.read_attribute<bool>("/", "count"), std::runtime_error);  // 42 is not a bool
  EXPECT_THROW(file.read_attribute<double>("/", "extent_m"), std::runtime_error);
  EXPECT_THROW(file.read_attribute<std::int64_t>("/", "young_modulus_pa"), std::runtime_error);
}

// ---------------------------------------------------------------------------------------------
// Series

TEST(Hdf5Series, AppendsThousandValuesAndRowsThenResumes) {
  const TempDir dir;
  const fs::path path = dir / "series.h5";
  constexpr int n = 1000;
  {
    auto file = H5File::create(path);
    SeriesAppender time(file, "/series/time");
    SeriesAppender extent(file, "/series/cell_extent_m", 3, 64);
    IntSeriesAppender step(file, "/series/step");
    for (int i = 0; i < n; ++i) {
      time.append(1e-3 * i);
      extent.append(std::array<double, 3>{1.0 * i, 2.0 * i, -1.0 * i});
      step.append(std::int64_t{10} * i);
      if (i % 100 == 99) time.flush();
    }
    EXPECT_EQ(time.rows(), n);
    EXPECT_EQ(extent.rows(), n);
    EXPECT_THROW(extent.append(1.0), std::runtime_error);
    EXPECT_THROW(extent.append(std::vector<double>{1.0, 2.0}), std::runtime_error);
    extent.flush();
  }
  {
    const auto file = H5File::open_read_only(path);
    const auto time = file.read_dataset<double>("/series/time");
    const auto extent = file.read_dataset<double>("/series/cell_extent_m");
    const auto step = file.read_dataset<std::int64_t>("/series/step");
    ASSERT_EQ(time.dims, (Dims{n}));
    ASSERT_EQ(extent.dims, (Dims{n, 3}));
    ASSERT_EQ(step.dims, (Dims{n}));
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(time.data[i], 1e-3 * i);
      EXPECT_EQ(extent.data[3 * i + 0], 1.0 * i);
      EXPECT_EQ(extent.data[3 * i + 1], 2.0 * i);
      EXPECT_EQ(extent.data[3 * i + 2], -1.0 * i);
      EXPECT_EQ(step.data[i], 10 * i);
    }
  }
  {
    // Resume from a checkpoint at row 600: truncate, then append continues after it.
    auto file = H5File::open_read_write(path);
    SeriesAppender time(file, "/series/time");
    EXPECT_EQ(time.rows(), n);
    time.truncate(600);
    time.append(std::vector<double>{-1.0, -2.0});  // several values of a 1-D series at once
    EXPECT_EQ(time.rows(), 602);
    EXPECT_THROW(time.truncate(700), std::runtime_error);
    EXPECT_THROW(SeriesAppender(file, "/series/cell_extent_m", 4), std::runtime_error);
    EXPECT_THROW(SeriesAppender(file, "/series/cell_extent_m"), std::runtime_error);
    file.write_dataset("/fixed", std::vector<double>{1, 2}, {2});
    EXPECT_THROW(SeriesAppender(file, "/fixed"), std::runtime_error);  // not extendible
  }
  const auto file = H5File::open_read_only(path);
  const auto time = file.read_dataset<double>("/series/time");
  ASSERT_EQ(time.dims, (Dims{602}));
  EXPECT_EQ(time.data[599], 1e-3 * 599);
  EXPECT_EQ(time.data[600], -1.0);
  EXPECT_EQ(time.data[601], -2.0);
}

// Runs tests/helpers/series_reader as another process to read /series/time while we write it.
int read_series_in_child(const fs::path& path, std::uint64_t expected_rows, bool swmr) {
  std::vector<std::string> variables;
  for (char** entry = environ; *entry != nullptr; ++entry) {
    const std::string variable = *entry;
    if (variable.rfind("HDF5_USE_FILE_LOCKING=", 0) == 0) continue;
    variables.push_back(variable);
  }
  if (!swmr) variables.push_back("HDF5_USE_FILE_LOCKING=FALSE");
  std::vector<char*> envp;
  for (auto& variable : variables) envp.push_back(variable.data());
  envp.push_back(nullptr);
  std::string exe = CELLSPREAD_SERIES_READER;
  std::string file = path.string();
  std::string rows = std::to_string(expected_rows);
  std::string mode = swmr ? "swmr" : "lock-free";
  std::array<char*, 5> argv{exe.data(), file.data(), rows.data(), mode.data(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), envp.data()) != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(Hdf5Series, FlushedRowsAreReadableByAnotherProcess) {
  const TempDir dir;
  const fs::path path = dir / "live.h5";
  auto file = H5File::create(path);
  file.write_attribute("/", "code", "cellspread");
  SeriesAppender time(file, "/series/time", 0, 16);
  for (int i = 0; i < 300; ++i) time.append(0.5 * i);
  time.flush();
  EXPECT_EQ(read_series_in_child(path, 300, false), 0);
  for (int i = 300; i < 1000; ++i) time.append(0.5 * i);
  file.flush();
  EXPECT_EQ(read_series_in_child(path, 1000, false), 0);
}

TEST(Hdf5Series, SwmrReaderSeesRowsWhileWriterAppends) {
  const TempDir dir;
  const fs::path path = dir / "swmr.h5";
  auto file = H5File::create(path, FileOptions{.swmr_compatible = true});
  SeriesAppender time(file, "/series/time", 0, 16);
  file.start_swmr_write();
  for (int i = 0; i < 200; ++i) time.append(0.5 * i);
  time.flush();
  EXPECT_EQ(read_series_in_child(path, 200, true), 0);
  for (int i = 200; i < 1000; ++i) time.append(0.5 * i);
  time.flush();
  EXPECT_EQ(read_series_in_child(path, 1000, true), 0);
}

// ---------------------------------------------------------------------------------------------
// Meshes

Mesh<2> two_quads() {
  Mesh<2> mesh;
  const double h = 1e-6;
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 3; ++i) mesh.nodes.push_back(Vec<2>(i * h, j * h));
  }
  mesh.elements = {{0, 1, 4, 3}, {1, 2, 5, 4}};
  mesh.face_sets["bottom"] = {{0, 1}, {1, 2}};
  mesh.face_sets["top"] = {{4, 3}, {5, 4}};
  mesh.face_sets["empty"] = {};
  mesh.node_sets["bottom"] = {0, 1, 2};
  mesh.node_sets["top"] = {3, 4, 5};
  return mesh;
}

Mesh<3> two_hexes() {
  Mesh<3> mesh;
  const double h = 2.5e-6;
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 3; ++i) mesh.nodes.push_back(Vec<3>(i * h, j * h, k * h + 0.1 * i * h));
    }
  }
  // Two hexes sharing the face x = h (nodes 1, 4, 7, 10).
  mesh.elements = {{0, 1, 4, 3, 6, 7, 10, 9}, {1, 2, 5, 4, 7, 8, 11, 10}};
  mesh.face_sets["bottom"] = {{0, 3, 4, 1}, {1, 4, 5, 2}};
  mesh.face_sets["top"] = {{6, 7, 10, 9}, {7, 8, 11, 10}};
  mesh.node_sets["bottom"] = {0, 1, 2, 3, 4, 5};
  mesh.node_sets["shared"] = {1, 4, 7, 10};
  return mesh;
}

template <int dim>
void expect_same_mesh(const Mesh<dim>& a, const Mesh<dim>& b) {
  ASSERT_EQ(a.node_count(), b.node_count());
  for (int i = 0; i < a.node_count(); ++i) EXPECT_EQ(a.nodes[i], b.nodes[i]) << "node " << i;
  EXPECT_EQ(a.elements, b.elements);
  EXPECT_EQ(a.face_sets, b.face_sets);
  EXPECT_EQ(a.node_sets, b.node_sets);
}

TEST(Hdf5Mesh, RoundTrips2DAnd3D) {
  const TempDir dir;
  const fs::path path = dir / "mesh.h5";
  const Mesh<2> quads = two_quads();
  const Mesh<3> hexes = two_hexes();
  {
    auto file = H5File::create(path);
    write_mesh(file, "/mesh/gel", quads);
    write_mesh(file, "/mesh/cell", hexes);
  }
  const auto file = H5File::open_read_only(path);
  expect_same_mesh(read_mesh<2>(file, "/mesh/gel"), quads);
  expect_same_mesh(read_mesh<3>(file, "/mesh/cell"), hexes);

  EXPECT_EQ(file.dataset_dims("/mesh/cell/coordinates"), (Dims{12, 3}));
  EXPECT_EQ(file.dataset_dims("/mesh/cell/topology"), (Dims{2, 8}));
  EXPECT_EQ(file.dataset_dims("/mesh/cell/face_sets/bottom"), (Dims{2, 4}));
  EXPECT_EQ(file.dataset_dims("/mesh/cell/node_sets/shared"), (Dims{4}));
  EXPECT_EQ(file.dataset_dims("/mesh/gel/coordinates"), (Dims{6, 2}));
  EXPECT_EQ(file.dataset_dims("/mesh/gel/face_sets/bottom"), (Dims{2, 2}));
  EXPECT_EQ(file.dataset_dims("/mesh/gel/face_sets/empty"), (Dims{0, 2}));
  EXPECT_EQ(file.read_attribute<std::string>("/mesh/cell/coordinates", "units"), "m");
  EXPECT_EQ(file.read_attribute<std::int64_t>("/mesh/cell", "dim"), 3);
  EXPECT_EQ(file.read_attribute<std::int64_t>("/mesh/cell", "node_count"), 12);
  EXPECT_EQ(file.read_attribute<std::int64_t>("/mesh/cell", "element_count"), 2);
  EXPECT_EQ(file.read_attribute<std::int64_t>("/mesh/gel", "dim"), 2);
  EXPECT_EQ(file.read_attribute<std::string>("/mesh/cell/topology", "cell_type"), "Hexahedron");
  EXPECT_EQ(file.read_attribute<std::string>("/mesh/gel/topology", "cell_type"), "Quadrilateral");
}

TEST(Hdf5Mesh, RewriteDropsOldSetsAndReadChecksTheData) {
  const TempDir dir;
  const fs::path path = dir / "mesh.h5";
  auto file = H5File::create(path);
  Mesh<3> mesh = two_hexes();
  write_mesh(file, "/mesh/cell", mesh);
  mesh.face_sets.erase("top");
  mesh.node_sets.erase("shared");
  write_mesh(file, "/mesh/cell", mesh);
  expect_same_mesh(read_mesh<3>(file, "/mesh/cell"), mesh);

  EXPECT_THROW(read_mesh<2>(file, "/mesh/cell"), std::runtime_error);  // dim mismatch
  EXPECT_THROW(read_mesh<3>(file, "/mesh/none"), std::runtime_error);

  file.write_dataset("/mesh/cell/topology",
                     std::vector<std::int64_t>{0, 1, 4, 3, 6, 7, 10, 99}, {1, 8});
  const std::string message = error_message([&] { read_mesh<3>(file, "/mesh/cell"); });
  EXPECT_NE(message.find("/mesh/cell/topology"), std::string::npos) << message;
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;

  Mesh<2> bad = two_quads();
  bad.face_sets["a/b"] = {};
  EXPECT_THROW(write_mesh(file, "/mesh/bad", bad), std::runtime_error);
}

// ---------------------------------------------------------------------------------------------
// XDMF

/// Minimal well-formedness check: tags nest and balance, attribute quotes close.
bool balanced_xml(const std::string& text, std::string& problem) {
  std::vector<std::string> open;
  std::size_t i = 0;
  bool seen_root = false;
  while ((i = text.find('<', i)) != std::string::npos) {
    if (text.compare(i, 4, "<!--") == 0) {
      const std::size_t end = text.find("-->", i);
      if (end == std::string::npos) return problem = "unclosed comment", false;
      i = end + 3;
      continue;
    }
    std::size_t end = i + 1;
    char quote = 0;
    while (end < text.size() && (quote != 0 || text[end] != '>')) {
      if (quote == 0 && (text[end] == '"' || text[end] == '\'')) {
        quote = text[end];
      } else if (quote != 0 && text[end] == quote) {
        quote = 0;
      } else if (quote == 0 && text[end] == '<') {
        return problem = "'<' inside a tag", false;
      }
      ++end;
    }
    if (end >= text.size()) return problem = "unterminated tag", false;
    const std::string tag = text.substr(i + 1, end - i - 1);
    i = end + 1;
    if (tag.empty()) return problem = "empty tag", false;
    if (tag.front() == '?' || tag.front() == '!') continue;
    const bool closing = tag.front() == '/';
    const bool self_closing = tag.back() == '/';
    const std::string body = closing ? tag.substr(1) : tag;
    const std::string name = body.substr(0, body.find_first_of(" \t\n/"));
    if (closing) {
      if (open.empty() || open.back() != name) return problem = "mismatched </" + name + ">", false;
      open.pop_back();
    } else if (!self_closing) {
      if (open.empty() && seen_root) return problem = "second root element", false;
      seen_root = true;
      open.push_back(name);
    }
  }
  if (!open.empty()) return problem = "unclosed <" + open.back() + ">", false;
  return seen_root;
}

std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t count = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) {
    ++count;
  }
  return count;
}

TEST(Xdmf, TwoSnapshotsReferenceTheirDatasetsAndAreWellFormed) {
  const TempDir dir;
  const fs::path h5_path = dir / "results.h5";
  const fs::path xdmf_path = dir / "results.xdmf";
  const Mesh<3> cell = two_hexes();
  const Mesh<2> gel = two_quads();
  std::vector<XdmfSnapshot> snapshots;
  {
    auto file = H5File::create(h5_path);
    write_mesh(file, "/mesh/cell", cell);
    write_mesh(file, "/mesh/gel", gel);
    for (int s = 0; s < 2; ++s) {
      const std::string prefix = "/snapshots/" + std::to_string(s);
      std::vector<double> displacement(cell.nodes.size() * 3, 1e-7 * s);
      std::vector<double> pressure(cell.elements.size(), 10.0 * s);
      std::vector<double> stress(cell.elements.size() * 9, 1.0 * s);
      std::vector<double> gel_u(gel.nodes.size() * 2, -1e-8 * s);
      file.write_dataset(prefix + "/cell/displacement", displacement, {cell.nodes.size(), 3});
      file.write_dataset(prefix + "/cell/pressure", pressure, {cell.elements.size()});
      file.write_dataset(prefix + "/cell/stress", stress, {cell.elements.size(), 9});
      file.write_dataset(prefix + "/gel/displacement", gel_u, {gel.nodes.size(), 2});
      XdmfBody cell_body{"cell & <nucleus>", 3, cell.node_count(), cell.element_count(),
                         "/mesh/cell/coordinates", "/mesh/cell/topology", {}};
      cell_body.fields.push_back({"displacement", true, 3, prefix + "/cell/displacement"});
      cell_body.fields.push_back({"pressure", false, 1, prefix + "/cell/pressure"});
      cell_body.fields.push_back({"stress", false, 9, prefix + "/cell/stress"});
      XdmfBody gel_body{"gel", 2, gel.node_count(), gel.element_count(), "/mesh/gel/coordinates",
                        "/mesh/gel/topology", {}};
      gel_body.fields.push_back({"displacement", true, 2, prefix + "/gel/displacement"});
      snapshots.push_back({0.25 * s, {cell_body, gel_body}});
    }
  }
  std::ofstream(xdmf_path) << "old index";  // replaced atomically
  write_xdmf(xdmf_path, "results.h5", snapshots);
  const std::string text = read_text(xdmf_path);

  EXPECT_NE(text.find("<Xdmf Version=\"3.0\""), std::string::npos);
  EXPECT_NE(text.find("CollectionType=\"Temporal\""), std::string::npos);
  EXPECT_EQ(occurrences(text, "CollectionType=\"Spatial\""), 2u);
  EXPECT_NE(text.find("<Time Value=\"0\"/>"), std::string::npos);
  EXPECT_NE(text.find("<Time Value=\"0.25\"/>"), std::string::npos);
  EXPECT_EQ(occurrences(text, "TopologyType=\"Hexahedron\" NumberOfElements=\"2\""), 2u);
  EXPECT_EQ(occurrences(text, "TopologyType=\"Quadrilateral\" NumberOfElements=\"2\""), 2u);
  EXPECT_EQ(occurrences(text, "GeometryType=\"XYZ\""), 2u);
  EXPECT_EQ(occurrences(text, "GeometryType=\"XY\""), 2u);
  EXPECT_EQ(occurrences(text, "Dimensions=\"12 3\" NumberType=\"Float\" Precision=\"8\" "
                              "Format=\"HDF\">results.h5:/mesh/cell/coordinates<"),
            2u);
  EXPECT_EQ(occurrences(text, "Dimensions=\"2 8\" NumberType=\"Int\" Precision=\"8\" "
                              "Format=\"HDF\">results.h5:/mesh/cell/topology<"),
            2u);
  EXPECT_EQ(occurrences(text, ">results.h5:/mesh/gel/coordinates<"), 2u);
  EXPECT_EQ(occurrences(text, ">results.h5:/mesh/gel/topology<"), 2u);
  for (int s = 0; s < 2; ++s) {
    const std::string prefix = "results.h5:/snapshots/" + std::to_string(s);
    EXPECT_EQ(occurrences(text, "Dimensions=\"12 3\" NumberType=\"Float\" Precision=\"8\" "
                                "Format=\"HDF\">" + prefix + "/cell/displacement<"),
              1u);
    EXPECT_EQ(occurrences(text, "\"2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" +
                                    prefix + "/cell/pressure<"),
              1u);
    EXPECT_EQ(occurrences(text, "\"2 9\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" +
                                    prefix + "/cell/stress<"),
              1u);
    EXPECT_EQ(occurrences(text, "\"6 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" +
                                    prefix + "/gel/displacement<"),
              1u);
  }
  EXPECT_EQ(occurrences(text, "AttributeType=\"Vector\" Center=\"Node\""), 4u);
  EXPECT_EQ(occurrences(text, "Name=\"pressure\" AttributeType=\"Scalar\" Center=\"Cell\""), 2u);
  EXPECT_EQ(occurrences(text, "Name=\"stress\" AttributeType=\"Tensor\" Center=\"Cell\""), 2u);
  EXPECT_NE(text.find("Name=\"cell &amp; &lt;nucleus&gt;\""), std::string::npos);

  std::string problem;
  EXPECT_TRUE(balanced_xml(text, problem)) << problem;
  if (std::system("python3 -c 'import xml.dom.minidom' > /dev/null 2>&1") == 0) {
    const std::string command =
        "python3 -c 'import sys, xml.dom.minidom; xml.dom.minidom.parse(sys.argv[1])' '" +
        xdmf_path.string() + "'";
    EXPECT_EQ(std::system(command.c_str()), 0) << "python3 xml.dom.minidom rejected " << xdmf_path;
  }
  // Every dataset the index names exists in the HDF5 file.
  const auto file = H5File::open_read_only(h5_path);
  for (std::size_t at = text.find("results.h5:"); at != std::string::npos;
       at = text.find("results.h5:", at + 1)) {
    const std::size_t start = at + std::string("results.h5:").size();
    const std::string dataset = text.substr(start, text.find('<', start) - start);
    EXPECT_EQ(file.kind(dataset), ObjectKind::dataset) << dataset;
  }
  // Only the index is left in the folder (no temporary file).
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir.path())) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"results.h5", "results.xdmf"}));
}

// A dim-2 body with space_dim 3 (an axisymmetric run's meridian as (r, 0, z) points): quads
// in XYZ geometry of N x 3 coordinates; its vectors are whatever the fields say (3 components).
TEST(Xdmf, QuadsPlacedIn3DSpaceTakeXyzGeometry) {
  XdmfBody meridian{"cell", 2, 6, 2, "/s/cell/coordinates_xyz", "/mesh/cell/topology", {}, 3};
  meridian.fields.push_back({"velocity", true, 3, "/s/cell/velocity_xyz"});
  meridian.fields.push_back({"dipole", false, 1, "/s/cell/dipole"});
  const std::string text = xdmf_document("results.h5", {{0.5, {meridian}}});
  EXPECT_EQ(occurrences(text, "TopologyType=\"Quadrilateral\" NumberOfElements=\"2\""), 1u);
  EXPECT_EQ(occurrences(text, "Dimensions=\"2 4\" NumberType=\"Int\""), 1u);
  EXPECT_EQ(occurrences(text, "<Geometry GeometryType=\"XYZ\">"), 1u);
  EXPECT_EQ(occurrences(text, "GeometryType=\"XY\""), 0u);
  EXPECT_EQ(occurrences(text, "Dimensions=\"6 3\" NumberType=\"Float\" Precision=\"8\" "
                              "Format=\"HDF\">results.h5:/s/cell/coordinates_xyz<"),
            1u);
  EXPECT_EQ(occurrences(text, "Name=\"velocity\" AttributeType=\"Vector\" Center=\"Node\""), 1u);
  EXPECT_EQ(occurrences(text, "Dimensions=\"6 3\" NumberType=\"Float\" Precision=\"8\" "
                              "Format=\"HDF\">results.h5:/s/cell/velocity_xyz<"),
            1u);
  EXPECT_EQ(occurrences(text, "Name=\"dipole\" AttributeType=\"Scalar\" Center=\"Cell\""), 1u);
  // space_dim 0 and space_dim = dim are the planar index, character for character.
  XdmfBody planar = meridian;
  planar.space_dim = 0;
  const std::string in_plane = xdmf_document("results.h5", {{0.5, {planar}}});
  planar.space_dim = 2;
  EXPECT_EQ(xdmf_document("results.h5", {{0.5, {planar}}}), in_plane);
  EXPECT_EQ(occurrences(in_plane, "<Geometry GeometryType=\"XY\">"), 1u);
  EXPECT_EQ(occurrences(in_plane, "Dimensions=\"6 2\" NumberType=\"Float\" Precision=\"8\" "
                                  "Format=\"HDF\">results.h5:/s/cell/coordinates_xyz<"),
            1u);
  std::string problem;
  EXPECT_TRUE(balanced_xml(text, problem)) << problem;
  // A hexahedral body has no 2D placement, and no space has 4 or 1 coordinates.
  XdmfBody hexes{"cell", 3, 8, 1, "/c", "/t", {}, 2};
  EXPECT_THROW(xdmf_document("r.h5", {{0.0, {hexes}}}), std::runtime_error);
  for (const int space_dim : {1, 4, -1}) {
    meridian.space_dim = space_dim;
    EXPECT_THROW(xdmf_document("r.h5", {{0.0, {meridian}}}), std::runtime_error) << space_dim;
  }
}

TEST(Xdmf, RejectsInvalidDescriptionsWithoutTouchingTheTarget) {
  const TempDir dir;
  const fs::path xdmf_path = dir / "index.xdmf";
  std::ofstream(xdmf_path) << "previous";
  XdmfBody body{"cell", 4, 8, 1, "/c", "/t", {}};
  EXPECT_THROW(write_xdmf(xdmf_path, "r.h5", {{0.0, {body}}}), std::runtime_error);
  body.dim = 3;
  body.fields.push_back({"u", true, 0, "/u"});
  EXPECT_THROW(write_xdmf(xdmf_path, "r.h5", {{0.0, {body}}}), std::runtime_error);
  body.fields.clear();
  const std::string message = error_message(
      [&] { write_xdmf(xdmf_path, "r.h5", {{std::numeric_limits<double>::quiet_NaN(), {body}}}); });
  EXPECT_NE(message.find(xdmf_path.string()), std::string::npos) << message;
  EXPECT_EQ(read_text(xdmf_path), "previous");
  write_xdmf(xdmf_path, "r.h5", {});  // an empty series is a valid document
  std::string problem;
  EXPECT_TRUE(balanced_xml(read_text(xdmf_path), problem)) << problem;
}

// ---------------------------------------------------------------------------------------------
// Atomic files

TEST(Hdf5AtomicFile, TemporarySiblingAndAtomicOutput) {
  const TempDir dir;
  const fs::path target = dir / "run.h5";
  const fs::path temporary = temporary_sibling(target);
  EXPECT_EQ(temporary.parent_path(), target.parent_path());
  EXPECT_EQ(temporary.filename().string(), ".run.h5.tmp." + std::to_string(::getpid()));
  EXPECT_THROW(temporary_sibling(dir.path() / ""), std::runtime_error);

  {
    AtomicOutput output(target);
    {
      auto file = H5File::create(output.temporary());
      file.write_dataset("/x", std::vector<double>{1.0}, {1});
    }
    EXPECT_FALSE(fs::exists(target));
    output.commit();
    EXPECT_THROW(output.commit(), std::runtime_error);
  }
  EXPECT_TRUE(fs::exists(target));
  EXPECT_FALSE(fs::exists(temporary));
  EXPECT_EQ(H5File::open_read_only(target).read_dataset<double>("/x").data,
            (std::vector<double>{1.0}));
  {
    AtomicOutput abandoned(dir / "abandoned.h5");
    H5File::create(abandoned.temporary());
    EXPECT_TRUE(fs::exists(abandoned.temporary()));
  }  // destroyed uncommitted: temporary removed, target never created
  EXPECT_FALSE(fs::exists(dir / "abandoned.h5"));
  EXPECT_FALSE(fs::exists(temporary_sibling(dir / "abandoned.h5")));

  write_file_atomically(dir / "notes.txt", "hello\n");
  EXPECT_EQ(read_text(dir / "notes.txt"), "hello\n");
  const std::string message =
      error_message([&] { atomic_rename(dir / "missing", dir / "elsewhere"); });
  EXPECT_NE(message.find("missing"), std::string::npos) << message;
}

}  // namespace
