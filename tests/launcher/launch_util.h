// Helpers of the nrmc-launch end-to-end tests (launch_test, launch_inventory_test):
// file I/O for stand-in components and one way to run a program to completion
// with its stdout and stderr captured in files.
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

extern char** environ;

namespace nrmc::launch_test {

namespace fs = std::filesystem;

inline std::string ReadFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Writes `text` and makes the file executable by its owner (a stand-in script).
inline void WriteExecutable(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  fs::permissions(path, fs::perms::owner_all);
}

struct Launched {
  int exit_code = -1;  // or 128 + signal
  std::string out, err;
};

// Runs `binary args...` to completion; stdout and stderr go to <dir>/stdout.txt
// and <dir>/stderr.txt and are returned. `env`: the whole environment (nullptr:
// this process's); `cwd`: the child's working directory (empty: this one's).
inline Launched RunCaptured(const std::string& binary, std::vector<std::string> args, const fs::path& dir,
                            std::vector<std::string>* env = nullptr, const std::string& cwd = "") {
  Launched result;
  const fs::path out_file = dir / "stdout.txt", err_file = dir / "stderr.txt";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  args.insert(args.begin(), binary);
  std::vector<char*> argv, envp;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  if (env != nullptr) {
    for (std::string& e : *env) envp.push_back(e.data());
    envp.push_back(nullptr);
  }
  pid_t pid = -1;
  EXPECT_EQ(posix_spawn(&pid, binary.c_str(), &actions, nullptr, argv.data(), env != nullptr ? envp.data() : environ),
            0);
  posix_spawn_file_actions_destroy(&actions);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.out = ReadFile(out_file);
  result.err = ReadFile(err_file);
  return result;
}

}  // namespace nrmc::launch_test
