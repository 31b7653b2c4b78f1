// Supervisor: see supervisor.h. Implementation notes:
// - fork + execve with every signal blocked around fork(), so no handler of
//   ours runs in the child before it resets its dispositions; exec failures
//   come back through a close-on-exec pipe (errno), so they are a Status.
// - Children are reaped with waitpid(pid, WNOHANG) after every wake-up, and
//   their pipes are drained before the exit is reported, so a child's last
//   lines always precede "launcher: <name> exited ...".
// - The cause of a failure is the child's last non-empty stderr line of its
//   last start: a node's error is its last word (NodeMain prints
//   "<name>: failed: <cause>" and exits; docs/design.md, "Failing fast"), so
//   the launcher needs neither DDS nor the status topic to name it.
#include "launcher/supervisor.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <optional>

extern char** environ;

namespace nrmc::launcher {
namespace {

using Clock = std::chrono::steady_clock;

// The write end of the self-pipe of the Supervisor currently in Run(), or -1.
// This is the only global mutable state: a signal handler cannot reach an
// object. Claimed with compare_exchange, which also allows one Run() at a time.
std::atomic<int> g_signal_pipe_write{-1};
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs a lock-free atomic");

extern "C" void OnSignal(int signo) {
  const int saved_errno = errno;
  const int fd = g_signal_pipe_write.load();
  if (fd >= 0) {
    const unsigned char byte = static_cast<unsigned char>(signo);
    (void)!write(fd, &byte, 1);  // pipe full: the loop is awake anyway
  }
  errno = saved_errno;
}

std::string Errno(int err) { return std::strerror(err); }

std::string SignalName(int signo) {
  const char* abbrev = sigabbrev_np(signo);
  return abbrev != nullptr ? std::string("SIG") + abbrev : "signal " + std::to_string(signo);
}

std::string FormatSeconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g s", s);
  return buf;
}

void WriteAll(int fd, const std::string& data) {
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // a log write error must not stop the run
    done += static_cast<size_t>(n);
  }
}

void WriteLine(FILE* out, const std::string& line) {
  if (out == nullptr) return;
  std::fwrite(line.data(), 1, line.size(), out);
  std::fputc('\n', out);
  std::fflush(out);
}

void CloseFd(int* fd) {
  if (*fd >= 0) close(*fd);
  *fd = -1;
}

// Installs the signal handlers and the self-pipe for one Run(); restores the
// previous dispositions and signal mask on destruction.
class SignalScope {
 public:
  Status Install(bool handle_interrupts) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC | O_NONBLOCK) != 0) return Status::Io("self-pipe: " + Errno(errno));
    read_fd_ = fds[0];
    write_fd_ = fds[1];
    int expected = -1;
    if (!g_signal_pipe_write.compare_exchange_strong(expected, write_fd_)) {
      return Status::FailedPrecondition("another Supervisor is already running in this process");
    }
    claimed_ = true;
    std::vector<int> handled = {SIGCHLD};
    if (handle_interrupts) handled.insert(handled.end(), {SIGINT, SIGTERM});
    for (int signo : handled) {
      struct sigaction sa {};
      sa.sa_handler = OnSignal;
      sigemptyset(&sa.sa_mask);
      sa.sa_flags = SA_RESTART | (signo == SIGCHLD ? SA_NOCLDSTOP : 0);
      Saved saved{signo, {}};
      if (sigaction(signo, &sa, &saved.action) != 0) return Status::Internal("sigaction: " + Errno(errno));
      saved_.push_back(saved);
    }
    struct sigaction ignore {};
    ignore.sa_handler = SIG_IGN;  // a closed output must not kill the launcher
    sigemptyset(&ignore.sa_mask);
    Saved pipe_saved{SIGPIPE, {}};
    if (sigaction(SIGPIPE, &ignore, &pipe_saved.action) == 0) saved_.push_back(pipe_saved);
    sigset_t unblock;
    sigemptyset(&unblock);
    for (int signo : handled) sigaddset(&unblock, signo);
    mask_saved_ = pthread_sigmask(SIG_UNBLOCK, &unblock, &old_mask_) == 0;
    return Status::Ok();
  }

  ~SignalScope() {
    for (auto it = saved_.rbegin(); it != saved_.rend(); ++it) sigaction(it->signo, &it->action, nullptr);
    if (mask_saved_) pthread_sigmask(SIG_SETMASK, &old_mask_, nullptr);
    if (claimed_) g_signal_pipe_write.store(-1);
    CloseFd(&read_fd_);
    CloseFd(&write_fd_);
  }

  int read_fd() const { return read_fd_; }

 private:
  struct Saved {
    int signo;
    struct sigaction action;
  };
  int read_fd_ = -1;
  int write_fd_ = -1;
  bool claimed_ = false;
  std::vector<Saved> saved_;
  sigset_t old_mask_{};
  bool mask_saved_ = false;
};

