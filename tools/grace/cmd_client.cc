// Client commands of `grace`: batch, assess, explain, up, down and
// bench assess. They talk to the orchestrator over its gRPC API only, like any
// other client would.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <thread>
#include <unordered_set>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "common/api/convert.h"
#include "common/core/explanation.h"
#include "common/core/schema.h"
#include "common/data/csv/csv.h"
#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"
#include "common/rpc/health.h"
#include "grace/v1/orchestrator.grpc.pb.h"
#include "tools/grace/client/artifacts.h"
#include "tools/grace/client/batch_runner.h"
#include "tools/grace/client/load_generator.h"
#include "tools/grace/client/process.h"
#include "tools/grace/client/records.h"
#include "tools/grace/client/scene_file.h"
#include "tools/grace/client/stack.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kDefaultOrchestrator = "127.0.0.1:7100";

int Fail(const Status& st, int code = 1) {
  std::cerr << "error: " << st.ToString() << "\n";
  ExitCode() = code;
  return code;
}

void AddOrchestratorFlag(CLI::App* cmd, std::string& target) {
  target = kDefaultOrchestrator;
  cmd->add_option("--orchestrator", target, "Orchestrator address (host:port, list or dns:///name)")
      ->envname("GRACE_ORCHESTRATOR")
      ->capture_default_str();
}

// ---------------------------------------------------------------- batch

struct BatchArgs {
  std::string in, out, orchestrator, only, summary_json;
  int concurrency = 4, batch_size = 64, deadline_ms = 30000, max_attempts = 5, limit = 0;
  bool no_explanations = false, quiet = false;
};

void RunBatchCommand(const BatchArgs& a) {
  auto file = client::ReadSceneFile(a.in);
  if (!file.ok()) {
    Fail(file.status());
    return;
  }
  std::vector<grace::v1::AssessRequest> requests = std::move(file->requests);
  if (!a.only.empty()) {
    auto ids = client::ReadSceneIds(a.only);
    if (!ids.ok()) {
      Fail(ids.status().WithContext("--only"));
      return;
    }
    const std::unordered_set<std::string> keep(ids->begin(), ids->end());
    std::erase_if(requests, [&](const auto& r) { return !keep.count(r.scene().scene_id()); });
  }
  if (a.no_explanations) {
    for (auto& r : requests) r.clear_explanation();
  }
  if (a.limit > 0 && static_cast<int>(requests.size()) > a.limit) requests.resize(static_cast<size_t>(a.limit));
  std::cerr << fmt::format("{}: {} rows, {} distinct scenes ({} duplicate rows merged){}\n", a.in, file->rows,
                           file->rows - file->duplicates, file->duplicates,
                           requests.size() != static_cast<size_t>(file->rows - file->duplicates)
                               ? fmt::format(", {} selected", requests.size())
                               : "");
  client::BatchOptions o;
  o.orchestrator = a.orchestrator;
  o.out_path = a.out;
  o.concurrency = a.concurrency;
  o.batch_size = a.batch_size;
  o.deadline_ms = a.deadline_ms;
  o.max_attempts = a.max_attempts;
  o.progress = !a.quiet;
  auto summary = client::RunBatch(requests, o);
  if (!summary.ok()) {
    Fail(summary.status());
    return;
  }
  std::cout << summary->ToText();
  std::cout << "records: " << a.out << "\n";
  if (!a.summary_json.empty()) {
    std::ofstream(a.summary_json) << summary->ToJson().dump(2) << "\n";
  }
  if (summary->failed > 0) {
    std::cerr << fmt::format("error: {} scenes failed (error records in {}; run again to retry them)\n",
                             summary->failed, a.out);
    ExitCode() = 2;
  }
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
  AddOrchestratorFlag(cmd, args->orchestrator);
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
  cmd->add_option("--summary-json", args->summary_json, "Also write the summary as JSON here");
  cmd->add_flag("--quiet", args->quiet, "No progress bar");
  cmd->callback([args] { RunBatchCommand(*args); });
}

// ---------------------------------------------------------------- assess

struct AssessArgs {
  std::string orchestrator, json_in, from, features, robot, scene_id = "cli", text, labels, output = "text";
  std::vector<std::string> feature_pairs, actions;
  int deadline_ms = 10000;
};

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else if (c != ' ') {
      cur += c;
    }
  }
  if (!cur.empty() || !out.empty()) out.push_back(cur);
  return out;
}

