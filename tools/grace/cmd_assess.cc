// `grace assess`: one scene through the orchestrator's Assess, the answer
// printed as text or JSON.
#include <chrono>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"
#include "grace/v1/orchestrator.grpc.pb.h"
#include "tools/grace/client/cli_flags.h"
#include "tools/grace/client/records.h"
#include "tools/grace/client/scene_flags.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

Status RunAssessCommand(client::SceneFlags a) {
  GRACE_ASSIGN_OR_RETURN(const grace::v1::AssessRequest req, client::AssessRequestFromFlags(a));
  GRACE_ASSIGN_OR_RETURN(const auto security, client::ResolveClientSecurity(a.security, &a.orchestrator));
  GRACE_ASSIGN_OR_RETURN(auto channel, rpc::MakeChannel(a.orchestrator, "grace.v1.OrchestratorService", security));
  auto stub = grace::v1::OrchestratorService::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(a.deadline_ms));
  grace::v1::AssessResponse resp;
  const grpc::Status st = stub->Assess(&ctx, req, &resp);
  if (!st.ok()) return rpc::FromGrpc(st, "Assess at " + a.orchestrator);
  if (a.output == "json") {
    std::cout << client::ResponseToRecord(resp).dump(2) << "\n";
  } else {
    std::cout << client::FormatResponse(resp);
  }
  return Status::Ok();
}

void RegisterAssess(CLI::App& root) {
  auto a = std::make_shared<client::SceneFlags>();
  CLI::App* cmd = root.add_subcommand("assess", "Assess one scene through the orchestrator and print the answer");
  client::AddOrchestratorFlag(cmd, a->orchestrator);
  client::AddClientSecurityFlags(cmd, a->security);
  cmd->add_option("--json", a->json_in,
                  "Read the request from this JSON file ({\"scene_id\",\"robot\",\"features\",\"labels\"|"
                  "\"explanation_text\"} or the proto JSON of an AssessRequest)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--from", a->from, "Take the scene --scene-id (default: the first) from this scene file (CSV/JSONL)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--features", a->features, "The 29 feature values, comma-separated, MANNERS-DB column order");
  cmd->add_option("--feature", a->feature_pairs, "One feature as name=value (column name or snake_case key); repeat")
      ->take_all();
  cmd->add_option("--robot", a->robot, "pepper, nao or pr2 (MANNERS-DB+ scenes)");
  cmd->add_option("--scene-id", a->scene_id, "Scene id echoed in the answer")->capture_default_str();
  cmd->add_option("--explanation-text", a->text, "A person's free-text explanation (labelled by the llm service)");
  cmd->add_option("--labels", a->labels,
                  "Explanation labels, e.g. robot_proximity=close,safety=-1 (values -1/0/+1 or pole names)");
  cmd->add_option("--action", a->actions, "Only these actions (key, e.g. vacuum_cleaning); repeat");
  cmd->add_option("--deadline-ms", a->deadline_ms, "Call deadline")->capture_default_str();
  cmd->add_option("--output,-o", a->output, "text or json")->check(CLI::IsMember({"text", "json"}))->capture_default_str();
  cmd->callback([a] { client::RunReportingFailure([&] { return RunAssessCommand(*a); }); });
}

}  // namespace

static CommandGroup kGroup("assess", RegisterAssess);

}  // namespace grace::cli