// A child's output stream: the pipe's read end and the unterminated tail.
struct Stream {
  int fd = -1;
  std::string pending;
};

struct Child {
  enum class State { kWaiting, kRunning, kBackoff, kDone };
  const std::string& label() const { return spec->label.empty() ? spec->name : spec->label; }
  const ChildSpec* spec = nullptr;
  State state = State::kWaiting;
  pid_t pid = -1;
  Stream out, err;
  int restarts = 0;
  Clock::time_point restart_at;
  int log_fd = -1;
  std::string last_error_line;  // the last non-empty stderr line (or "<name>: failed: ..." line) since the last start
  bool ready = false;           // a service: its ready line came
  Clock::time_point ready_deadline;
};

// What a failed child said: its last stderr line without the "<name>: " and
// "failed: " prefixes of NodeMain's last word. Empty: it said nothing.
std::string Cause(const Child& c) {
  std::string cause = c.last_error_line;
  const std::string own = c.spec->name + ": ";
  if (cause.rfind(own, 0) == 0) cause.erase(0, own.size());
  if (cause.rfind("failed: ", 0) == 0) cause.erase(0, std::strlen("failed: "));
  return cause;
}

// The state of one Run(): the children, the timers and the outcome.
class RunLoop {
 public:
  RunLoop(const SupervisorOptions& options, const std::vector<ChildSpec>& specs, std::vector<pid_t>* spawned)
      : options_(options), spawned_(spawned) {
    children_.resize(specs.size());
    for (size_t i = 0; i < specs.size(); ++i) children_[i].spec = &specs[i];
  }

  ~RunLoop() {
    for (Child& c : children_) {
      CloseFd(&c.out.fd);
      CloseFd(&c.err.fd);
      CloseFd(&c.log_fd);
    }
  }

  Status Run() {
    NRMC_RETURN_IF_ERROR(OpenLogs());
    NRMC_RETURN_IF_ERROR(signals_.Install(options_.handle_interrupts));
    const Clock::time_point start = Clock::now();
    if (options_.timeout_s > 0) deadline_ = start + Seconds(options_.timeout_s);
    if (!children_.empty()) next_start_at_ = start + Seconds(children_[0].spec->start_delay_s);

    for (;;) {
      const Clock::time_point now = Clock::now();
      if (!stopping_ && deadline_ && now >= *deadline_) {
        BeginStop(Status::Internal("timed out after " + FormatSeconds(options_.timeout_s) + RunningSuffix()));
      }
      if (!stopping_) StartDue(now);
      if (!stopping_ && Finished()) BeginStop(Status::Ok());
      if (stopping_) {
        if (!services_stopped_ && !AnyRunning(false)) {
          if (!services_stop_at_) services_stop_at_ = now + Seconds(ServicesStopDelay());
          if (now >= *services_stop_at_) StopServices();
        }
        const bool waiting_for_services = !services_stopped_ && !AnyRunning(false);
        if (!killed_ && now >= stop_deadline_ && AnyRunning() && !waiting_for_services) {
          Announce("grace period of " + FormatSeconds(options_.stop_grace_s) + " over, killing " + RunningNames());
          KillAll();
        }
        if (!AnyRunning()) break;
      }
      PollOnce(TimeoutMs(Clock::now()));
      HandleSignals();
      ReapAll();
    }
    return result_;
  }

