#include "common/rpc/server.h"

#include <absl/synchronization/mutex.h>

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/impl/server_builder_option.h>
#include <grpcpp/impl/server_builder_plugin.h>
#include <grpcpp/support/server_interceptor.h>
#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "common/rpc/grpc_status.h"
#include "common/rpc/handover_reactor.h"
#include "common/rpc/request_id.h"

namespace grace::rpc {
namespace {

using grpc::experimental::InterceptionHookPoints;

// Counts every call by method and final status, so handlers stay free of
// metrics code, and logs each failed call once with its x-request-id (the
// client's, or the one the handler sends back in its initial metadata).
class RpcMetricsInterceptor : public grpc::experimental::Interceptor {
 public:
  RpcMetricsInterceptor(grpc::experimental::ServerRpcInfo* info, Metrics* metrics)
      : metrics_(metrics), start_(std::chrono::steady_clock::now()) {
    std::string_view full = info->method();
    const auto slash = full.rfind('/');
    method_ = std::string(slash == std::string_view::npos ? full : full.substr(slash + 1));
    // Hand-overs (tsan_handover.h): gRPC intercepts a call's batches only
    // after creating the interceptor, and destroys it with the call once
    // every batch is done. Of the hook points used here, the received
    // initial metadata is intercepted before the handler runs, and the
    // initial metadata and the status are sent with a write or the Finish,
    // which the reactor API orders after the handler and after every
    // write's completion: those hand the interceptor on. Every Intercept
    // takes it at entry, before it can even ask which hook point it is at
    // (a virtual call on gRPC's batch, built on the thread that started
    // it): a finished batch is intercepted again where it completes, after
    // the hooks that started it. At other hook points (reads, writes, which
    // may be intercepted concurrently) Intercept touches no member and
    // hands nothing on.
    tsan::HandOver(this, tsan::Edge::kStart);
  }
  ~RpcMetricsInterceptor() override { tsan::TakeOver(this, tsan::Edge::kStart); }

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    tsan::TakeOver(this, tsan::Edge::kStart);
    const bool ours = methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_INITIAL_METADATA) ||
                      methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_INITIAL_METADATA) ||
                      methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS);
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_INITIAL_METADATA)) {
      ReadRequestId(methods->GetRecvInitialMetadata());
    }
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_INITIAL_METADATA)) {
      if (auto* sent = methods->GetSendInitialMetadata()) {
        if (auto it = sent->find(kRequestIdHeader); it != sent->end()) request_id_ = it->second;
      }
    }
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      const grpc::Status status = methods->GetSendStatus();
      metrics_->ObserveRpc(method_, status.error_code(), seconds);
      LogCall(status, seconds);
    }
    if (ours) tsan::HandOver(this, tsan::Edge::kStart);
    methods->Proceed();
  }

 private:
  void ReadRequestId(std::multimap<grpc::string_ref, grpc::string_ref>* received) {
    if (received == nullptr) return;
    const auto it = received->find(kRequestIdHeader);
    if (it == received->end()) return;
    const std::string_view id(it->second.data(), it->second.size());
    if (IsValidRequestId(id)) request_id_.assign(id);
  }

  // Faults of the service or its backends are warnings; the caller's own
  // mistakes, refusals (overload, a drain), cancellations and deadlines,
  // and answered calls, are debug lines (a client that sends bad input
  // would otherwise fill the log; the drain logs once that it started).
  void LogCall(const grpc::Status& status, double seconds) const {
    const auto code = status.error_code();
    const bool drain_refusal =
        code == grpc::StatusCode::UNAVAILABLE && std::string_view(status.error_message()).starts_with(kDrainRefusalPrefix);
    const bool fault = !drain_refusal && (code == grpc::StatusCode::UNKNOWN || code == grpc::StatusCode::INTERNAL ||
                                          code == grpc::StatusCode::DATA_LOSS || code == grpc::StatusCode::UNAVAILABLE ||
                                          code == grpc::StatusCode::FAILED_PRECONDITION ||
                                          code == grpc::StatusCode::UNIMPLEMENTED);
    const auto level = fault ? spdlog::level::warn : spdlog::level::debug;
    if (!spdlog::should_log(level)) return;
    const ScopedRequestId mark(request_id_);
    if (status.ok()) {
      spdlog::debug("{} answered after {:.1f} ms", method_, seconds * 1000);
    } else {
      spdlog::log(level, "{} failed after {:.1f} ms: {} {}", method_, seconds * 1000,
                  GrpcCodeName(static_cast<int>(code)), status.error_message());
    }
  }

  Metrics* metrics_;
  std::string method_;
  std::string request_id_;
  std::chrono::steady_clock::time_point start_;
};

