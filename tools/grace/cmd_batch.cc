// `grace batch`: every scene of a file through the orchestrator, one JSONL
// record per scene, resumable. Talks to the orchestrator's gRPC API only,
// like any other client.
#include <fstream>
#include <iostream>
#include <memory>
#include <unordered_set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "tools/grace/client/batch_runner.h"
#include "tools/grace/client/cli_flags.h"
#include "tools/grace/client/scene_file.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

struct BatchArgs {
  std::string in, out, orchestrator, only, summary_json;
  int concurrency = 4, batch_size = 64, deadline_ms = 30000, max_attempts = 5, limit = 0;
  bool no_explanations = false, quiet = false, allow_changed_input = false;
  client::ClientSecurity security;
};

Status RunBatchCommand(BatchArgs a) {
  GRACE_ASSIGN_OR_RETURN(const auto security, client::ResolveClientSecurity(a.security, &a.orchestrator));
  GRACE_ASSIGN_OR_RETURN(client::SceneFile file, client::ReadSceneFile(a.in));
  std::vector<grace::v1::AssessRequest> requests = std::move(file.requests);
  std::vector<client::RejectedScene> rejected = std::move(file.rejected);
  if (!a.only.empty()) {
    auto ids = client::ReadSceneIds(a.only);
    if (!ids.ok()) return ids.status().WithContext("--only");
    const std::unordered_set<std::string> keep(ids->begin(), ids->end());
    std::erase_if(requests, [&](const auto& r) { return !keep.count(r.scene().scene_id()); });
    std::erase_if(rejected, [&](const auto& r) { return !keep.count(r.scene_id); });
  }
  if (a.no_explanations) {
    for (auto& r : requests) r.clear_explanation();
  }
  if (a.limit > 0 && static_cast<int>(requests.size()) > a.limit) requests.resize(static_cast<size_t>(a.limit));
  std::cerr << fmt::format("{}: {} rows, {} distinct scenes ({} duplicate rows merged){}\n", a.in, file.rows,
                           file.rows - file.duplicates, file.duplicates,
                           requests.size() != static_cast<size_t>(file.rows - file.duplicates)
                               ? fmt::format(", {} selected", requests.size())
                               : "");
  client::BatchOptions o;
  o.orchestrator = a.orchestrator;
  o.security = security;
  o.out_path = a.out;
  o.concurrency = a.concurrency;
  o.batch_size = a.batch_size;
  o.deadline_ms = a.deadline_ms;
  o.max_attempts = a.max_attempts;
  o.progress = !a.quiet;
  if (!rejected.empty()) {
    std::cerr << fmt::format("{}: {} scenes cannot be sent (error records), e.g. {}\n", a.in, rejected.size(),
                             rejected.front().message);
  }
  GRACE_RETURN_IF_ERROR(client::CheckInputUnchanged(a.in, a.out, a.allow_changed_input));
  GRACE_ASSIGN_OR_RETURN(const client::BatchSummary summary, client::RunBatch(requests, o, rejected));
  std::cout << summary.ToText();
  std::cout << "records: " << a.out << "\n";
  if (!a.summary_json.empty()) {
    std::ofstream(a.summary_json) << summary.ToJson().dump(2) << "\n";
  }
  if (summary.failed > 0) {
    std::cerr << fmt::format("error: {} scenes failed (error records in {}; run again to retry them)\n",
                             summary.failed, a.out);
    ExitCode() = 2;
  }
  return Status::Ok();
}

void RegisterBatch(CLI::App& root) {
  auto args = std::make_shared<BatchArgs>();
  CLI::App* cmd = root.add_subcommand(
      "batch", "Score every scene of a file through the orchestrator; one JSONL record per scene (resumable)");
  cmd->add_option("--in", args->in,
                  "Scenes: MANNERS-DB CSV (one row per annotator), the project's CSV/JSONL, or JSONL scenes")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Output JSONL (appended; scenes already answered are skipped)")->required();
  client::AddOrchestratorFlag(cmd, args->orchestrator);
  client::AddClientSecurityFlags(cmd, args->security);
  cmd->add_option("--concurrency", args->concurrency, "Calls in flight")->check(CLI::Range(1, 256))->capture_default_str();
  cmd->add_option("--batch-size", args->batch_size, "Scenes per AssessBatch call (1 = unary Assess)")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--deadline-ms", args->deadline_ms, "Deadline of each call")->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_option("--max-attempts", args->max_attempts, "Attempts per scene on transient errors (UNAVAILABLE, ...)")
      ->check(CLI::Range(1, 20))
      ->capture_default_str();
  cmd->add_option("--only", args->only,
                  "Only scenes whose id is listed in this file (CSV with stamp_id/scene_id/Stamp, or one id per line)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--limit", args->limit, "At most this many scenes (0 = all)");
  cmd->add_flag("--no-explanations", args->no_explanations, "Drop explanations from the input");
  cmd->add_flag("--allow-changed-input", args->allow_changed_input,
                "Resume even though --in changed since --out was started (refused otherwise)");
  cmd->add_option("--summary-json", args->summary_json, "Also write the summary as JSON here");
  cmd->add_flag("--quiet", args->quiet, "No progress bar");
  cmd->callback([args] { client::RunReportingFailure([&] { return RunBatchCommand(*args); }); });
}

}  // namespace

static CommandGroup kGroup("batch", RegisterBatch);

}  // namespace grace::cli