  int interrupted_by() const { return interrupted_by_; }

 private:
  static Clock::duration Seconds(double s) {
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
  }

  void Announce(const std::string& message) const { WriteLine(options_.out, "launcher: " + message); }

  Status OpenLogs() {
    if (options_.log_dir.empty()) return Status::Ok();
    std::error_code ec;
    std::filesystem::create_directories(options_.log_dir, ec);
    if (ec) return Status::Io("cannot create log directory " + options_.log_dir + ": " + ec.message());
    for (Child& c : children_) {
      const std::string path = options_.log_dir + "/" + c.spec->name + ".log";
      c.log_fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
      if (c.log_fd < 0) return Status::Io("cannot open log file " + path + ": " + Errno(errno));
    }
    return Status::Ok();
  }

  // --- starting -----------------------------------------------------------

  // The service started last whose ready line has not come yet, or null.
  const Child* AwaitedService() const {
    for (size_t i = 0; i < next_index_; ++i) {
      const Child& c = children_[i];
      if (c.spec->service && !c.spec->ready_line.empty() && !c.ready && c.state == Child::State::kRunning) return &c;
    }
    return nullptr;
  }

  void StartDue(Clock::time_point now) {
    if (const Child* s = AwaitedService(); s != nullptr && now >= s->ready_deadline)
      return BeginStop(Status::Internal(s->label() + " did not say \"" + s->spec->ready_line + "\" within " +
                                        FormatSeconds(s->spec->ready_timeout_s)));
    while (next_index_ < children_.size() && now >= next_start_at_ && AwaitedService() == nullptr) {
      Child& c = children_[next_index_++];
      const Status st = Spawn(&c);
      if (!st.ok()) return BeginStop(st);
      if (next_index_ < children_.size()) {
        next_start_at_ = now + Seconds(children_[next_index_].spec->start_delay_s);
      }
    }
    for (Child& c : children_) {
      if (c.state != Child::State::kBackoff || now < c.restart_at) continue;
      const Status st = Spawn(&c);
      if (!st.ok()) return BeginStop(st);
    }
  }

  // fork + execve one child with its output on two pipes.
  Status Spawn(Child* c) {
    const ChildSpec& spec = *c->spec;
    std::vector<std::string> env_strings;
    for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
      const std::string entry = *e;
      const std::string key = entry.substr(0, entry.find('='));
      const bool replaced = std::any_of(spec.env.begin(), spec.env.end(),
                                        [&](const auto& kv) { return kv.first == key; });
      if (!replaced) env_strings.push_back(entry);
    }
    for (const auto& [key, value] : spec.env) env_strings.push_back(key + "=" + value);
    std::vector<char*> envp, argv;
    for (std::string& s : env_strings) envp.push_back(s.data());
    envp.push_back(nullptr);
    std::vector<std::string> args = spec.argv;
    for (std::string& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);