class RpcMetricsFactory : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit RpcMetricsFactory(Metrics* metrics) : metrics_(metrics) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override {
    return new RpcMetricsInterceptor(info, metrics_);
  }

 private:
  Metrics* metrics_;
};

// grpc++_reflection registers its plugin for every server of the process at
// static initialisation; --reflection=false takes it out of this builder.
class WithoutReflection : public grpc::ServerBuilderOption {
 public:
  void UpdateArguments(grpc::ChannelArguments*) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    std::erase_if(*plugins, [](const auto& plugin) { return plugin->name() == "proto_server_reflection"; });
  }
};

// "[req ID] " while the logging thread works on a call with an id.
class RequestIdFlag : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg&, const std::tm&, spdlog::memory_buf_t& dest) override {
    const std::string_view id = CurrentRequestId();
    if (id.empty()) return;
    dest.append(std::string_view("[req "));
    dest.append(id);
    dest.append(std::string_view("] "));
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<RequestIdFlag>(); }
};

sigset_t ServerSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
  return set;
}

void WritePortFile(const std::string& path, int grpc_port, int metrics_port) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << "{\"grpc\":" << grpc_port << ",\"metrics\":" << metrics_port << ",\"pid\":" << getpid() << "}\n";
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) spdlog::error("cannot write port file {}: {}", path, ec.message());
}

}  // namespace

void AddServerFlags(CLI::App& app, ServerOptions& o, int default_port, int default_metrics_port) {
  // Loopback unless told otherwise: compose and Kubernetes give 0.0.0.0
  // explicitly where a container must be reachable.
  o.listen = "127.0.0.1:" + std::to_string(default_port);
  o.metrics_listen = "127.0.0.1:" + std::to_string(default_metrics_port);
  app.add_option("--listen", o.listen, "gRPC address host:port (port 0 = any free port; 0.0.0.0 = every interface)")
      ->envname("GRACE_LISTEN")
      ->capture_default_str();
  app.add_option("--metrics-listen", o.metrics_listen, "Prometheus /metrics address host:port")
      ->envname("GRACE_METRICS_LISTEN")
      ->capture_default_str();
  app.add_option("--port-file", o.port_file,
                 "Write the bound ports as JSON {\"grpc\":P,\"metrics\":Q} to this file once serving")
      ->envname("GRACE_PORT_FILE");
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error")
      ->envname("GRACE_LOG_LEVEL")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--shutdown-grace-ms", o.shutdown_grace_ms,
                 "On SIGTERM, how long in-flight calls may take to finish")
      ->envname("GRACE_SHUTDOWN_GRACE_MS")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  AddServerSecurityFlags(app, o.security);
  AddLimitFlags(app, o.limits);
}