// "robot_proximity=close,safety=-1": a value -1/0/+1 or a pole name.
StatusOr<core::Labels> ParseLabelFlag(const std::string& text) {
  core::Labels labels = core::NeutralLabels();
  for (const std::string& pair : Split(text, ',')) {
    if (pair.empty()) continue;
    const auto eq = pair.find('=');
    if (eq == std::string::npos) return InvalidArgument("--labels: '" + pair + "' is not category=value");
    const std::string key = pair.substr(0, eq), value = pair.substr(eq + 1);
    auto cat = core::ParseCategory(key);
    if (!cat.ok()) return InvalidArgument("--labels: unknown category '" + key + "'");
    const auto& spec = core::Categories()[static_cast<int>(*cat)];
    int v;
    if (value == spec.positive || value == "+1" || value == "1") {
      v = 1;
    } else if (value == spec.negative || value == "-1") {
      v = -1;
    } else if (value == "0" || value == "none") {
      v = 0;
    } else {
      return InvalidArgument(fmt::format("--labels: {}={} is not -1, 0, +1, {} or {}", key, value, spec.positive,
                                         spec.negative));
    }
    labels[static_cast<int>(*cat)] = core::EncodeLabel(v);
  }
  return labels;
}

StatusOr<grace::v1::AssessRequest> AssessRequestFromFlags(const AssessArgs& a) {
  if (!a.json_in.empty()) {
    auto text = data::ReadFileToString(a.json_in);
    if (!text.ok()) return text.status();
    json j = json::parse(*text, nullptr, false);
    if (j.is_discarded()) return InvalidArgument(a.json_in + ": not valid JSON");
    return client::AssessRequestFromJson(j, a.json_in);
  }
  grace::v1::AssessRequest req;
  if (!a.from.empty()) {
    auto file = client::ReadSceneFile(a.from);
    if (!file.ok()) return file.status();
    const grace::v1::AssessRequest* found = nullptr;
    for (const auto& r : file->requests) {
      if (a.scene_id == "cli" || r.scene().scene_id() == a.scene_id) {
        found = &r;
        break;
      }
    }
    if (!found) return NotFound("scene '" + a.scene_id + "' is not in " + a.from);
    *req.mutable_scene() = found->scene();
    if (a.labels.empty() && a.text.empty()) *req.mutable_explanation() = found->explanation();
  }
  auto* scene = req.mutable_scene();
  if (a.from.empty()) scene->set_scene_id(a.scene_id);
  if (!a.robot.empty()) {
    auto robot = core::ParseRobot(a.robot);
    if (!robot.ok()) return InvalidArgument("--robot: " + robot.status().message());
    scene->set_robot(api::RobotToProto(*robot));
  }
  if (!a.features.empty() && !a.feature_pairs.empty()) return InvalidArgument("give --features or --feature, not both");
  if (a.from.empty() && a.features.empty() && a.feature_pairs.empty()) {
    return InvalidArgument("no scene: give --features, --feature, --from or --json");
  }
  for (const std::string& v : Split(a.features, ',')) {
    auto d = data::ParseDouble(v);
    if (!d) return InvalidArgument("--features: '" + v + "' is not a number");
    scene->add_features(*d);
  }
  for (const std::string& pair : a.feature_pairs) {
    const auto eq = pair.find('=');
    auto d = eq == std::string::npos ? std::nullopt : data::ParseDouble(pair.substr(eq + 1));
    if (!d) return InvalidArgument("--feature: '" + pair + "' is not name=number");
    (*scene->mutable_features_by_name())[pair.substr(0, eq)] = *d;
  }
  if (!a.labels.empty()) {
    auto labels = ParseLabelFlag(a.labels);
    if (!labels.ok()) return labels.status();
    api::LabelsToProto(*labels, std::nullopt, req.mutable_explanation()->mutable_labels());
  } else if (!a.text.empty()) {
    req.mutable_explanation()->set_text(a.text);
  }
  for (const std::string& name : a.actions) {
    auto action = core::ParseAction(name);
    if (!action.ok()) return InvalidArgument("--action: " + action.status().message());
    req.add_actions(api::ActionToProto(*action));
  }
  return req;
}