    int out_pipe[2], err_pipe[2], exec_pipe[2];
    if (pipe2(out_pipe, O_CLOEXEC) != 0) return Status::Io("pipe: " + Errno(errno));
    if (pipe2(err_pipe, O_CLOEXEC) != 0) {
      const int e = errno;
      close(out_pipe[0]), close(out_pipe[1]);
      return Status::Io("pipe: " + Errno(e));
    }
    if (pipe2(exec_pipe, O_CLOEXEC) != 0) {
      const int e = errno;
      for (int fd : {out_pipe[0], out_pipe[1], err_pipe[0], err_pipe[1]}) close(fd);
      return Status::Io("pipe: " + Errno(e));
    }
    const pid_t parent = getpid();
    sigset_t all, old;
    sigfillset(&all);
    pthread_sigmask(SIG_SETMASK, &all, &old);
    const pid_t pid = fork();
    if (pid == 0) {
      // Child: async-signal-safe calls only.
      for (int signo : {SIGINT, SIGTERM, SIGCHLD, SIGPIPE, SIGQUIT, SIGHUP}) signal(signo, SIG_DFL);
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      // SIGKILL, not SIGTERM: a stopped child (SIGSTOP, a debugger) does not act on
      // SIGTERM until continued, and with the launcher gone nobody would continue it or
      // escalate; SIGKILL ends it in any state (docs/design.md, "Supervision").
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);  // the launcher died before prctl
      const int devnull = open("/dev/null", O_RDONLY);
      if (devnull >= 0) dup2(devnull, STDIN_FILENO);
      dup2(out_pipe[1], STDOUT_FILENO);
      dup2(err_pipe[1], STDERR_FILENO);
      execve(argv[0], argv.data(), envp.data());
      const int e = errno;
      (void)!write(exec_pipe[1], &e, sizeof e);
      _exit(127);
    }
    const int fork_errno = errno;
    pthread_sigmask(SIG_SETMASK, &old, nullptr);
    close(out_pipe[1]);
    close(err_pipe[1]);
    close(exec_pipe[1]);
    if (pid < 0) {
      for (int fd : {out_pipe[0], err_pipe[0], exec_pipe[0]}) close(fd);
      return Status::Io("cannot start " + c->label() + ": fork: " + Errno(fork_errno));
    }
    int exec_errno = 0;
    ssize_t n;
    do {
      n = read(exec_pipe[0], &exec_errno, sizeof exec_errno);
    } while (n < 0 && errno == EINTR);
    close(exec_pipe[0]);
    spawned_->push_back(pid);
    if (n > 0) {
      close(out_pipe[0]);
      close(err_pipe[0]);
      while (waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {
      }
      c->state = Child::State::kDone;
      return Status::NotFound("cannot start " + c->label() + ": execve " + spec.argv[0] + ": " + Errno(exec_errno));
    }
    for (int fd : {out_pipe[0], err_pipe[0]}) fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    c->out.fd = out_pipe[0];
    c->err.fd = err_pipe[0];
    c->pid = pid;
    c->state = Child::State::kRunning;
    c->last_error_line.clear();
    c->ready = false;
    c->ready_deadline = Clock::now() + Seconds(spec.ready_timeout_s);
    Announce("started " + c->label() + " (pid " + std::to_string(pid) + ")");
    return Status::Ok();
  }

  // --- output -------------------------------------------------------------

  void EmitLine(Child& c, const Stream& s, std::string line) const {
    if (!line.empty() && line.back() == '\r') line.pop_back();  // a terminal's "\r\n" (ssh -tt)
    // ssh -tt merges a remote node's stderr into stdout: its last word counts there too.
    const bool last_word = line.rfind(c.spec->name + ": failed: ", 0) == 0;
    if ((&s == &c.err && line.find_first_not_of(" \t") != std::string::npos) || last_word) c.last_error_line = line;
    if (c.spec->service && !c.ready && !c.spec->ready_line.empty() && line.find(c.spec->ready_line) != std::string::npos)
      c.ready = true;  // the children after it may start (StartDue)
    if (options_.echo_child_output && c.spec->echo) WriteLine(options_.out, "[" + c.label() + "] " + line);
    if (c.log_fd >= 0) WriteAll(c.log_fd, line + "\n");
    if (options_.on_line) options_.on_line(c.spec->name, line);
  }

  // Reads what is available (non-blocking); at EOF flushes the tail and closes.
  void ReadStream(Child& c, Stream* s) const {
    constexpr size_t kMaxLine = 64 * 1024;  // longer lines are split
    char buf[16384];
    while (s->fd >= 0) {
      const ssize_t n = read(s->fd, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
      if (n <= 0) {  // EOF or a read error: the stream is over
        FlushTail(c, s);
        CloseFd(&s->fd);
        return;
      }
      s->pending.append(buf, static_cast<size_t>(n));
      size_t begin = 0;
      for (size_t nl; (nl = s->pending.find('\n', begin)) != std::string::npos; begin = nl + 1) {
        EmitLine(c, *s, s->pending.substr(begin, nl - begin));
      }
      s->pending.erase(0, begin);
      while (s->pending.size() >= kMaxLine) {
        EmitLine(c, *s, s->pending.substr(0, kMaxLine));
        s->pending.erase(0, kMaxLine);
      }
    }
  }

  void FlushTail(Child& c, Stream* s) const {
    if (!s->pending.empty()) EmitLine(c, *s, s->pending);
    s->pending.clear();
  }

  void PollOnce(int timeout_ms) {
    std::vector<pollfd> fds;
    std::vector<std::pair<Child*, Stream*>> owners;
    fds.push_back({signals_.read_fd(), POLLIN, 0});
    owners.emplace_back(nullptr, nullptr);
    for (Child& c : children_) {
      for (Stream* s : {&c.out, &c.err}) {
        if (s->fd < 0) continue;
        fds.push_back({s->fd, POLLIN, 0});
        owners.emplace_back(&c, s);
      }
    }
    const int r = poll(fds.data(), fds.size(), timeout_ms);
    if (r < 0) {
      if (errno != EINTR) BeginStop(Status::Internal("poll: " + Errno(errno)));
      return;
    }
    for (size_t i = 1; i < fds.size(); ++i) {
      if (fds[i].revents != 0) ReadStream(*owners[i].first, owners[i].second);
    }
  }

  int TimeoutMs(Clock::time_point now) const {
    std::optional<Clock::time_point> next;
    auto consider = [&](Clock::time_point t) { next = next ? std::min(*next, t) : t; };
    if (!stopping_) {
      if (const Child* s = AwaitedService(); s != nullptr)
        consider(s->ready_deadline);  // its ready line wakes the poll
      else if (next_index_ < children_.size())
        consider(next_start_at_);
      for (const Child& c : children_) {
        if (c.state == Child::State::kBackoff) consider(c.restart_at);
      }
      if (deadline_) consider(*deadline_);
    } else if (!killed_) {
      consider(stop_deadline_);
      if (services_stop_at_ && !services_stopped_) consider(*services_stop_at_);
    }
    if (!next) return -1;
    if (*next <= now) return 0;
    const double ms = std::ceil(std::chrono::duration<double, std::milli>(*next - now).count());
    return static_cast<int>(std::min(ms, static_cast<double>(INT_MAX)));
  }

  // --- signals, exits, stopping --------------------------------------------

  void HandleSignals() {
    unsigned char bytes[64];
    ssize_t n;
    while ((n = read(signals_.read_fd(), bytes, sizeof bytes)) > 0 || (n < 0 && errno == EINTR)) {
      for (ssize_t i = 0; i < n; ++i) {
        const int signo = bytes[i];
        if (signo != SIGINT && signo != SIGTERM) continue;  // SIGCHLD: ReapAll runs after every wake-up
        if (!stopping_) {
          interrupted_by_ = signo;
          BeginStop(Status::Internal("interrupted by " + SignalName(signo)));
        } else if (!killed_ && AnyRunning()) {
          Announce("received " + SignalName(signo) + " again, killing " + RunningNames());
          KillAll();
        }
      }
    }
  }

  void ReapAll() {
    for (Child& c : children_) {
      if (c.state != Child::State::kRunning) continue;
      int status = 0;
      pid_t r;
      do {
        r = waitpid(c.pid, &status, WNOHANG);
      } while (r < 0 && errno == EINTR);
      if (r == 0) continue;
      if (r < 0) {  // reaped by someone else (e.g. SIGCHLD set to SIG_IGN elsewhere)
        OnExit(&c, std::nullopt, "lost (waitpid: " + Errno(errno) + ")");
      } else {
        OnExit(&c, status, DescribeWaitStatus(status));
      }
    }
  }

  void OnExit(Child* c, std::optional<int> status, const std::string& description) {
    ReadStream(*c, &c->out);
    ReadStream(*c, &c->err);
    FlushTail(*c, &c->out);
    FlushTail(*c, &c->err);
    CloseFd(&c->out.fd);  // a grandchild may hold the pipe open: do not wait for EOF
    CloseFd(&c->err.fd);
    c->state = Child::State::kDone;
    c->pid = -1;
    const std::string& name = c->label();
    Announce(name + " " + description);
    if (stopping_) return;
    if (c->spec->service) {
      std::string reason = name + " " + description + " during the run (the others need it)";
      if (!c->last_error_line.empty()) reason += "; its last stderr line: " + c->last_error_line;
      return BeginStop(Status::Internal(reason));
    }
    const bool succeeded = status && WIFEXITED(*status) && WEXITSTATUS(*status) == 0;
    if (succeeded) {
      if (c->spec->ends_run) {
        Announce(name + " finished: run complete");
        BeginStop(Status::Ok());
      }
      return;
    }
    if (c->spec->auxiliary) return;  // reported above; the run goes on without it
    const RestartPolicy& policy = c->spec->restart;
    const bool for_good = status && WIFEXITED(*status) &&
                       std::count(policy.final_exit_statuses.begin(), policy.final_exit_statuses.end(),
                                  WEXITSTATUS(*status)) > 0;
    if (!for_good && policy.when == RestartPolicy::When::kOnFailure && c->restarts < policy.max_restarts) {
      ++c->restarts;
      c->state = Child::State::kBackoff;
      c->restart_at = Clock::now() + Seconds(policy.backoff_s);
      Announce("restarting " + name + " (" + std::to_string(c->restarts) + "/" +
               std::to_string(policy.max_restarts) + ")");
      return;
    }
    if (for_good && policy.when == RestartPolicy::When::kOnFailure && c->restarts < policy.max_restarts) {
      Announce("not restarting " + name + ": exit status " + std::to_string(WEXITSTATUS(*status)) +
               " says the run cannot work");
    }
    // An exit's last stderr line is the child's last word; a signal's may be any line.
    const std::string cause = Cause(*c);
    const bool exited = status && WIFEXITED(*status);
    std::string reason = exited && !cause.empty() ? name + " failed: " + cause + "; " + description
                                                  : name + " " + description;
    if (c->restarts > 0) {
      reason += " after " + std::to_string(c->restarts) + (c->restarts == 1 ? " restart" : " restarts");
    }
    if (!exited && !c->last_error_line.empty()) reason += "; its last stderr line: " + c->last_error_line;
    BeginStop(Status::Internal(reason));
  }

  void BeginStop(Status reason) {
    if (stopping_) return;
    stopping_ = true;
    result_ = std::move(reason);
    if (options_.on_stopping) options_.on_stopping();
    for (Child& c : children_) {
      if (c.state == Child::State::kWaiting || c.state == Child::State::kBackoff) c.state = Child::State::kDone;
    }
    if (!result_.ok()) Announce("stopping: " + result_.message());
    if (AnyRunning(false)) Announce("stopping " + RunningNames(false));
    for (Child& c : children_) {
      if (c.state != Child::State::kRunning || c.spec->service) continue;
      kill(c.pid, SIGTERM);
      kill(c.pid, SIGCONT);  // a stopped child acts on the SIGTERM now, not after the grace period
    }
    stop_deadline_ = Clock::now() + Seconds(options_.stop_grace_s);
  }

  double ServicesStopDelay() const {
    double delay = 0;
    for (const Child& c : children_)
      if (c.spec->service && c.state == Child::State::kRunning) delay = std::max(delay, c.spec->stop_delay_s);
    return delay;
  }

  // The services, once every other child is gone (they need them to the end).
  void StopServices() {
    services_stopped_ = true;
    bool any = false;
    for (Child& c : children_) {
      if (c.state != Child::State::kRunning || !c.spec->service) continue;
      if (!any) Announce("stopping " + RunningNames());
      any = true;
      kill(c.pid, SIGTERM);
      kill(c.pid, SIGCONT);
    }
    if (any && !killed_) stop_deadline_ = Clock::now() + Seconds(options_.stop_grace_s);
  }

  void KillAll() {
    killed_ = true;
    for (Child& c : children_) {
      if (c.state == Child::State::kRunning) kill(c.pid, SIGKILL);
    }
  }

  // With services = false, the children other than the services.
  bool AnyRunning(bool services = true) const {
    return std::any_of(children_.begin(), children_.end(), [services](const Child& c) {
      return c.state == Child::State::kRunning && (services || !c.spec->service);
    });
  }

  // Every child started and none running or waiting for a restart.
  bool Finished() const {
    return next_index_ == children_.size() &&
           std::all_of(children_.begin(), children_.end(),
                       [](const Child& c) { return c.state == Child::State::kDone; });
  }

  std::string RunningNames(bool services = true) const {
    std::string names;
    for (const Child& c : children_) {
      if (c.state != Child::State::kRunning || (!services && c.spec->service)) continue;
      names += (names.empty() ? "" : ", ") + c.label();
    }
    return names;
  }

  std::string RunningSuffix() const {
    const std::string names = RunningNames();
    return names.empty() ? "" : " (still running: " + names + ")";
  }

  const SupervisorOptions& options_;
  std::vector<pid_t>* spawned_;
  std::vector<Child> children_;
  SignalScope signals_;
  size_t next_index_ = 0;  // the next child to start for the first time
  Clock::time_point next_start_at_;
  std::optional<Clock::time_point> deadline_;
  Clock::time_point stop_deadline_;
  bool stopping_ = false;
  bool services_stopped_ = false;
  std::optional<Clock::time_point> services_stop_at_;
  bool killed_ = false;
  Status result_;
  int interrupted_by_ = 0;
};

}  // namespace

