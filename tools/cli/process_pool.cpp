#include "cli/process_pool.hpp"

#include "scene/interrupt.hpp"
#include "util/errors.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <map>
#include <stdexcept>

extern char** environ;

namespace cellspread {

namespace fs = std::filesystem;

pid_t spawn_logged(const std::vector<std::string>& arguments, const fs::path& log, bool interrupts_held) {
  // Opened here, not by the child: a log that cannot be written is named as such.
  const int log_fd = log.empty() ? -1 : ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (!log.empty() && log_fd < 0) {
    throw InputError(log.string() + ": cannot open the case's log (" + std::strerror(errno) + ")");
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (log_fd >= 0) {
    posix_spawn_file_actions_adddup2(&actions, log_fd, STDOUT_FILENO);
    posix_spawn_file_actions_adddup2(&actions, log_fd, STDERR_FILENO);
  }
  std::vector<char*> argv;
  for (const std::string& argument : arguments) argv.push_back(const_cast<char*>(argument.c_str()));
  argv.push_back(nullptr);
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  if (interrupts_held) {
    sigset_t held;
    sigemptyset(&held);
    sigaddset(&held, SIGINT);
    sigaddset(&held, SIGTERM);
    posix_spawnattr_setsigmask(&attributes, &held);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGMASK);
  }
  pid_t pid = 0;
  const int error = posix_spawn(&pid, arguments[0].c_str(), &actions, &attributes, argv.data(), environ);
  posix_spawnattr_destroy(&attributes);
  posix_spawn_file_actions_destroy(&actions);
  if (log_fd >= 0) ::close(log_fd);
  if (error != 0) throw std::runtime_error("cannot start " + arguments[0] + ": " + std::strerror(error));
  return pid;
}

CapturedRun run_capturing(const std::vector<std::string>& arguments) {
  int pipe_fds[2];
  if (::pipe2(pipe_fds, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDERR_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<char*> argv;
  for (const std::string& argument : arguments) argv.push_back(const_cast<char*>(argument.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int error = posix_spawnp(&pid, arguments[0].c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipe_fds[1]);
  CapturedRun run;
  if (error != 0) {
    ::close(pipe_fds[0]);
    run.exit_code = 127;
    run.output = "cannot start " + arguments[0] + ": " + std::strerror(error);
    return run;
  }
  char buffer[4096];
  for (;;) {
    const ssize_t got = ::read(pipe_fds[0], buffer, sizeof buffer);
    if (got > 0) {
      run.output.append(buffer, static_cast<std::size_t>(got));
    } else if (got == 0 || errno != EINTR) {
      break;
    }
  }
  ::close(pipe_fds[0]);
  run.exit_code = wait_for_exit(pid);
  return run;
}

int wait_for_exit(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
  }
  return exit_code_of(status);
}

int exit_code_of(int wait_status) {
  if (WIFEXITED(wait_status)) return WEXITSTATUS(wait_status);
  if (WIFSIGNALED(wait_status)) return 128 + WTERMSIG(wait_status);
  return 1;
}

bool run_process_pool(std::size_t count, int jobs, const PoolCallbacks& callbacks) {
  std::map<pid_t, std::pair<std::size_t, std::chrono::steady_clock::time_point>> running;
  std::size_t next = 0;
  bool stopping = false;
  const auto stop_the_others = [&] {
    stopping = true;
    for (const auto& [child, started] : running) kill(child, SIGTERM);
  };
  while (next < count || !running.empty()) {
    while (!requested_interrupt() && !stopping && next < count && static_cast<int>(running.size()) < jobs) {
      const std::size_t task = next++;
      const std::optional<ChildLaunch> launch = callbacks.launch(task);
      if (!launch) continue;
      try {
        running[spawn_logged(launch->arguments, launch->log, true)] = {task, std::chrono::steady_clock::now()};
      } catch (const std::runtime_error& problem) {
        if (!callbacks.not_started) throw;
        if (callbacks.not_started(task, problem.what())) stop_the_others();
      }
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) {
        // A signal sent to this process alone: pass it on (a terminal's SIGINT reached them already).
        for (const auto& [child, started] : running) kill(child, requested_interrupt());
        continue;
      }
      throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
    }
    const auto found = running.find(pid);
    if (found == running.end()) continue;
    const auto [task, started] = found->second;
    running.erase(found);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    if (callbacks.finished(task, exit_code_of(status), seconds) && !stopping) stop_the_others();
  }
  return stopping || requested_interrupt() != 0;
}

}  // namespace cellspread