void RunAssessCommand(const AssessArgs& a) {
  auto req = AssessRequestFromFlags(a);
  if (!req.ok()) {
    Fail(req.status());
    return;
  }
  auto channel = rpc::MakeChannel(a.orchestrator, "grace.v1.OrchestratorService");
  if (!channel.ok()) {
    Fail(channel.status());
    return;
  }
  auto stub = grace::v1::OrchestratorService::NewStub(*channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(a.deadline_ms));
  grace::v1::AssessResponse resp;
  const grpc::Status st = stub->Assess(&ctx, *req, &resp);
  if (!st.ok()) {
    Fail(rpc::FromGrpc(st, "Assess at " + a.orchestrator));
    return;
  }
  if (a.output == "json") {
    std::cout << client::ResponseToRecord(resp).dump(2) << "\n";
  } else {
    std::cout << client::FormatResponse(resp);
  }
}

void RegisterAssess(CLI::App& root) {
  auto a = std::make_shared<AssessArgs>();
  CLI::App* cmd = root.add_subcommand("assess", "Assess one scene through the orchestrator and print the answer");
  AddOrchestratorFlag(cmd, a->orchestrator);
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
  cmd->callback([a] { RunAssessCommand(*a); });
}

// ---------------------------------------------------------------- explain

struct ExplainArgs {
  AssessArgs scene;
  std::string scores;
};

