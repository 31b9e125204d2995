// Reader process for the HDF5 series tests: opens FILE while another process still writes it
// and checks that /series/time holds ROWS values 0.5 i. Exit 0 when it does, 1 otherwise.
//   series_reader FILE ROWS swmr|lock-free

#include "io/hdf5.hpp"

#include <cstdio>
#include <cstdlib>
#include <string>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: series_reader FILE ROWS swmr|lock-free\n");
    return 2;
  }
  using cellspread::io::H5File;
  using cellspread::io::ReadMode;
  try {
    const std::uint64_t rows = std::stoull(argv[2]);
    const bool swmr = std::string(argv[3]) == "swmr";
    const auto file = H5File::open_read_only(argv[1], swmr ? ReadMode::swmr : ReadMode::normal);
    const auto time = file.read_dataset<double>("/series/time");
    if (time.dims.size() != 1 || time.dims[0] != rows) {
      std::fprintf(stderr, "series_reader: expected %llu rows\n", static_cast<unsigned long long>(rows));
      return 1;
    }
    for (std::uint64_t i = 0; i < rows; ++i) {
      if (time.data[i] != 0.5 * static_cast<double>(i)) {
        std::fprintf(stderr, "series_reader: row %llu is %g\n", static_cast<unsigned long long>(i), time.data[i]);
        return 1;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "series_reader: %s\n", e.what());
    return 1;
  }
  return 0;
}
