#include "tools/grace/client/cli_flags.h"

#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "tools/grace/command.h"

namespace grace::client {

void AddOrchestratorFlag(CLI::App* cmd, std::string& target) {
  target = kDefaultOrchestrator;
  cmd->add_option("--orchestrator", target, "Orchestrator address (host:port, list or dns:///name)")
      ->envname("GRACE_ORCHESTRATOR")
      ->capture_default_str();
}

void AddClientSecurityFlags(CLI::App* cmd, ClientSecurity& security, const std::string& stack_option) {
  rpc::AddChannelSecurityFlags(*cmd, security.channel);
  cmd->add_option(stack_option, security.stack_file,
                  "Stack file of `grace up --tls` (DIR/stack.json): CA, client certificate, token and orchestrator "
                  "address, for every flag not given")
      ->envname("GRACE_STACK_FILE");
}

StatusOr<rpc::ChannelSecurityOptions> ResolveClientSecurity(const ClientSecurity& security, std::string* orchestrator) {
  rpc::ChannelSecurityOptions out = security.channel;
  if (security.stack_file.empty()) return out;
  std::ifstream in(security.stack_file);
  if (!in) return NotFound("cannot read the stack file " + security.stack_file + " (--stack)");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return InvalidArgument("--stack " + security.stack_file + " is not JSON");
  auto fill = [&](std::string& field, const char* key) -> Status {
    if (!field.empty() || !j.contains(key)) return Status::Ok();
    if (!j[key].is_string()) return InvalidArgument("--stack " + security.stack_file + ": '" + key + "' is not a string");
    field = j[key].get<std::string>();
    return Status::Ok();
  };
  GRACE_RETURN_IF_ERROR(fill(out.tls_ca, "tls_ca"));
  GRACE_RETURN_IF_ERROR(fill(out.tls_client_cert, "tls_client_cert"));
  GRACE_RETURN_IF_ERROR(fill(out.tls_client_key, "tls_client_key"));
  GRACE_RETURN_IF_ERROR(fill(out.token_file, "token_file"));
  if (orchestrator != nullptr && *orchestrator == kDefaultOrchestrator && j.contains("orchestrator") &&
      j["orchestrator"].is_string()) {
    *orchestrator = j["orchestrator"].get<std::string>();
  }
  return out;
}

void ReportFailure(const Status& status, int exit_code) {
  std::cerr << "error: " << status.ToString() << "\n";
  cli::ExitCode() = exit_code;
}

std::vector<std::string> SplitList(const std::string& text, char separator) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : text) {
    if (c == separator) {
      out.push_back(cur);
      cur.clear();
    } else if (c != ' ') {
      cur += c;
    }
  }
  if (!cur.empty() || !out.empty()) out.push_back(cur);
  return out;
}

}  // namespace grace::client
