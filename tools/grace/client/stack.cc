#include "tools/grace/client/stack.h"

#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "common/security/stack_credentials.h"

namespace grace::client {
namespace fs = std::filesystem;

std::string DefaultBinDir() {
  if (const char* env = std::getenv("GRACE_BIN_DIR"); env && *env) return env;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    // build/tools/grace -> build
    const fs::path build = self.parent_path().parent_path();
    if (fs::exists(build / "services", ec)) return build.string();
  }
  return "build";
}

std::string ServiceBinary(const std::string& bin_dir, std::string_view service) {
  const std::string s(service);
  return (fs::path(bin_dir) / "services" / s / ("grace-" + std::string(s))).string();
}

namespace {

struct ServiceDefaults {
  std::string_view service;  // directory and --help name
  int port;
  int metrics_port;
};
constexpr ServiceDefaults kOrchestrator{"orchestrator", 7100, 9100};
constexpr ServiceDefaults kGate{"gate", 7101, 9101};
constexpr ServiceDefaults kLlm{"llm", 7102, 9102};
constexpr ServiceDefaults kAutoencoder{"autoencoder", 7103, 9103};

StatusOr<std::unique_ptr<ServiceProcess>> StartOne(const StackOptions& o, const ServiceDefaults& d, int replica,
                                                  std::vector<std::string> args) {
  const std::string name = replica == 0 ? std::string(d.service) : fmt::format("{}-{}", d.service, replica + 1);
  const bool fixed = o.fixed_ports && replica == 0;
  ProcessSpec spec;
  spec.name = name;
  spec.binary = ServiceBinary(o.bin_dir, d.service);
  spec.args = {"--listen",
               fmt::format("127.0.0.1:{}", fixed ? d.port : 0),
               "--metrics-listen",
               fmt::format("127.0.0.1:{}", fixed ? d.metrics_port : 0),
               "--log-level",
               o.log_level};
  if (!o.credentials_dir.empty()) {
    // Every hop is mutual TLS: each service presents its own certificate,
    // requires one signed by the stack's CA, and checks the token table.
    const security::StackCredentialPaths paths = security::StackPaths(o.credentials_dir);
    const std::string service(d.service);
    spec.args.insert(spec.args.end(), {"--tls-cert", paths.Cert(service), "--tls-key", paths.Key(service),
                                       "--tls-client-ca", paths.ca, "--auth-tokens", paths.tokens});
    spec.health_security = {.tls_ca = paths.ca, .tls_client_cert = paths.client_cert, .tls_client_key = paths.client_key};
  }
  spec.args.insert(spec.args.end(), args.begin(), args.end());
  spec.port_file = (fs::path(o.work_dir) / (name + ".port.json")).string();
  spec.log_file = (fs::path(o.work_dir) / (name + ".log")).string();
  spec.detach = o.detach;
  spec.ready_timeout = o.ready_timeout;
  spec.cpus = o.cpus;
  spdlog::debug("starting {}: {} {}", name, spec.binary, fmt::join(spec.args, " "));
  return ServiceProcess::Start(std::move(spec));
}

}  // namespace

std::string AddressList(const std::vector<std::unique_ptr<ServiceProcess>>& replicas) {
  std::string out;
  for (const auto& r : replicas) out += (out.empty() ? "" : ",") + r->address();
  return out;
}

StatusOr<std::unique_ptr<Stack>> Stack::Start(const StackOptions& o) {
  std::error_code ec;
  fs::create_directories(o.work_dir, ec);
  if (ec) return Internal("cannot create " + o.work_dir + ": " + ec.message());
  if (o.gate_model.empty()) return InvalidArgument("no gate model (--gate-model)");
  if (o.autoencoder_model.empty()) return InvalidArgument("no autoencoder model (--autoencoder-model)");
  auto stack = std::unique_ptr<Stack>(new Stack());
  stack->credentials_dir_ = o.credentials_dir;
  // The backends load their models in parallel: start all, then wait. Each
  // Start already waits for SERVING, so start them one after another but
  // the slow ones (model loads) overlap little; the sets are small.
  auto add = [&](std::vector<std::unique_ptr<ServiceProcess>>& set, const ServiceDefaults& d, int replicas,
                 const std::vector<std::string>& args) -> Status {
    for (int i = 0; i < replicas; ++i) {
      GRACE_ASSIGN_OR_RETURN(auto process, StartOne(o, d, i, args));
      set.push_back(std::move(process));
    }
    return Status::Ok();
  };
  Status st = add(stack->gates_, kGate, o.gate_replicas, {"--model", o.gate_model});
  if (st.ok()) st = add(stack->llms_, kLlm, o.llm_replicas, o.llm_args);
  if (st.ok()) st = add(stack->autoencoders_, kAutoencoder, o.autoencoder_replicas, {"--model", o.autoencoder_model});
  if (st.ok()) {
    std::vector<std::string> args{"--gate", AddressList(stack->gates_), "--llm", AddressList(stack->llms_),
                                  "--autoencoder", AddressList(stack->autoencoders_)};
    if (!o.credentials_dir.empty()) {
      // The orchestrator's certificate names grace-orchestrator, the one
      // identity the backends' token table grants `internal`.
      const security::StackCredentialPaths paths = security::StackPaths(o.credentials_dir);
      args.insert(args.end(), {"--tls-ca", paths.ca, "--tls-client-cert", paths.Cert("orchestrator"),
                               "--tls-client-key", paths.Key("orchestrator")});
    }
    args.insert(args.end(), o.orchestrator_args.begin(), o.orchestrator_args.end());
    auto p = StartOne(o, kOrchestrator, 0, args);
    if (p.ok()) {
      stack->orchestrator_ = std::move(*p);
    } else {
      st = p.status();
    }
  }
  if (!st.ok()) {
    stack->Stop(std::chrono::milliseconds(3000));
    return st;
  }
  return stack;
}

