// Command lines per host kind (see host_exec.h).
#include "launcher/host_exec.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>

namespace nrmc::launcher {

const std::vector<std::string>& SshOptions() {
  static const std::vector<std::string> options = {"-o", "BatchMode=yes", "-o", "ConnectTimeout=10"};
  return options;
}

std::string ShellQuote(const std::string& word) {
  const bool plain = !word.empty() && std::all_of(word.begin(), word.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || std::string("_./:=@%+,-").find(c) != std::string::npos;
  });
  if (plain) return word;
  std::string out = "'";
  for (char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string ShellJoin(const std::vector<std::string>& words) {
  std::string out;
  for (const std::string& w : words) out += (out.empty() ? "" : " ") + ShellQuote(w);
  return out;
}

std::vector<std::string> ComponentArgv(const std::string& exe, const std::string& config_path, unsigned domain) {
  return {exe, "--config", config_path, "--domain", std::to_string(domain)};
}

std::vector<std::string> HostEnv(const std::string& cyclone_uri, const std::string& host_name) {
  return {"CYCLONEDDS_URI=" + cyclone_uri, "NRMC_HOST=" + host_name};
}

std::vector<std::string> NetnsArgv(const std::string& ip_binary, const std::string& netns,
                                   const std::vector<std::string>& env, const std::vector<std::string>& command) {
  std::vector<std::string> argv = {ip_binary, "netns", "exec", netns, "env"};
  argv.insert(argv.end(), env.begin(), env.end());
  argv.insert(argv.end(), command.begin(), command.end());
  return argv;
}

std::vector<std::string> SshArgv(const std::string& ssh_binary, const std::string& target,
                                 const std::vector<std::string>& env, const std::vector<std::string>& command) {
  std::vector<std::string> argv = {ssh_binary, "-tt"};
  argv.insert(argv.end(), SshOptions().begin(), SshOptions().end());
  std::vector<std::string> remote = {"exec", "env"};
  remote.insert(remote.end(), env.begin(), env.end());
  remote.insert(remote.end(), command.begin(), command.end());
  argv.push_back(target);
  argv.push_back(ShellJoin(remote));
  return argv;
}

std::vector<std::string> SshMkdirArgv(const std::string& ssh_binary, const std::string& target,
                                      const std::string& dir) {
  std::vector<std::string> argv = {ssh_binary};
  argv.insert(argv.end(), SshOptions().begin(), SshOptions().end());
  argv.push_back(target);
  argv.push_back(ShellJoin({"mkdir", "-p", dir}));
  return argv;
}

std::vector<std::string> ScpToArgv(const std::string& scp_binary, const std::vector<std::string>& files,
                                   const std::string& target, const std::string& dir) {
  std::vector<std::string> argv = {scp_binary, "-q"};
  argv.insert(argv.end(), SshOptions().begin(), SshOptions().end());
  argv.insert(argv.end(), files.begin(), files.end());
  argv.push_back(target + ":" + dir + "/");
  return argv;
}

std::vector<std::string> ScpFromArgv(const std::string& scp_binary, const std::string& target,
                                     const std::string& remote_file, const std::string& local_path) {
  std::vector<std::string> argv = {scp_binary, "-q"};
  argv.insert(argv.end(), SshOptions().begin(), SshOptions().end());
  argv.push_back(target + ":" + remote_file);
  argv.push_back(local_path);
  return argv;
}

std::string FileUri(const std::string& path) { return "file://" + path; }

Result<std::string> FindTool(const std::string& name) {
  const char* env = std::getenv("PATH");
  std::string dirs = (env != nullptr ? std::string(env) + ":" : std::string()) + "/usr/sbin:/sbin:/usr/bin:/bin";
  size_t start = 0;
  while (start <= dirs.size()) {
    const size_t colon = dirs.find(':', start);
    const std::string dir = dirs.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
    if (!dir.empty() && dir[0] == '/') {
      const std::string path = dir + "/" + name;
      if (access(path.c_str(), X_OK) == 0) return path;
    }
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  return Status::NotFound("no executable '" + name + "' in " + dirs);
}

}  // namespace nrmc::launcher
