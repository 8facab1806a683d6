// Starts a service binary as a child process with --port-file, waits until it
// has bound its ports and reports SERVING on the gRPC health protocol, and
// stops it (SIGTERM with a grace period, or SIGKILL). Used by `grace up`,
// `grace bench --stack` and the integration tests.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/rpc/transport_security.h"

namespace grace::client {

struct ProcessSpec {
  std::string name;                // "gate", "gate-2", ... for messages and file names
  std::string binary;              // path to the executable
  std::vector<std::string> args;   // without --port-file (added)
  std::string port_file;           // where the service writes {"grpc","metrics","pid"}
  std::string log_file;            // stdout and stderr go here
  // Detached processes get their own session and outlive the launcher;
  // attached ones die with it (PR_SET_PDEATHSIG).
  bool detach = false;
  bool wait_serving = true;        // wait for health SERVING, not only the port file
  // How the health check reaches a TLS service (CA and, for mTLS, a client
  // certificate; health needs no token).
  rpc::ChannelSecurityOptions health_security{};
  std::chrono::milliseconds ready_timeout{60000};
  // CPUs the process (and every thread it starts) may run on; empty: those
  // of the launcher (client/cpu_affinity.h says why a bench sets them).
  std::vector<int> cpus;
};

class ServiceProcess {
 public:
  // Starts the process and waits until it is ready. A process that exits
  // first, or a timeout, is an error quoting the end of its log.
  static StatusOr<std::unique_ptr<ServiceProcess>> Start(ProcessSpec spec);
  // Adopts a running process (from a state file).
  ServiceProcess(std::string name, pid_t pid, int grpc_port, int metrics_port, bool owned);
  ~ServiceProcess();  // kills an owned, still running process
  ServiceProcess(const ServiceProcess&) = delete;
  ServiceProcess& operator=(const ServiceProcess&) = delete;

  const std::string& name() const { return name_; }
  pid_t pid() const { return pid_; }
  int grpc_port() const { return grpc_port_; }
  int metrics_port() const { return metrics_port_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(grpc_port_); }
  std::string metrics_url() const { return "http://127.0.0.1:" + std::to_string(metrics_port_) + "/metrics"; }
  const std::string& log_file() const { return log_file_; }

  bool Running();
  // SIGTERM, then wait up to `grace`; SIGKILL if still running. Returns the
  // exit status (as waitpid reports it, or -1 for a process we did not start).
  int Terminate(std::chrono::milliseconds grace = std::chrono::milliseconds(15000));
  void Kill();
  void Signal(int sig);
  // Leaves the process running when this object goes away (detach).
  void Disown() { disowned_ = true; }
  // Waits up to timeout for exit; true if it exited. Sets *exit_status when
  // the process is our child.
  bool WaitExit(std::chrono::milliseconds timeout, int* exit_status = nullptr);

 private:
  std::string name_;
  pid_t pid_ = -1;
  int grpc_port_ = 0;
  int metrics_port_ = 0;
  bool owned_ = true;  // our child: waitpid works
  bool exited_ = false;
  bool disowned_ = false;
  int exit_status_ = 0;
  std::string log_file_;
};

// Runs a command to completion (stdout/stderr to log_file, or inherited when
// empty). Returns its exit code; a signal is an error.
StatusOr<int> RunCommand(const std::vector<std::string>& argv, const std::string& log_file = "");

// The last `lines` lines of a file, for error messages.
std::string TailOfFile(const std::string& path, int lines = 15);

// Resident set size of a process in bytes (/proc/PID/status VmRSS), 0 if gone.
int64_t ResidentBytes(pid_t pid);
// Threads of a process (/proc/PID/status Threads), -1 if gone.
int ThreadCount(pid_t pid);

// A process's threads counted by name (/proc/PID/task/*/comm, which the
// kernel cuts at 15 characters); empty if gone.
std::map<std::string, int> ThreadsByName(pid_t pid);
// True for the threads of gRPC's own pools (its executor,
// "default-executor", and its event engine's): they grow on demand and are
// retired, or not, on gRPC's own schedule, so a count taken at one moment is
// no baseline for them (a CI run saw one more executor thread 10 s after a
// call than before it).
bool IsGrpcPoolThread(const std::string& name);
// The threads of a process that are not in gRPC's pools: the project's own
// (worker pools, cache, reload, signal threads) and gRPC's fixed ones; -1 if
// gone. A call that leaves a thread behind shows here.
int OwnThreadCount(pid_t pid);
// "default-execu x4, grace-worker x2, ..." for failure messages.
std::string DescribeThreads(const std::map<std::string, int>& by_name);

// HTTP GET of a loopback URL ("http://127.0.0.1:P/metrics"), for metrics.
StatusOr<std::string> HttpGet(const std::string& url, std::chrono::milliseconds timeout = std::chrono::milliseconds(3000));

// Sum of every sample of a Prometheus metric whose labels contain all of
// `label_filters` ("method=\"Classify\""), from /metrics text.
double SumMetric(const std::string& metrics_text, const std::string& name,
                 const std::vector<std::string>& label_filters = {});

}  // namespace grace::client