void RunExplainCommand(const ExplainArgs& a) {
  auto req = AssessRequestFromFlags(a.scene);
  if (!req.ok()) {
    Fail(req.status());
    return;
  }
  grace::v1::ExplainScoresRequest er;
  *er.mutable_scene() = req->scene();
  for (const std::string& pair : Split(a.scores, ',')) {
    if (pair.empty()) continue;
    const auto eq = pair.find('=');
    auto v = eq == std::string::npos ? std::nullopt : data::ParseDouble(pair.substr(eq + 1));
    if (!v) {
      Fail(InvalidArgument("--scores: '" + pair + "' is not action=score"));
      return;
    }
    auto action = core::ParseAction(pair.substr(0, eq));
    if (!action.ok()) {
      Fail(InvalidArgument("--scores: " + action.status().message()));
      return;
    }
    auto* s = er.add_human_scores();
    s->set_action(api::ActionToProto(*action));
    s->set_score(*v);
  }
  auto channel = rpc::MakeChannel(a.scene.orchestrator, "grace.v1.OrchestratorService");
  if (!channel.ok()) {
    Fail(channel.status());
    return;
  }
  auto stub = grace::v1::OrchestratorService::NewStub(*channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(a.scene.deadline_ms));
  grace::v1::ExplainScoresResponse resp;
  const grpc::Status st = stub->Explain(&ctx, er, &resp);
  if (!st.ok()) {
    Fail(rpc::FromGrpc(st, "Explain at " + a.scene.orchestrator));
    return;
  }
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
  if (a.scene.output == "json") {
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::cout << fmt::format("scene {}: most likely explanations (autoencoder {})\n", resp.scene_id(),
                           resp.autoencoder_model_id());
  for (const auto& e : out["explanations"]) {
    std::cout << fmt::format("  {:<18} {:<14} p={:.3f}\n", e["category"].get<std::string>(),
                             e["pole"].get<std::string>(), e["probability"].get<double>());
  }
}

void RegisterExplain(CLI::App& root) {
  auto a = std::make_shared<ExplainArgs>();
  CLI::App* cmd = root.add_subcommand(
      "explain-scores", "Ask the orchestrator's Explain for scores a person gave to a scene (autoencoder c1 path)");
  AddOrchestratorFlag(cmd, a->scene.orchestrator);
  cmd->add_option("--json", a->scene.json_in, "Read the scene from this JSON file")->check(CLI::ExistingFile);
  cmd->add_option("--features", a->scene.features, "The 29 feature values, comma-separated");
  cmd->add_option("--feature", a->scene.feature_pairs, "One feature as name=value; repeat")->take_all();
  cmd->add_option("--robot", a->scene.robot, "pepper, nao or pr2");
  cmd->add_option("--scene-id", a->scene.scene_id, "Scene id")->capture_default_str();
  cmd->add_option("--scores", a->scores, "The person's scores: vacuum_cleaning=2,carry_drinks=4,... (every action)")
      ->required();
  cmd->add_option("--deadline-ms", a->scene.deadline_ms, "Call deadline")->capture_default_str();
  cmd->add_option("--output,-o", a->scene.output, "text or json")->check(CLI::IsMember({"text", "json"}))->capture_default_str();
  cmd->callback([a] { RunExplainCommand(*a); });
}

// ---------------------------------------------------------------- up / down

struct StackArgs {
  std::string dir = "grace-stack", data, gate_model, autoencoder_model, llm_backend = "auto", sim_preset = "flan-t5-xxl",
              replay, cache_l2, bin_dir, log_level = "warn";
  std::vector<std::string> llm_args;
  int replicas = 1;
  bool fixed_ports = false, detach = false, train_cv = false;
};

void AddStackFlags(CLI::App* cmd, StackArgs& a) {
  cmd->add_option("--dir", a.dir, "Working directory: artifacts, logs, port and state files")->capture_default_str();
  cmd->add_option("--data", a.data,
                  "Training data: real (MANNERS-DB: gate on the real scenes, autoencoder on the SYNTHETIC twin's "
                  "8-action MANNERS-DB view), twin (MANNERS-DB+ twin, 9 actions), a file or a directory "
                  "(default: real when present, else twin)");
  cmd->add_option("--gate-model", a.gate_model, "Gate artifact (default DIR/gate.model, trained when missing or made for the other scene kind; a named one must fit the data)");
  cmd->add_option("--autoencoder-model", a.autoencoder_model, "Autoencoder artifact (default DIR/autoencoder.model, trained when missing or made for the other scene kind; a named one must fit the data)");
  cmd->add_option("--llm-backend", a.llm_backend,
                  "sim, replay or auto (replay of the real flan-t5 answers with real data, else sim)")
      ->check(CLI::IsMember({"auto", "sim", "replay"}))
      ->capture_default_str();
  cmd->add_option("--sim-preset", a.sim_preset, "Simulated LLM preset (sim backend)")->capture_default_str();
  cmd->add_option("--replay", a.replay, "Result file for the replay backend (default: manners_db_t5_results.csv)");
  cmd->add_option("--cache-l2", a.cache_l2, "grace-llm L2 cache: none, sqlite:PATH or redis://HOST:PORT");
  cmd->add_option("--llm-arg", a.llm_args, "Extra flag for grace-llm; repeat (e.g. --llm-arg=--l1-capacity=100000)");
  cmd->add_option("--replicas", a.replicas, "Replicas of gate, llm and autoencoder each")->check(CLI::Range(1, 8));
  cmd->add_flag("--train-cv", a.train_cv, "Run the gate's nested CV when training (slower; fills cv_metrics)");
  cmd->add_flag("--fixed-ports", a.fixed_ports, "Default ports 7100-7103 / 9100-9103 instead of free ones");
  cmd->add_option("--bin-dir", a.bin_dir, "Build directory holding services/*/grace-* (default: this grace's)");
  cmd->add_option("--log-level", a.log_level, "Log level of the services")->capture_default_str();
}

// Trains what is missing and starts the four services.
StatusOr<std::unique_ptr<client::Stack>> BringUp(const StackArgs& a, client::DataChoice* data_out) {
  std::error_code ec;
  fs::create_directories(a.dir, ec);
  const std::string dir = fs::absolute(a.dir).string();
  const std::string self = client::SelfExecutable();
  auto data = client::ChooseData(a.data, dir, self);
  if (!data.ok()) return data.status();
  std::cerr << "data: " << data->description << "\n";
  client::TrainPlan plan;
  plan.grace_binary = self;
  plan.work_dir = dir;
  plan.data = *data;
  plan.sim_preset = a.sim_preset;
  if (!a.train_cv) plan.gate_extra = {"--no-cv"};
  client::StackOptions o;
  o.bin_dir = a.bin_dir.empty() ? client::DefaultBinDir() : a.bin_dir;
  o.work_dir = dir;
  o.gate_model = a.gate_model.empty() ? dir + "/gate.model" : a.gate_model;
  o.autoencoder_model = a.autoencoder_model.empty() ? dir + "/autoencoder.model" : a.autoencoder_model;
  std::cerr << "serving " << client::KindDescription(data->kind) << " scenes; gate and autoencoder are trained for them\n";
  // Default artifacts trained for the other kind of scene (say, a --dir
  // that served the twin before) are retrained; named ones are refused.
  plan.replace_mismatched = a.gate_model.empty();
  GRACE_RETURN_IF_ERROR(client::EnsureGateArtifact(plan, o.gate_model));
  plan.replace_mismatched = a.autoencoder_model.empty();
  GRACE_RETURN_IF_ERROR(client::EnsureAutoencoderArtifact(plan, o.autoencoder_model));
  for (const auto& [what, path] : {std::pair{"gate", o.gate_model}, std::pair{"autoencoder", o.autoencoder_model}}) {
    auto info = client::ReadArtifactInfo(path);
    std::cerr << what << ": " << path << " (" << (info.ok() ? info->ToString() : info.status().message()) << ")\n";
  }
  std::string backend = a.llm_backend;
  if (backend == "auto") backend = data->real && !data->llm_results.empty() ? "replay" : "sim";
  o.llm_args = {"--backend", backend};
  if (backend == "replay") {
    const std::string replay = a.replay.empty() ? data->llm_results : a.replay;
    if (replay.empty()) return InvalidArgument("--llm-backend replay needs --replay FILE");
    o.llm_args.insert(o.llm_args.end(), {"--replay", replay});
    std::cerr << "llm: replay of " << replay << "\n";
  } else {
    o.llm_args.insert(o.llm_args.end(), {"--sim-preset", a.sim_preset});
    std::cerr << "llm: simulated (" << a.sim_preset << ", demos and load tests only)\n";
  }
  if (!a.cache_l2.empty()) o.llm_args.insert(o.llm_args.end(), {"--cache-l2", a.cache_l2});
  o.llm_args.insert(o.llm_args.end(), a.llm_args.begin(), a.llm_args.end());
  o.gate_replicas = o.llm_replicas = o.autoencoder_replicas = a.replicas;
  o.fixed_ports = a.fixed_ports;
  o.detach = a.detach;
  o.log_level = a.log_level;
  if (data_out) *data_out = *data;
  return client::Stack::Start(o);
}

void RunUpCommand(const StackArgs& a) {
  // Block the stop signals before any thread exists, so sigwait gets them.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  auto stack = BringUp(a, nullptr);
  if (!stack.ok()) {
    Fail(stack.status());
    return;
  }
  std::cout << "GRACE stack is up:\n" << (*stack)->Describe();
  std::cout << "try:  grace assess --orchestrator " << (*stack)->orchestrator().address()
            << " --features ...   |   grace batch --orchestrator " << (*stack)->orchestrator().address()
            << " --in FILE --out out.jsonl\n";
  const std::string state = fs::absolute(a.dir).string() + "/stack.json";
  if (a.detach) {
    Status st = (*stack)->WriteStateFile(state);
    if (!st.ok()) {
      Fail(st);
      return;
    }
    (*stack)->Release();
    std::cout << "detached; state in " << state << "; stop with: grace down --dir " << a.dir << "\n";
    std::cout.flush();
    return;
  }
  std::cout << "Ctrl-C (or SIGTERM) stops the services\n";
  std::cout.flush();
  int sig = 0;
  sigwait(&set, &sig);
  std::cerr << "stopping (orchestrator first, in-flight calls finish)\n";
  (*stack)->Stop();
  std::cerr << "stopped\n";
}

void RegisterUpDown(CLI::App& root) {
  auto a = std::make_shared<StackArgs>();
  CLI::App* up = root.add_subcommand(
      "up", "Start gate, llm, autoencoder and orchestrator on loopback (training missing artifacts first)");
  AddStackFlags(up, *a);
  up->add_flag("--detach", a->detach, "Write DIR/stack.json and return, leaving the services running");
  up->callback([a] { RunUpCommand(*a); });

  auto dir = std::make_shared<std::string>("grace-stack");
  CLI::App* down = root.add_subcommand("down", "Stop a stack started with `grace up --detach`");
  down->add_option("--dir", *dir, "The --dir given to grace up")->capture_default_str();
  down->callback([dir] {
    const std::string state = fs::absolute(*dir).string() + "/stack.json";
    auto stack = client::Stack::FromStateFile(state);
    if (!stack.ok()) {
      Fail(stack.status());
      return;
    }
    (*stack)->Stop();
    std::error_code ec;
    fs::remove(state, ec);
    std::cout << "stopped the stack of " << state << "\n";
  });
}

// ---------------------------------------------------------------- bench

struct BenchArgs {
  std::string orchestrator, mode = "unary", in, json_out;
  double duration_s = 5, warmup_s = 1;
  int concurrency = 16, runs = 3, batch_size = 100, stream_window = 16, connections = 2, deadline_ms = 2000,
      scenes = 200;
  bool json = false, stack = false;
  StackArgs stack_args;
};

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      return colon == std::string::npos ? line : line.substr(colon + 2);
    }
  }
  return "unknown";
}

