#pragma once
// Runs the cellspread executable as a user would and captures exit code, stdout and stderr.

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace cli_test {

struct CliResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

inline std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

/// `arguments` is passed to /bin/sh after the executable's path; quote as in a shell.
inline CliResult run_cli(const std::string& arguments, const std::filesystem::path& scratch) {
  const auto out_path = scratch / "cli.stdout";
  const auto err_path = scratch / "cli.stderr";
  const std::string command = std::string("'") + CELLSPREAD_EXE + "' " + arguments + " >'" +
                              out_path.string() + "' 2>'" + err_path.string() + "'";
  const int status = std::system(command.c_str());
  CliResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = read_text(out_path);
  result.err = read_text(err_path);
  return result;
}

/// A fresh empty folder under the system's temporary folder, removed by the destructor.
class ScratchFolder {
 public:
  explicit ScratchFolder(const std::string& name)
      : path_(std::filesystem::temp_directory_path() /
              ("cellspread-test-" + name + "-" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchFolder() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  const std::filesystem::path& path() const { return path_; }

  std::filesystem::path write(const std::string& name, const std::string& contents) const {
    const auto file = path_ / name;
    std::filesystem::create_directories(file.parent_path());
    std::ofstream(file, std::ios::binary) << contents;
    return file;
  }

 private:
  std::filesystem::path path_;
};

/// The CLI through /bin/sh in a child process (stdout/stderr into `scratch`/<tag>.out/.err),
/// `prefix` before its exec (an environment assignment, a ulimit); returns the child's pid.
inline pid_t spawn_shell(const std::string& arguments, const std::filesystem::path& scratch, const std::string& tag,
                         const std::string& prefix = "") {
  const std::string command = prefix + "exec '" + std::string(CELLSPREAD_EXE) + "' " + arguments + " >'" +
                              (scratch / (tag + ".out")).string() + "' 2>'" + (scratch / (tag + ".err")).string() + "'";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

/// Waits for `pid`: its exit code, or 128 + the signal that ended it.
inline int wait_exit(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace cli_test
