#include "io/folder_lock.hpp"

#include "util/errors.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <thread>
#include <utility>

namespace cellspread::io {

namespace {

namespace fs = std::filesystem;

/// The pid written in an open lock file, or 0 (empty, not yet written, not a number).
pid_t read_pid(int fd) {
  char text[32] = {};
  const ssize_t got = ::pread(fd, text, sizeof text - 1, 0);
  if (got <= 0) return 0;
  char* end = nullptr;
  const long pid = std::strtol(text, &end, 10);
  return pid > 0 ? static_cast<pid_t>(pid) : 0;
}

/// The holder's pid of a lock another process holds: it writes its pid just after it locks, so
/// an empty file is read again for a moment.
pid_t holder_pid(int fd) {
  for (int attempt = 0; attempt < 50; ++attempt) {
    if (const pid_t pid = read_pid(fd)) return pid;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return 0;
}

bool same_file(int fd, const fs::path& path) {
  struct stat opened {}, named {};
  return ::fstat(fd, &opened) == 0 && ::stat(path.c_str(), &named) == 0 && opened.st_dev == named.st_dev &&
         opened.st_ino == named.st_ino;
}

}  // namespace

FolderLock::FolderLock(const fs::path& folder) : folder_(folder) {
  const fs::path path = folder / kFolderLockName;
  // Each retry follows a release that unlinked the file between our open and our flock.
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw OutputFailure(path.string() + ": cannot create the folder's lock file (" + std::strerror(errno) + ")");
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int error = errno;
      const pid_t holder = error == EWOULDBLOCK ? holder_pid(fd) : 0;
      ::close(fd);
      if (error == EWOULDBLOCK) {
        throw InputError(folder.string() + ": in use by another cellspread process (pid " +
                         (holder > 0 ? std::to_string(holder) : std::string("unknown")) +
                         "); wait for it to end or choose another folder");
      }
      throw std::runtime_error(path.string() + ": cannot lock (" + std::strerror(error) + ")");
    }
    if (!same_file(fd, path)) {
      ::close(fd);
      continue;
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
      const int error = errno;
      ::unlink(path.c_str());
      ::close(fd);
      throw OutputFailure(path.string() + ": cannot write the lock file (" + std::strerror(error) + ")");
    }
    fd_ = fd;
    return;
  }
  throw std::runtime_error(path.string() + ": cannot lock (the lock file kept changing)");
}

FolderLock::FolderLock(FolderLock&& other) noexcept
    : folder_(std::move(other.folder_)), fd_(std::exchange(other.fd_, -1)) {}

FolderLock& FolderLock::operator=(FolderLock&& other) noexcept {
  if (this != &other) {
    release();
    folder_ = std::move(other.folder_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

FolderLock::~FolderLock() { release(); }

void FolderLock::release() noexcept {
  if (fd_ < 0) return;
  // Unlinked while still locked: a process that opened the old file finds it gone and retries.
  const fs::path path = folder_ / kFolderLockName;
  if (same_file(fd_, path)) ::unlink(path.c_str());
  ::close(fd_);
  fd_ = -1;
}

pid_t folder_lock_holder(const fs::path& folder) {
  const fs::path path = folder / kFolderLockName;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  pid_t holder = 0;
  if (::flock(fd, LOCK_SH | LOCK_NB) != 0) {
    if (errno == EWOULDBLOCK) {
      holder = holder_pid(fd);
      if (holder == 0) holder = -1;
    }
  } else {
    ::flock(fd, LOCK_UN);
  }
  ::close(fd);
  return holder;
}

}  // namespace cellspread::io
