#include "tools/grace/client/process.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <sched.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/rpc/health.h"

namespace grace::client {
namespace {

using Clock = std::chrono::steady_clock;

// fork + exec with output to log_file. In the child only async-signal-safe
// calls happen between fork and exec.
StatusOr<pid_t> Spawn(const std::vector<std::string>& argv, const std::string& log_file, bool detach,
                      const std::vector<int>& cpus) {
  if (argv.empty()) return InvalidArgument("empty command");
  cpu_set_t cpu_set;  // built here: the child only makes the system call
  CPU_ZERO(&cpu_set);
  for (int cpu : cpus) CPU_SET(cpu, &cpu_set);
  std::vector<char*> cargv;
  for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  int log_fd = -1;
  if (!log_file.empty()) {
    log_fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (log_fd < 0) return NotFound("cannot open log file " + log_file + ": " + std::strerror(errno));
  }
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    if (log_fd >= 0) ::close(log_fd);
    return Internal(std::string("fork failed: ") + std::strerror(errno));
  }
  if (pid == 0) {
    // The launcher may block signals for its own signal thread; a service
    // must start with a clean mask and default handlers.
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    signal(SIGPIPE, SIG_DFL);
    if (detach) {
      setsid();
    } else {
      // Own process group so a terminal's Ctrl-C reaches only the launcher,
      // which then stops the services in order; die with the launcher.
      setpgid(0, 0);
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (getppid() != parent) _exit(127);
    }
    if (log_fd >= 0) {
      dup2(log_fd, STDOUT_FILENO);
      dup2(log_fd, STDERR_FILENO);
    }
    if (!cpus.empty() && sched_setaffinity(0, sizeof cpu_set, &cpu_set) != 0) {
      const char msg[] = "cannot bind to the CPUs asked for\n";
      (void)!write(STDERR_FILENO, msg, sizeof msg - 1);
      _exit(127);
    }
    int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, STDIN_FILENO);
    execv(cargv[0], cargv.data());
    const char msg[] = "exec failed\n";
    (void)!write(STDERR_FILENO, msg, sizeof msg - 1);
    _exit(127);
  }
  if (log_fd >= 0) ::close(log_fd);
  return pid;
}

}  // namespace

std::string TailOfFile(const std::string& path, int lines) {
  std::ifstream in(path);
  if (!in) return "(no log at " + path + ")";
  std::deque<std::string> last;
  std::string line;
  while (std::getline(in, line)) {
    last.push_back(line);
    if (static_cast<int>(last.size()) > lines) last.pop_front();
  }
  std::string out;
  for (const auto& l : last) out += "    " + l + "\n";
  return out;
}

StatusOr<std::unique_ptr<ServiceProcess>> ServiceProcess::Start(ProcessSpec spec) {
  std::error_code ec;
  if (!std::filesystem::exists(spec.binary, ec)) {
    return NotFound(spec.name + ": binary " + spec.binary + " does not exist (not built yet?)");
  }
  std::filesystem::remove(spec.port_file, ec);
  std::vector<std::string> argv{spec.binary};
  argv.insert(argv.end(), spec.args.begin(), spec.args.end());
  argv.push_back("--port-file");
  argv.push_back(spec.port_file);
  GRACE_ASSIGN_OR_RETURN(const pid_t pid, Spawn(argv, spec.log_file, spec.detach, spec.cpus));
  auto proc = std::unique_ptr<ServiceProcess>(new ServiceProcess(spec.name, pid, 0, 0, true));
  proc->log_file_ = spec.log_file;
  const auto deadline = Clock::now() + spec.ready_timeout;
  auto fail = [&](const std::string& why) -> Status {
    proc->Kill();
    return Unavailable(spec.name + " (" + spec.binary + ") " + why + "; log " + spec.log_file + ":\n" +
                       TailOfFile(spec.log_file));
  };
  // 1. The port file appears once both ports are bound.
  for (;;) {
    if (!proc->Running()) return fail("exited with status " + std::to_string(proc->exit_status_) + " while starting");
    std::ifstream in(spec.port_file);
    if (in) {
      auto j = nlohmann::json::parse(in, nullptr, false);
      if (!j.is_discarded() && j.contains("grpc") && j.contains("metrics")) {
        proc->grpc_port_ = j["grpc"].get<int>();
        proc->metrics_port_ = j["metrics"].get<int>();
        break;
      }
    }
    if (Clock::now() > deadline) return fail("wrote no port file " + spec.port_file + " in time");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // 2. Health SERVING once the model is loaded.
  if (spec.wait_serving) {
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      const auto step = std::min(left, std::chrono::milliseconds(1000));
      if (step.count() <= 0) return fail("did not become SERVING in time");
      Status st = rpc::WaitUntilServing(proc->address(), step, spec.health_security);
      if (st.ok()) break;
      if (!proc->Running()) {
        return fail("exited with status " + std::to_string(proc->exit_status_) + " before SERVING");
      }
    }
  }
  return proc;
}

ServiceProcess::ServiceProcess(std::string name, pid_t pid, int grpc_port, int metrics_port, bool owned)
    : name_(std::move(name)), pid_(pid), grpc_port_(grpc_port), metrics_port_(metrics_port), owned_(owned) {}

ServiceProcess::~ServiceProcess() {
  if (owned_ && !disowned_ && Running()) Kill();
}

