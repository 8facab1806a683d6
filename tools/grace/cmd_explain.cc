// `grace explain-scores`: the scores a person gave to a scene, through the
// orchestrator's Explain (the autoencoder's c1 path): the most likely
// explanations.
#include <chrono>
#include <iostream>
#include <memory>
#include <optional>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/api/convert.h"
#include "common/core/explanation.h"
#include "common/core/schema.h"
#include "common/data/csv/csv.h"
#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"
#include "grace/v1/orchestrator.grpc.pb.h"
#include "tools/grace/client/cli_flags.h"
#include "tools/grace/client/scene_file.h"
#include "tools/grace/client/scene_flags.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

using nlohmann::json;

struct ExplainArgs {
  client::SceneFlags scene;
  std::string scores;
};

// --scores vacuum_cleaning=2,carry_drinks=4,... into the request.
Status AddHumanScores(const std::string& scores, grace::v1::ExplainScoresRequest* request) {
  const std::optional<bool> circle = client::SceneUsesCircle(request->scene());
  for (const std::string& pair : client::SplitList(scores, ',')) {
    if (pair.empty()) continue;
    const auto eq = pair.find('=');
    auto v = eq == std::string::npos ? std::nullopt : data::ParseDouble(pair.substr(eq + 1));
    if (!v) return InvalidArgument("--scores: '" + pair + "' is not action=score");
    auto action = core::ParseAction(pair.substr(0, eq), circle);
    if (!action.ok()) return InvalidArgument("--scores: " + action.status().message());
    auto* s = request->add_human_scores();
    s->set_action(api::ActionToProto(*action));
    s->set_score(*v);
  }
  return Status::Ok();
}

json ExplanationsJson(const grace::v1::ExplainScoresResponse& resp) {
  json out = {{"scene_id", resp.scene_id()}, {"autoencoder_model_id", resp.autoencoder_model_id()}};
  out["explanations"] = json::array();
  for (const auto& l : resp.explanations()) {
    const int c = l.category();
    if (c < 1 || c > core::kCategoryCount) continue;
    const auto& spec = core::Categories()[c - 1];
    const std::string pole = l.pole() == grace::v1::POLE_POSITIVE   ? std::string(spec.positive)
                             : l.pole() == grace::v1::POLE_NEGATIVE ? std::string(spec.negative)
                                                                    : "not mentioned";
    out["explanations"].push_back({{"category", spec.key}, {"pole", pole}, {"probability", l.probability()},
                                   {"value", l.value()}});
  }
  return out;
}

Status RunExplainCommand(ExplainArgs a) {
  GRACE_ASSIGN_OR_RETURN(const grace::v1::AssessRequest req, client::AssessRequestFromFlags(a.scene));
  grace::v1::ExplainScoresRequest er;
  *er.mutable_scene() = req.scene();
  GRACE_RETURN_IF_ERROR(AddHumanScores(a.scores, &er));
  GRACE_ASSIGN_OR_RETURN(const auto security, client::ResolveClientSecurity(a.scene.security, &a.scene.orchestrator));
  GRACE_ASSIGN_OR_RETURN(auto channel,
                         rpc::MakeChannel(a.scene.orchestrator, "grace.v1.OrchestratorService", security));
  auto stub = grace::v1::OrchestratorService::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(a.scene.deadline_ms));
  grace::v1::ExplainScoresResponse resp;
  const grpc::Status st = stub->Explain(&ctx, er, &resp);
  if (!st.ok()) return rpc::FromGrpc(st, "Explain at " + a.scene.orchestrator);
  const json out = ExplanationsJson(resp);
  if (a.scene.output == "json") {
    std::cout << out.dump(2) << "\n";
    return Status::Ok();
  }
  std::cout << fmt::format("scene {}: most likely explanations (autoencoder {})\n", resp.scene_id(),
                           resp.autoencoder_model_id());
  for (const auto& e : out["explanations"]) {
    std::cout << fmt::format("  {:<18} {:<14} p={:.3f}\n", e["category"].get<std::string>(),
                             e["pole"].get<std::string>(), e["probability"].get<double>());
  }
  return Status::Ok();
}

void RegisterExplain(CLI::App& root) {
  auto a = std::make_shared<ExplainArgs>();
  CLI::App* cmd = root.add_subcommand(
      "explain-scores", "Ask the orchestrator's Explain for scores a person gave to a scene (autoencoder c1 path)");
  client::AddOrchestratorFlag(cmd, a->scene.orchestrator);
  client::AddClientSecurityFlags(cmd, a->scene.security);
  cmd->add_option("--json", a->scene.json_in, "Read the scene from this JSON file")->check(CLI::ExistingFile);
  cmd->add_option("--features", a->scene.features, "The 29 feature values, comma-separated");
  cmd->add_option("--feature", a->scene.feature_pairs, "One feature as name=value; repeat")->take_all();
  cmd->add_option("--robot", a->scene.robot, "pepper, nao or pr2");
  cmd->add_option("--scene-id", a->scene.scene_id, "Scene id")->capture_default_str();
  cmd->add_option("--scores", a->scores, "The person's scores: vacuum_cleaning=2,carry_drinks=4,... (every action)")
      ->required();
  cmd->add_option("--deadline-ms", a->scene.deadline_ms, "Call deadline")->capture_default_str();
  cmd->add_option("--output,-o", a->scene.output, "text or json")->check(CLI::IsMember({"text", "json"}))->capture_default_str();
  cmd->callback([a] { client::RunReportingFailure([&] { return RunExplainCommand(*a); }); });
}

}  // namespace

static CommandGroup kGroup("explain-scores", RegisterExplain);

}  // namespace grace::cli