void BlockServerSignals() {
  sigset_t set = ServerSignals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

void SetupLogging(const std::string& service, const std::string& level) {
  auto logger = spdlog::stderr_color_mt(service);
  // %* is the request id of the call the logging thread works on (request_id.h).
  auto formatter = std::make_unique<spdlog::pattern_formatter>();
  formatter->add_flag<RequestIdFlag>('*').set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ " + service + " [%t] %*%v");
  logger->set_formatter(std::move(formatter));
  logger->set_level(spdlog::level::from_str(level));
  spdlog::set_default_logger(logger);
}

Server::Server(std::string service, ServerOptions options)
    : service_(std::move(service)), options_(std::move(options)), metrics_(std::make_unique<Metrics>(service_)),
      inflight_(options_.limits.max_inflight) {}

Server::~Server() {
  if (server_) {
    server_->Shutdown(std::chrono::system_clock::now());
    server_->Wait();
    // Every handler has finished: its work is this thread's (TSan).
    for (grpc::Service* s : services_) TakeOverAfterShutdown(s);
  }
}

void Server::AddService(grpc::Service* service) { services_.push_back(service); }

Status Server::Start() {
  // Debian's Abseil is built without NDEBUG, so every absl::Mutex that gRPC
  // takes also updates a lock-order graph for deadlock reports (a few % of
  // each service's CPU under load). Lock order is not ours to check here.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  // Health checks stay open (the auth processor lets them through without
  // credentials); everything else follows --auth-tokens.
  GRACE_ASSIGN_OR_RETURN(std::shared_ptr<grpc::ServerCredentials> credentials,
                         MakeServerCredentials(options_.security, metrics_.get()));
  grpc::ServerBuilder builder;
  if (!options_.security.reflection) builder.SetOption(std::make_unique<WithoutReflection>());
  builder.AddListeningPort(options_.listen, credentials, &grpc_port_);
  // gRPC enables SO_REUSEPORT by default: a second process on the same port
  // would then share traffic silently instead of failing to start.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  ApplyLimits(builder, options_.limits);
  for (grpc::Service* s : services_) builder.RegisterService(s);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<RpcMetricsFactory>(metrics_.get()));
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  // gRPC calls no handler before BuildAndStart: the services' state built
  // on this thread is theirs from the first handler on (handover_reactor.h).
  for (grpc::Service* s : services_) HandOverToHandlers(s);
  server_ = builder.BuildAndStart();
  if (!server_ || grpc_port_ == 0) {
    return Unavailable("cannot listen on --listen " + options_.listen + " (address in use or invalid)");
  }
  metrics_port_ = metrics_->Serve(options_.metrics_listen);
  if (metrics_port_ == 0) {
    return Unavailable("cannot listen on --metrics-listen " + options_.metrics_listen);
  }
  SetServing(false);
  if (!options_.port_file.empty()) WritePortFile(options_.port_file, grpc_port_, metrics_port_);
  const ServerSecurityOptions& sec = options_.security;
  spdlog::info("{} serving gRPC on port {} (--listen {}, {}{}{}), metrics on port {} (--metrics-listen {})", service_,
               grpc_port_, options_.listen,
               !sec.tls() ? "plaintext" : sec.tls_client_ca.empty() ? "TLS" : "mutual TLS",
               sec.auth_tokens.empty() ? "" : ", bearer tokens / certificate names from --auth-tokens",
               sec.reflection ? ", reflection on" : ", reflection off", metrics_port_, options_.metrics_listen);
  return Status::Ok();
}

void Server::SetServing(bool serving) {
  if (!server_) return;
  auto* health = server_->GetHealthCheckService();
  if (health == nullptr) return;
  health->SetServingStatus(serving);
  spdlog::info("health: {}", serving ? "SERVING" : "NOT_SERVING");
}

void Server::RequestShutdown() { shutdown_requested_ = true; }

void Server::Wait() {
  const sigset_t set = ServerSignals();
  const timespec tick{0, 100 * 1000 * 1000};
  while (!shutdown_requested_) {
    const int sig = sigtimedwait(&set, nullptr, &tick);
    if (sig == SIGHUP) {
      spdlog::info("SIGHUP: reloading");
      if (reload_) reload_();
    } else if (sig == SIGTERM || sig == SIGINT) {
      spdlog::info("{}: draining in-flight calls (up to {} ms)", sig == SIGTERM ? "SIGTERM" : "SIGINT",
                   options_.shutdown_grace_ms);
      break;
    }
  }
  Drain();
}

void Server::Drain() {
  if (!server_) return;
  SetServing(false);
  // Refuse first (UNAVAILABLE, limits.h), shut down once the calls in
  // flight are done and no new one has come for kQuiet: gRPC's Shutdown
  // would cancel the calls not yet matched to a handler. A client that
  // keeps calling cannot hold the drain past kMaxRefusing; Shutdown then
  // gives the calls in flight what is left of the grace.
  constexpr auto kQuiet = std::chrono::milliseconds(100);
  constexpr auto kMaxRefusing = std::chrono::milliseconds(2000);
  const auto now = std::chrono::steady_clock::now();
  const auto end = now + std::chrono::milliseconds(options_.shutdown_grace_ms);
  inflight_.StartDraining();
  if (!inflight_.WaitQuiet(kQuiet, std::min(end, now + kMaxRefusing))) {
    spdlog::info("drain: {} calls in flight, calls still arriving; shutting down the server (they get what is left "
                 "of --shutdown-grace-ms {})",
                 inflight_.in_flight(), options_.shutdown_grace_ms);
  }
  server_->Shutdown(std::chrono::system_clock::now() +
                    std::max(std::chrono::steady_clock::duration::zero(), end - std::chrono::steady_clock::now()));
  server_->Wait();
  server_.reset();
  for (grpc::Service* s : services_) TakeOverAfterShutdown(s);  // see ~Server
  spdlog::info("{} stopped", service_);
}

}  // namespace grace::rpc