std::vector<ServiceProcess*> Stack::All() {
  std::vector<ServiceProcess*> out;
  if (orchestrator_) out.push_back(orchestrator_.get());
  for (auto* set : {&gates_, &llms_, &autoencoders_}) {
    for (auto& p : *set) out.push_back(p.get());
  }
  return out;
}

void Stack::Stop(std::chrono::milliseconds grace) {
  if (released_) return;
  if (orchestrator_) orchestrator_->Terminate(grace);
  for (auto* set : {&gates_, &llms_, &autoencoders_}) {
    for (auto& p : *set) p->Signal(SIGTERM);
  }
  for (auto* set : {&gates_, &llms_, &autoencoders_}) {
    for (auto& p : *set) p->Terminate(grace);
  }
}

void Stack::Release() {
  released_ = true;
  for (auto* p : All()) p->Disown();
}

Stack::~Stack() { Stop(); }

nlohmann::json Stack::State() const {
  nlohmann::json services = nlohmann::json::array();
  auto add = [&](const ServiceProcess& p) {
    services.push_back({{"name", p.name()},
                        {"pid", p.pid()},
                        {"grpc", p.grpc_port()},
                        {"metrics", p.metrics_port()},
                        {"log", p.log_file()}});
  };
  if (orchestrator_) add(*orchestrator_);
  for (auto* set : {&gates_, &llms_, &autoencoders_}) {
    for (const auto& p : *set) add(*p);
  }
  nlohmann::json state = {{"services", services}};
  if (orchestrator_) state["orchestrator"] = orchestrator_->address();
  if (!credentials_dir_.empty()) {
    const security::StackCredentialPaths paths = security::StackPaths(credentials_dir_);
    state["tls_ca"] = paths.ca;
    state["tls_client_cert"] = paths.client_cert;
    state["tls_client_key"] = paths.client_key;
    state["token_file"] = paths.client_token;
    state["admin_token_file"] = paths.admin_token;
  }
  return state;
}

rpc::ChannelSecurityOptions Stack::ClientSecurity() const {
  if (credentials_dir_.empty()) return {};
  const security::StackCredentialPaths paths = security::StackPaths(credentials_dir_);
  return {.tls_ca = paths.ca, .tls_client_cert = paths.client_cert, .tls_client_key = paths.client_key,
          .token_file = paths.client_token};
}

Status Stack::WriteStateFile(const std::string& path) const {
  std::ofstream out(path, std::ios::trunc);
  if (!out) return Internal("cannot write state file " + path);
  out << State().dump(2) << "\n";
  return Status::Ok();
}

StatusOr<std::unique_ptr<Stack>> Stack::FromStateFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFound("no stack state file " + path + " (was `grace up --detach` run with this --dir?)");
  auto j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.contains("services")) return InvalidArgument(path + " is not a stack state file");
  auto stack = std::unique_ptr<Stack>(new Stack());
  for (const auto& s : j["services"]) {
    const std::string name = s["name"];
    auto p = std::make_unique<ServiceProcess>(name, s["pid"].get<int>(), s["grpc"].get<int>(),
                                              s["metrics"].get<int>(), /*owned=*/false);
    if (name == "orchestrator") {
      stack->orchestrator_ = std::move(p);
    } else if (name.rfind("gate", 0) == 0) {
      stack->gates_.push_back(std::move(p));
    } else if (name.rfind("llm", 0) == 0) {
      stack->llms_.push_back(std::move(p));
    } else {
      stack->autoencoders_.push_back(std::move(p));
    }
  }
  return stack;
}

std::string Stack::Describe() const {
  std::string out;
  auto line = [&](const ServiceProcess& p) {
    out += fmt::format("  {:<14} grpc {:<16} metrics {}  (pid {})\n", p.name(), p.address(), p.metrics_url(), p.pid());
  };
  if (orchestrator_) line(*orchestrator_);
  for (auto* set : {&gates_, &llms_, &autoencoders_}) {
    for (const auto& p : *set) line(*p);
  }
  return out;
}

}  // namespace grace::client
