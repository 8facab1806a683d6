// Pieces every client command of `grace` shares (cmd_assess.cc,
// cmd_batch.cc, cmd_bench.cc, cmd_explain.cc, cmd_health.cc, cmd_up.cc):
// the --orchestrator flag, the channel security flags or a stack file, how
// a failure is reported, list splitting.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/core/status.h"
#include "common/rpc/transport_security.h"

namespace grace::client {

inline constexpr const char* kDefaultOrchestrator = "127.0.0.1:7100";

// --orchestrator (GRACE_ORCHESTRATOR), default kDefaultOrchestrator.
void AddOrchestratorFlag(CLI::App* cmd, std::string& target);

// How a client command reaches a TLS stack: the channel flags, or the
// stack file `grace up --tls` writes (DIR/stack.json with tls_ca,
// tls_client_cert, tls_client_key, token_file and orchestrator).
struct ClientSecurity {
  rpc::ChannelSecurityOptions channel{};
  std::string stack_file{};
};

// --tls-ca, --tls-client-cert, --tls-client-key, --token-file,
// --tls-server-name (GRACE_* variables) and the stack file option, named
// `stack_option` ("--stack,--stack-file"; bench has its own --stack).
void AddClientSecurityFlags(CLI::App* cmd, ClientSecurity& security,
                            const std::string& stack_option = "--stack,--stack-file");

// The channel options: the flags given, the stack file's entries for the
// ones not given. With a stack file and *orchestrator still the default
// (may be null), *orchestrator becomes the stack's orchestrator address.
StatusOr<rpc::ChannelSecurityOptions> ResolveClientSecurity(const ClientSecurity& security, std::string* orchestrator);

// Prints "error: ..." and sets the command's exit code (1 unless given).
void ReportFailure(const Status& status, int exit_code = 1);

// Runs a command's action: a failed Status is reported (exit code 1).
template <typename Fn>
void RunReportingFailure(Fn&& action) {
  if (Status s = action(); !s.ok()) ReportFailure(s);
}

// "a, b,c" -> {"a", "b", "c"}: spaces dropped, empty items kept.
std::vector<std::string> SplitList(const std::string& text, char separator);

}  // namespace grace::client
