#pragma once
// One owner per output folder. A run, a resume and every sweep case hold an exclusive flock(2)
// on DIR/.cellspread.lock for as long as they may delete, create or replace anything in DIR;
// a second process is refused (InputError, exit 2) with the holder's pid. The lock file holds
// the owner's pid as text and is removed when the owner lets go, so a folder is left as it was.
//
// flock locks the open file, not its name: the kernel releases it when the owner dies, however
// it dies, so a lock is never stale. Because the file is removed on release, a waiter may lock
// a file that has just been unlinked; FolderLock therefore checks after locking that the name
// still refers to the file it locked, and retries if not.

#include <sys/types.h>

#include <filesystem>
#include <string>

namespace cellspread::io {

/// The lock file's name inside a folder.
inline constexpr const char* kFolderLockName = ".cellspread.lock";

class FolderLock {
 public:
  FolderLock() = default;
  /// Locks `folder` (which must exist). Throws InputError naming the holder's pid when another
  /// process holds it, OutputFailure when the lock file cannot be created or written (a full
  /// disk, a read-only file system), std::runtime_error for any other failure to lock.
  explicit FolderLock(const std::filesystem::path& folder);
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;
  FolderLock(FolderLock&& other) noexcept;
  FolderLock& operator=(FolderLock&& other) noexcept;
  ~FolderLock();

  bool held() const { return fd_ >= 0; }
  const std::filesystem::path& folder() const { return folder_; }
  /// Removes the lock file and lets go (idempotent; also done by the destructor).
  void release() noexcept;

 private:
  std::filesystem::path folder_;
  int fd_ = -1;
};

/// The pid that holds `folder`'s lock, 0 when nobody does (the lock is free or there is no lock
/// file), -1 when it is held but the holder's pid cannot be read. Takes no lock for longer than
/// the test.
pid_t folder_lock_holder(const std::filesystem::path& folder);

}  // namespace cellspread::io
