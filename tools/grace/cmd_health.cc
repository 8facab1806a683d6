// `grace health`: a client for the standard gRPC health checking protocol,
// for container HEALTHCHECKs (Debian ships no grpc_health_probe), launchers
// and operators. Exit code 0 = SERVING, 1 = NOT_SERVING (or unknown
// service), 2 = unreachable or bad address.
#include <chrono>
#include <iostream>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include "common/rpc/channel.h"
#include "common/rpc/health.h"
#include "tools/grace/client/cli_flags.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

struct HealthOptions {
  std::string addr = "127.0.0.1:7100";
  std::string service;  // "" = the server as a whole
  int timeout_ms = 2000;
  int wait_ms = 0;
  bool quiet = false;
  // Health needs no token, but a TLS server needs --tls-ca, and an mTLS one a
  // client certificate.
  client::ClientSecurity security;
};

// A listen address ("0.0.0.0:7101", "[::]:7101", ":7101") names every
// interface; to check it from inside the same host or container, dial
// loopback on that port instead.
std::string DialableAddress(const std::string& addr) {
  const auto colon = addr.rfind(':');
  if (colon == std::string::npos) return addr;
  const std::string host = addr.substr(0, colon);
  if (host.empty() || host == "0.0.0.0" || host == "[::]" || host == "::") {
    return "127.0.0.1" + addr.substr(colon);
  }
  return addr;
}

std::string_view StateName(rpc::HealthState s) {
  switch (s) {
    case rpc::HealthState::kServing: return "SERVING";
    case rpc::HealthState::kNotServing: return "NOT_SERVING";
    case rpc::HealthState::kServiceUnknown: return "SERVICE_UNKNOWN";
    case rpc::HealthState::kUnknown: break;
  }
  return "UNKNOWN";
}

int RunHealth(const HealthOptions& o) {
  const std::string addr = DialableAddress(o.addr);
  auto target = rpc::ResolveTarget(addr);
  if (!target.ok()) {
    std::cerr << "grace health: --addr " << o.addr << ": " << target.status().message() << "\n";
    return 2;
  }
  std::string unused_orchestrator;
  auto security = client::ResolveClientSecurity(o.security, &unused_orchestrator);
  if (!security.ok()) {
    std::cerr << "grace health: " << security.status().message() << "\n";
    return 2;
  }
  auto credentials = rpc::MakeChannelCredentials(*security);
  if (!credentials.ok()) {
    std::cerr << "grace health: " << credentials.status().message() << "\n";
    return 2;
  }
  grpc::ChannelArguments args;
  rpc::AddChannelSecurityArgs(*security, &args);
  auto channel = grpc::CreateCustomChannel(*target, *credentials, args);
  // One check, or (--wait-ms) poll until SERVING: the last answer decides.
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(o.wait_ms);
  StatusOr<rpc::HealthState> state = rpc::CheckHealth(channel, o.service, std::chrono::milliseconds(o.timeout_ms));
  while (!(state.ok() && *state == rpc::HealthState::kServing) && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    state = rpc::CheckHealth(channel, o.service, std::chrono::milliseconds(o.timeout_ms));
  }
  if (!state.ok()) {
    if (!o.quiet) std::cerr << "grace health: " << addr << ": " << state.status().message() << "\n";
    return 2;
  }
  if (!o.quiet) std::cout << addr << (o.service.empty() ? "" : " " + o.service) << ": " << StateName(*state) << "\n";
  return *state == rpc::HealthState::kServing ? 0 : 1;
}

void RegisterHealthCommands(CLI::App& root) {
  auto opts = std::make_shared<HealthOptions>();
  CLI::App* cmd = root.add_subcommand(
      "health", "Check a service with the gRPC health protocol (exit 0 SERVING, 1 NOT_SERVING, 2 unreachable)");
  cmd->add_option("--addr", opts->addr,
                  "Service address host:port; a wildcard host (0.0.0.0, [::]) is dialled on 127.0.0.1. "
                  "Defaults to GRACE_LISTEN, so a container HEALTHCHECK follows the service's own setting")
      ->envname("GRACE_LISTEN")
      ->capture_default_str();
  cmd->add_option("--service", opts->service, "Health service name to check (default: the whole server)");
  cmd->add_option("--timeout-ms", opts->timeout_ms, "Deadline of the Check call")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--wait-ms", opts->wait_ms, "Poll until SERVING for up to this long (0 = one check)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("-q,--quiet", opts->quiet, "Print nothing; the exit code tells");
  client::AddClientSecurityFlags(cmd, opts->security);
  cmd->callback([opts] { ExitCode() = RunHealth(*opts); });
}

CommandGroup kHealthGroup("health", RegisterHealthCommands);

}  // namespace
}  // namespace grace::cli