json MachineJson() {
  return {{"nproc", std::thread::hardware_concurrency()}, {"cpu", CpuModel()}};
}

// The scenes a bench sends: from --in, else from the stack's training data or
// real MANNERS-DB.
StatusOr<std::vector<grace::v1::AssessRequest>> BenchPool(const BenchArgs& a, const client::DataChoice* data) {
  std::string path = a.in;
  if (path.empty() && data) path = data->annotations;
  if (path.empty()) path = client::DefaultMannersDbDir() + "/not_normallized.csv";
  auto file = client::ReadSceneFile(path);
  if (!file.ok()) return file.status().WithContext("bench scenes (--in)");
  auto pool = std::move(file->requests);
  // Scenes only: the route mix of the data, without explanation labelling.
  for (auto& r : pool) r.clear_explanation();
  if (a.scenes > 0 && static_cast<int>(pool.size()) > a.scenes) pool.resize(static_cast<size_t>(a.scenes));
  return pool;
}

// One pass over the pool so every LLM answer is cached before measuring.
Status WarmCache(const std::string& target, const std::vector<grace::v1::AssessRequest>& pool) {
  auto channel = rpc::MakeChannel(target, "grace.v1.OrchestratorService");
  if (!channel.ok()) return channel.status();
  auto stub = grace::v1::OrchestratorService::NewStub(*channel);
  for (size_t i = 0; i < pool.size(); i += 50) {
    grace::v1::AssessBatchRequest req;
    for (size_t j = i; j < std::min(pool.size(), i + 50); ++j) *req.add_requests() = pool[j];
    grace::v1::AssessBatchResponse resp;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    const grpc::Status st = stub->AssessBatch(&ctx, req, &resp);
    if (!st.ok()) return rpc::FromGrpc(st, "warming the cache");
    for (const auto& r : resp.responses()) {
      if (r.has_error() && r.error().code() != 0) {
        return Status(static_cast<StatusCode>(r.error().code()),
                      "warming the cache: scene " + r.scene_id() + ": " + r.error().message());
      }
    }
  }
  return Status::Ok();
}

