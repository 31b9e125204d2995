#include "scene/interrupt.hpp"

#include <signal.h>

#include <csignal>
#include <cstdio>

namespace cellspread {

namespace {

// The one piece of file-scope mutable state in the project, and deliberately so: a signal
// handler can reach nothing else. It may only store to a volatile std::sig_atomic_t
// (C++ [support.signal]); everything else happens in the time loop that polls it.
volatile std::sig_atomic_t g_requested_signal = 0;

extern "C" void record_signal(int signal_number) { g_requested_signal = signal_number; }

void install(int signal_number) {
  struct sigaction handler {};
  handler.sa_handler = record_signal;
  sigemptyset(&handler.sa_mask);
  handler.sa_flags = 0;  // no SA_RESTART: a blocking write returns early, the loop checks soon
  sigaction(signal_number, &handler, nullptr);
}

}  // namespace

void install_interrupt_handlers_for_process() {
  g_requested_signal = 0;
  install(SIGINT);
  install(SIGTERM);
}

void release_held_interrupts() {
  sigset_t held;
  sigemptyset(&held);
  sigaddset(&held, SIGINT);
  sigaddset(&held, SIGTERM);
  pthread_sigmask(SIG_UNBLOCK, &held, nullptr);
}

int requested_interrupt() { return g_requested_signal; }

int interrupted_exit_code(int signal_number) { return 128 + signal_number; }

int interrupted_before_start(int signal_number, const char* folder) {
  std::fprintf(stderr, "cellspread: interrupted by signal %d before the run started; nothing was written to %s\n",
               signal_number, folder);
  return interrupted_exit_code(signal_number);
}

}  // namespace cellspread
