// runtime::BlockShutdownSignals with a thread that was started before it (as
// OpenBLAS's pthread build starts its pool from a library constructor, before
// main): a process-directed SIGTERM / SIGINT must still become ShutdownSignal(),
// not kill the process (it did: nodes exited 143 / 130 instead of stopping).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "runtime/loop.h"

namespace nrmc::runtime {
namespace {

int StopChildWith(int sig) {
  int ready[2];
  if (pipe(ready) != 0) return -1;
  const pid_t pid = fork();
  if (pid == 0) {
    close(ready[0]);
    std::atomic<bool> quit{false};
    std::thread early([&] {  // started with every signal unblocked
      while (!quit) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    });
    BlockShutdownSignals();
    (void)!write(ready[1], "x", 1);
    for (int i = 0; i < 5000 && ShutdownSignal() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const int got = ShutdownSignal();
    quit = true;
    early.join();
    _exit(got == sig ? 0 : 3);
  }
  close(ready[1]);
  char c;
  if (read(ready[0], &c, 1) != 1) return -1;
  close(ready[0]);
  // Several times, so the kernel is likely to pick the early thread at least once.
  for (int i = 0; i < 20; ++i) {
    if (kill(pid, sig) != 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

TEST(ShutdownSignalTest, SigtermWithAThreadStartedBeforeTheMaskStopsCleanly) { EXPECT_EQ(StopChildWith(SIGTERM), 0); }

TEST(ShutdownSignalTest, SigintWithAThreadStartedBeforeTheMaskStopsCleanly) { EXPECT_EQ(StopChildWith(SIGINT), 0); }

}  // namespace
}  // namespace nrmc::runtime