bool ServiceProcess::Running() {
  if (exited_ || pid_ <= 0) return false;
  if (owned_) {
    int status = 0;
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      exited_ = true;
      exit_status_ = status;
      return false;
    }
    return r == 0;
  }
  return ::kill(pid_, 0) == 0;
}

void ServiceProcess::Signal(int sig) {
  if (Running()) ::kill(pid_, sig);
}

bool ServiceProcess::WaitExit(std::chrono::milliseconds timeout, int* exit_status) {
  const auto end = Clock::now() + timeout;
  while (Running()) {
    if (Clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (exit_status) *exit_status = owned_ ? exit_status_ : -1;
  return true;
}

int ServiceProcess::Terminate(std::chrono::milliseconds grace) {
  Signal(SIGTERM);
  int status = 0;
  if (!WaitExit(grace, &status)) {
    Kill();
    status = exit_status_;
  }
  return owned_ ? status : -1;
}

void ServiceProcess::Kill() {
  if (!Running()) return;
  ::kill(pid_, SIGKILL);
  WaitExit(std::chrono::milliseconds(5000));
}

StatusOr<int> RunCommand(const std::vector<std::string>& argv, const std::string& log_file) {
  GRACE_ASSIGN_OR_RETURN(const pid_t pid, Spawn(argv, log_file, false, {}));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return Internal("waitpid failed");
  }
  if (WIFSIGNALED(status)) return Internal(argv[0] + " was killed by signal " + std::to_string(WTERMSIG(status)));
  return WEXITSTATUS(status);
}

int64_t ResidentBytes(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) {
      std::istringstream ss(line.substr(6));
      int64_t kb = 0;
      ss >> kb;
      return kb * 1024;
    }
  }
  return 0;
}

int ThreadCount(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("Threads:", 0) == 0) return std::stoi(line.substr(8));
  }
  return -1;
}

std::map<std::string, int> ThreadsByName(pid_t pid) {
  std::map<std::string, int> by_name;
  std::error_code ec;
  for (auto it = std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec);
       !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
    std::ifstream comm(it->path() / "comm");
    std::string name;
    // A thread that ended between the listing and the read has no name.
    if (std::getline(comm, name)) ++by_name[name];
  }
  return by_name;
}

bool IsGrpcPoolThread(const std::string& name) {
  return name.rfind("default-execu", 0) == 0 || name.rfind("event_engine", 0) == 0;
}

int OwnThreadCount(pid_t pid) {
  const auto by_name = ThreadsByName(pid);
  if (by_name.empty()) return -1;
  int own = 0;
  for (const auto& [name, n] : by_name) {
    if (!IsGrpcPoolThread(name)) own += n;
  }
  return own;
}

std::string DescribeThreads(const std::map<std::string, int>& by_name) {
  std::string out;
  for (const auto& [name, n] : by_name) out += (out.empty() ? "" : ", ") + name + " x" + std::to_string(n);
  return out;
}

StatusOr<std::string> HttpGet(const std::string& url, std::chrono::milliseconds timeout) {
  // A plain HTTP/1.0 GET over a socket: enough for a loopback /metrics page,
  // and no HTTP library whose compiled form must match its header.
  const std::string prefix = "http://";
  if (url.rfind(prefix, 0) != 0) return InvalidArgument("not an http:// URL: " + url);
  const auto slash = url.find('/', prefix.size());
  const std::string host_port = url.substr(prefix.size(), slash - prefix.size());
  const std::string path = slash == std::string::npos ? "/" : url.substr(slash);
  const auto colon = host_port.rfind(':');
  if (colon == std::string::npos) return InvalidArgument("no port in " + url);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(std::stoi(host_port.substr(colon + 1))));
  std::string host = host_port.substr(0, colon);
  if (host == "localhost") host = "127.0.0.1";
  if (inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1) return InvalidArgument("not an IPv4 host in " + url);
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return Internal("socket failed");
  timeval tv{static_cast<time_t>(timeout.count() / 1000), static_cast<suseconds_t>((timeout.count() % 1000) * 1000)};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return Unavailable("GET " + url + ": connection refused");
  }
  const std::string req = "GET " + path + " HTTP/1.0\r\nHost: " + host_port + "\r\nConnection: close\r\n\r\n";
  if (::send(fd, req.data(), req.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(req.size())) {
    ::close(fd);
    return Unavailable("GET " + url + ": send failed");
  }
  std::string resp;
  char buf[16384];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    resp.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  const auto body = resp.find("\r\n\r\n");
  if (resp.rfind("HTTP/1.", 0) != 0 || body == std::string::npos) return Unavailable("GET " + url + ": no HTTP answer");
  const std::string status_line = resp.substr(0, resp.find("\r\n"));
  if (status_line.find(" 200") == std::string::npos) return Unavailable("GET " + url + ": " + status_line);
  return resp.substr(body + 4);
}

double SumMetric(const std::string& text, const std::string& name, const std::vector<std::string>& filters) {
  double sum = 0;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line.rfind(name, 0) != 0) continue;
    const char next = line.size() > name.size() ? line[name.size()] : '\0';
    if (next != '{' && next != ' ') continue;
    bool match = true;
    for (const auto& f : filters) match = match && line.find(f) != std::string::npos;
    if (!match) continue;
    const auto space = line.rfind(' ');
    try {
      sum += std::stod(line.substr(space + 1));
    } catch (...) {
    }
  }
  return sum;
}

}  // namespace grace::client
