#include "tools/grace/client/cli_flags.h"

#include <iostream>

#include "tools/grace/command.h"

namespace grace::client {

void AddOrchestratorFlag(CLI::App* cmd, std::string& target) {
  target = kDefaultOrchestrator;
  cmd->add_option("--orchestrator", target, "Orchestrator address (host:port, list or dns:///name)")
      ->envname("GRACE_ORCHESTRATOR")
      ->capture_default_str();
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