json RssJson(client::Stack& stack) {
  json out = json::object();
  for (auto* p : stack.All()) out[p->name()] = static_cast<double>(client::ResidentBytes(p->pid())) / (1024.0 * 1024.0);
  return out;
}

void RunBenchCommand(const BenchArgs& a) {
  std::unique_ptr<client::Stack> stack;
  client::DataChoice data;
  std::string target = a.orchestrator;
  json report = {{"machine", MachineJson()}};
  if (a.stack) {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    StackArgs sa = a.stack_args;
    if (sa.llm_backend == "auto") sa.llm_backend = "sim";  // the bench needs answers for every scene
    auto s = BringUp(sa, &data);
    if (!s.ok()) {
      Fail(s.status());
      return;
    }
    stack = std::move(*s);
    target = stack->orchestrator().address();
    std::cerr << "stack:\n" << stack->Describe();
    std::this_thread::sleep_for(std::chrono::seconds(1));
    report["rss_mb_idle"] = RssJson(*stack);
    report["data"] = data.description;
  }
  auto pool = BenchPool(a, a.stack ? &data : nullptr);
  if (!pool.ok()) {
    Fail(pool.status());
    return;
  }
  std::cerr << "warming the LLM cache with " << pool->size() << " scenes\n";
  Status warm = WarmCache(target, *pool);
  if (!warm.ok()) {
    Fail(warm);
    return;
  }
  std::vector<std::string> modes;
  if (a.mode == "all") {
    modes = {"unary", "batch", "stream"};
  } else {
    modes = {a.mode};
  }
  report["results"] = json::array();
  for (const std::string& mode : modes) {
    client::LoadOptions o;
    o.target = target;
    o.mode = mode;
    o.duration_s = a.duration_s;
    o.warmup_s = a.warmup_s;
    o.concurrency = a.concurrency;
    o.batch_size = a.batch_size;
    o.stream_window = a.stream_window;
    o.connections = a.connections;
    o.deadline_ms = a.deadline_ms;
    o.runs = a.runs;
    o.pool = *pool;
    auto r = client::RunLoad(o);
    if (!r.ok()) {
      Fail(r.status());
      return;
    }
    if (!a.json) std::cout << r->ToText() << std::flush;
    report["results"].push_back(r->ToJson());
  }
  if (stack) {
    report["rss_mb_after_load"] = RssJson(*stack);
    std::this_thread::sleep_for(std::chrono::seconds(2));
    report["rss_mb_idle_after_load"] = RssJson(*stack);
    stack->Stop();
  }
  if (a.json) {
    std::cout << report.dump(2) << "\n";
  } else {
    std::cout << fmt::format("machine: {} cores, {}\n", report["machine"]["nproc"].get<int>(),
                             report["machine"]["cpu"].get<std::string>());
    if (report.contains("rss_mb_idle")) {
      std::cout << "RSS (MB) idle before load / right after load / idle after load:\n";
      for (const auto& [name, mb] : report["rss_mb_idle"].items()) {
        std::cout << fmt::format("  {:<14} {:7.1f} / {:7.1f} / {:7.1f}\n", name, mb.get<double>(),
                                 report["rss_mb_after_load"][name].get<double>(),
                                 report["rss_mb_idle_after_load"][name].get<double>());
      }
    }
  }
  if (!a.json_out.empty()) std::ofstream(a.json_out) << report.dump(2) << "\n";
  for (const auto& r : report["results"]) {
    if (r["median"]["errors"].get<int64_t>() > 0) ExitCode() = 2;
  }
}

