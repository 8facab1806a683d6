// Pieces every client command of `grace` shares (cmd_assess.cc,
// cmd_batch.cc, cmd_bench.cc, cmd_explain.cc, cmd_up.cc): the
// --orchestrator flag, how a failure is reported, list splitting.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/core/status.h"

namespace grace::client {

inline constexpr const char* kDefaultOrchestrator = "127.0.0.1:7100";

// --orchestrator (GRACE_ORCHESTRATOR), default kDefaultOrchestrator.
void AddOrchestratorFlag(CLI::App* cmd, std::string& target);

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
