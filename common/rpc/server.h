// Server bootstrap shared by the four services: gRPC server with health
// checking and reflection, Prometheus metrics on their own port, RPC metrics
// for every method, TLS / mTLS / bearer tokens (transport_security.h),
// standard flags with GRACE_* environment fallbacks, graceful shutdown on
// SIGTERM/SIGINT and a reload hook on SIGHUP. Both ports bind to loopback
// unless an address is given, so a binary started by hand is not reachable
// from the network by accident.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include "common/core/status.h"
#include "common/rpc/limits.h"
#include "common/rpc/metrics.h"
#include "common/rpc/transport_security.h"

namespace grace::rpc {

struct ServerOptions {
  std::string listen;          // host:port for gRPC; port 0 picks a free one
  std::string metrics_listen;  // host:port for /metrics; port 0 picks a free one
  std::string port_file;       // if set, {"grpc":P,"metrics":Q} is written here once bound
  std::string log_level = "info";
  int shutdown_grace_ms = 10000;  // in-flight calls get this long to finish
  ServerSecurityOptions security{};  // plaintext, no authentication, reflection on by default
  ServerLimits limits;               // common/rpc/limits.h
};

// Adds --listen, --metrics-listen (both 127.0.0.1:<default> unless given),
// --port-file, --log-level, --shutdown-grace-ms, the security flags
// (AddServerSecurityFlags) and the limit flags (AddLimitFlags), each with a
// GRACE_<FLAG> environment fallback.
void AddServerFlags(CLI::App& app, ServerOptions& options, int default_port, int default_metrics_port);

// Blocks SIGTERM, SIGINT and SIGHUP in the calling thread and every thread it
// starts later, so that Server::Wait's signal thread receives them. Call first
// thing in main, before any library starts threads.
void BlockServerSignals();

// spdlog default logger "<service>" at the given level.
void SetupLogging(const std::string& service, const std::string& level);

class Server {
 public:
  Server(std::string service, ServerOptions options);
  ~Server();

  Metrics& metrics() { return *metrics_; }
  const ServerLimits& limits() const { return options_.limits; }
  // --max-inflight, for the adapters to take a token per call.
  InflightLimiter& inflight() { return inflight_; }
  CallLimits call_limits() { return {&inflight_, options_.limits.max_batch_items}; }
  // Services must outlive the server.
  void AddService(grpc::Service* service);
  // Called on SIGHUP from the signal thread (reload a model without
  // dropping calls).
  void OnReload(std::function<void()> reload) { reload_ = std::move(reload); }

  // Binds both ports, starts serving, writes the port file. Health starts
  // NOT_SERVING until SetServing(true).
  Status Start();
  void SetServing(bool serving);
  int grpc_port() const { return grpc_port_; }
  int metrics_port() const { return metrics_port_; }

  // Blocks until SIGTERM/SIGINT (or RequestShutdown), then drains: health goes
  // NOT_SERVING, new calls are refused, in-flight calls get shutdown_grace_ms.
  void Wait();
  void RequestShutdown();

 private:
  void Drain();

  std::string service_;
  ServerOptions options_;
  std::unique_ptr<Metrics> metrics_;
  InflightLimiter inflight_;
  std::vector<grpc::Service*> services_;
  std::unique_ptr<grpc::Server> server_;
  std::function<void()> reload_;
  int grpc_port_ = 0;
  int metrics_port_ = 0;
  std::atomic<bool> shutdown_requested_{false};
};

}  // namespace grace::rpc
