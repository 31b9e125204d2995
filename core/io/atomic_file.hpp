#pragma once
// Atomic replacement of output files: write to a hidden sibling, flush it, then rename it over
// the target. rename(2) within one folder is atomic on POSIX file systems, so a reader sees
// either the old complete file or the new complete file, never a half-written one.
//
//   AtomicOutput out(results / "run.h5");
//   { auto file = H5File::create(out.temporary()); ...; file.close(); }
//   out.commit();                      // the finished file appears at results/run.h5
//
// If commit() is never reached (an exception), ~AtomicOutput removes the temporary file.

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>

namespace cellspread::io {

/// ".<name>.tmp.<pid>" next to `target` (same folder, hence same file system as the target).
inline std::filesystem::path temporary_sibling(const std::filesystem::path& target) {
  const std::string name = target.filename().string();
  if (name.empty() || name == "." || name == "..") {
    throw std::runtime_error(target.string() + ": not a file path (no file name to write to)");
  }
  return target.parent_path() / ("." + name + ".tmp." + std::to_string(::getpid()));
}

namespace detail {

/// fsync a file or folder by path; returns false (never throws) if it cannot be opened or synced.
inline bool fsync_path(const std::filesystem::path& path, bool directory) {
  const int flags = directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY;
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  ::close(fd);
  return ok;
}

}  // namespace detail

/// Renames `from` over `to` atomically (both must be on one file system; use temporary_sibling),
/// then syncs the folder so the rename survives a crash (best effort). Throws std::runtime_error
/// naming both paths on failure.
inline void atomic_rename(const std::filesystem::path& from, const std::filesystem::path& to) {
  std::error_code error;
  std::filesystem::rename(from, to, error);
  if (error) {
    throw std::runtime_error("cannot rename " + from.string() + " to " + to.string() + ": " +
                             error.message());
  }
  const std::filesystem::path folder = to.has_parent_path() ? to.parent_path() : ".";
  detail::fsync_path(folder, true);
}

/// Writes `contents` to `target` atomically: temporary sibling, fflush + fsync, rename.
inline void write_file_atomically(const std::filesystem::path& target, std::string_view contents) {
  const std::filesystem::path temporary = temporary_sibling(target);
  struct Closer {
    void operator()(std::FILE* file) const { std::fclose(file); }
  };
  try {
    std::unique_ptr<std::FILE, Closer> file(std::fopen(temporary.c_str(), "wb"));
    if (!file) {
      throw std::runtime_error(target.string() + ": cannot create temporary file " +
                               temporary.string() + ": " + std::strerror(errno));
    }
    errno = 0;
    bool written = std::fwrite(contents.data(), 1, contents.size(), file.get()) ==
                       contents.size() &&
                   std::fflush(file.get()) == 0 && ::fsync(::fileno(file.get())) == 0;
    int saved_errno = errno;
    if (std::fclose(file.release()) != 0 && written) {
      written = false;
      saved_errno = errno;
    }
    if (!written) {
      throw std::runtime_error(target.string() + ": cannot write temporary file " +
                               temporary.string() + ": " + std::strerror(saved_errno));
    }
    atomic_rename(temporary, target);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw;
  }
}

/// Scope guard for a file produced in several steps (e.g. an HDF5 file): write to temporary(),
/// close it, then commit() renames it to the target. Destroyed uncommitted, it deletes the
/// temporary. Move-only.
class AtomicOutput {
 public:
  explicit AtomicOutput(std::filesystem::path target)
      : target_(std::move(target)), temporary_(temporary_sibling(target_)) {}
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;
  AtomicOutput(AtomicOutput&& other) noexcept
      : target_(std::move(other.target_)),
        temporary_(std::move(other.temporary_)),
        pending_(std::exchange(other.pending_, false)) {}
  AtomicOutput& operator=(AtomicOutput&& other) noexcept {
    if (this != &other) {
      discard();
      target_ = std::move(other.target_);
      temporary_ = std::move(other.temporary_);
      pending_ = std::exchange(other.pending_, false);
    }
    return *this;
  }
  ~AtomicOutput() { discard(); }

  const std::filesystem::path& target() const { return target_; }
  const std::filesystem::path& temporary() const { return temporary_; }

  /// fsyncs the (closed) temporary file and renames it over the target. Call once.
  void commit() {
    if (!pending_) throw std::runtime_error(target_.string() + ": output already committed");
    if (!std::filesystem::exists(temporary_)) {
      throw std::runtime_error(target_.string() + ": temporary file " + temporary_.string() +
                               " was never written");
    }
    detail::fsync_path(temporary_, false);
    atomic_rename(temporary_, target_);
    pending_ = false;
  }

  /// Removes the temporary file (if any) without touching the target.
  void discard() noexcept {
    if (!pending_) return;
    pending_ = false;
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }

 private:
  std::filesystem::path target_;
  std::filesystem::path temporary_;
  bool pending_ = true;
};

}  // namespace cellspread::io