void RegisterBench(CLI::App& root) {
  CLI::App* bench = GetOrAddSubcommand(root, "bench", "Benchmarks");
  bench->require_subcommand(1);
  auto a = std::make_shared<BenchArgs>();
  CLI::App* cmd = bench->add_subcommand(
      "assess", "Closed-loop load on the orchestrator's Assess (loopback only): calls/s and latency percentiles");
  AddOrchestratorFlag(cmd, a->orchestrator);
  cmd->add_option("--mode", a->mode, "unary, batch, stream or all")
      ->check(CLI::IsMember({"unary", "batch", "stream", "all"}))
      ->capture_default_str();
  cmd->add_option("--duration-s", a->duration_s, "Measured seconds per run (<= 120)")->capture_default_str();
  cmd->add_option("--warmup-s", a->warmup_s, "Unmeasured seconds before each run")->capture_default_str();
  cmd->add_option("--concurrency", a->concurrency, "Calls in flight (streams in stream mode)")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  cmd->add_option("--runs", a->runs, "Runs; the report gives each and the median (<= 20)")->capture_default_str();
  cmd->add_option("--batch-size", a->batch_size, "Scenes per AssessBatch call (batch mode)")->capture_default_str();
  cmd->add_option("--stream-window", a->stream_window, "Requests in flight per stream (stream mode)")->capture_default_str();
  cmd->add_option("--connections", a->connections, "HTTP/2 connections (one completion-queue thread each)")
      ->check(CLI::Range(1, 16))
      ->capture_default_str();
  cmd->add_option("--deadline-ms", a->deadline_ms, "Deadline of each call")->capture_default_str();
  cmd->add_option("--in", a->in, "Scenes to send (default: the stack's data, or real MANNERS-DB)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--scenes", a->scenes, "Distinct scenes in the pool (0 = all in the file)")->capture_default_str();
  cmd->add_flag("--json", a->json, "Print the report as JSON");
  cmd->add_option("--json-out", a->json_out, "Also write the JSON report here");
  cmd->add_flag("--stack", a->stack, "Start the four services first (like grace up, sim LLM) and stop them after");
  a->stack_args.dir = "grace-bench";
  AddStackFlags(cmd, a->stack_args);
  cmd->callback([a] { RunBenchCommand(*a); });
}

void Register(CLI::App& root) {
  RegisterAssess(root);
  RegisterBatch(root);
  RegisterExplain(root);
  RegisterUpDown(root);
  RegisterBench(root);
}

}  // namespace

static CommandGroup kGroup("client", Register);

}  // namespace grace::cli
