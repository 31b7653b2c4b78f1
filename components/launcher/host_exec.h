// The command lines that start a component on an inventory host, and the
// ones that copy its files there (nrmc-launch --inventory).
//
//   local host:  <exe> --config <cfg> --domain N       (CYCLONEDDS_URI in the child's environment)
//   netns host:  ip netns exec <ns> env CYCLONEDDS_URI=file://<xml> NRMC_HOST=<host> <exe> --config <cfg> --domain N
//   ssh host:    ssh -tt -o BatchMode=yes -o ConnectTimeout=10 <target>
//                    'exec env CYCLONEDDS_URI=file://<xml> NRMC_HOST=<host> <bin_dir>/<exe> --config <cfg> --domain N'
//
// Why these shapes. `ip netns exec` and `env` both exec (no fork), so the pid
// the supervisor holds is the component's own: its SIGTERM, SIGKILL and
// PR_SET_PDEATHSIG reach the component, and /proc/<pid>/ns/net shows the
// namespace. ssh forwards no signals; -tt gives the remote command a
// terminal, so when the local ssh dies (the supervisor's SIGTERM, Ctrl-C, the
// launcher dying) sshd hangs up the terminal and the remote component gets
// SIGHUP instead of running on; `exec` makes the component the session's
// process. The terminal turns "\n" into "\r\n"; the supervisor drops the "\r".
// BatchMode: stdin is /dev/null, a password prompt would hang the run — use
// keys (ssh-copy-id). The remote command is one shell string, every word
// quoted. Files reach an ssh host before the run with
//   ssh <target> mkdir -p <work_dir>   and   scp -q <files> <target>:<work_dir>/
// and camera-sim's summary comes back with scp after it.
//
// Thread-compatible (pure functions, FindTool reads PATH).
#pragma once

#include <string>
#include <vector>

#include "core/status.h"

namespace nrmc::launcher {

// The common ssh options (BatchMode, ConnectTimeout), after "ssh"/"scp".
const std::vector<std::string>& SshOptions();

// `word` quoted for a POSIX shell: unchanged when made only of
// [A-Za-z0-9_./:=@%+,-], else in single quotes ('\'' for a quote).
std::string ShellQuote(const std::string& word);
// The words quoted and joined by spaces.
std::string ShellJoin(const std::vector<std::string>& words);

// {exe, "--config", config_path, "--domain", N}: what every component takes.
std::vector<std::string> ComponentArgv(const std::string& exe, const std::string& config_path, unsigned domain);
// What every process on an inventory host gets in its environment:
// {"CYCLONEDDS_URI=<uri>", "NRMC_HOST=<host name>"}. NRMC_HOST names the
// host in the participant's discovery data (runtime::Participant), because
// namespace hosts share one hostname; nrmc-monitor shows it.
std::vector<std::string> HostEnv(const std::string& cyclone_uri, const std::string& host_name);
// ip netns exec <netns> env <NAME=value...> <command...>
std::vector<std::string> NetnsArgv(const std::string& ip_binary, const std::string& netns,
                                   const std::vector<std::string>& env, const std::vector<std::string>& command);
// ssh -tt <options> <target> "exec env <NAME=value...> <command...>"
std::vector<std::string> SshArgv(const std::string& ssh_binary, const std::string& target,
                                 const std::vector<std::string>& env, const std::vector<std::string>& command);
// ssh <options> <target> "mkdir -p <dir>"
std::vector<std::string> SshMkdirArgv(const std::string& ssh_binary, const std::string& target, const std::string& dir);
// scp -q <options> <files...> <target>:<dir>/
std::vector<std::string> ScpToArgv(const std::string& scp_binary, const std::vector<std::string>& files,
                                   const std::string& target, const std::string& dir);
// scp -q <options> <target>:<remote_file> <local_path>
std::vector<std::string> ScpFromArgv(const std::string& scp_binary, const std::string& target,
                                     const std::string& remote_file, const std::string& local_path);

// "file://<path>" (path absolute).
std::string FileUri(const std::string& path);

// The absolute path of a tool: the first executable <dir>/<name> of $PATH,
// then of /usr/sbin:/sbin:/usr/bin:/bin (ip lives in sbin, which a user's PATH
// may lack). Error: not found, naming the directories searched.
Result<std::string> FindTool(const std::string& name);

}  // namespace nrmc::launcher