std::string DescribeWaitStatus(int wait_status) {
  if (WIFEXITED(wait_status)) return "exited with status " + std::to_string(WEXITSTATUS(wait_status));
  if (WIFSIGNALED(wait_status)) {
    const int signo = WTERMSIG(wait_status);
    std::string s = "killed by signal " + std::to_string(signo) + " (" + strsignal(signo) + ")";
    if (WCOREDUMP(wait_status)) s += ", core dumped";
    return s;
  }
  return "changed state (wait status " + std::to_string(wait_status) + ")";
}

Supervisor::Supervisor(SupervisorOptions options) : options_(std::move(options)) {}

Supervisor::~Supervisor() = default;

Status Supervisor::Add(ChildSpec spec) {
  if (ran_) return Status::FailedPrecondition("Add after Run");
  if (spec.name.empty()) return Status::InvalidArgument("child without a name");
  if (spec.argv.empty() || spec.argv[0].empty()) {
    return Status::InvalidArgument("child " + spec.name + ": empty argv");
  }
  for (const ChildSpec& s : specs_) {
    if (s.name == spec.name) return Status::InvalidArgument("duplicate child name " + spec.name);
  }
  if (!(spec.start_delay_s >= 0) || !(spec.restart.backoff_s >= 0) || spec.restart.max_restarts < 0) {
    return Status::InvalidArgument("child " + spec.name + ": negative start delay, backoff or max_restarts");
  }
  for (const auto& kv : spec.env) {
    if (kv.first.empty() || kv.first.find('=') != std::string::npos) {
      return Status::InvalidArgument("child " + spec.name + ": bad environment variable name '" + kv.first + "'");
    }
  }
  specs_.push_back(std::move(spec));
  return Status::Ok();
}

Status Supervisor::Run() {
  if (ran_) return Status::FailedPrecondition("Supervisor::Run called twice");
  ran_ = true;
  interrupted_by_ = 0;
  RunLoop loop(options_, specs_, &spawned_pids_);
  const Status status = loop.Run();
  interrupted_by_ = loop.interrupted_by();
  return status;
}

void Supervisor::Announce(const std::string& message) const { WriteLine(options_.out, "launcher: " + message); }

}  // namespace nrmc::launcher
