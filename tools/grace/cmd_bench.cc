// `grace bench assess`: closed-loop load on the orchestrator's Assess
// (loopback only), optionally on a stack it starts and stops itself:
// calls/s, latency percentiles and the services' memory.
#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/api/convert.h"
#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"
#include "grace/v1/orchestrator.grpc.pb.h"
#include "tools/grace/client/artifacts.h"
#include "tools/grace/client/cli_flags.h"
#include "tools/grace/client/cpu_affinity.h"
#include "tools/grace/client/load_generator.h"
#include "tools/grace/client/overload.h"
#include "tools/grace/client/process.h"
#include "tools/grace/client/scene_file.h"
#include "tools/grace/client/stack_flags.h"
#include "tools/grace/command.h"

namespace grace::cli {
namespace {

using nlohmann::json;

struct BenchArgs {
  std::string orchestrator, mode = "unary", in, json_out, client_cpus;
  double duration_s = 5, warmup_s = 1, overload_factor = 2;
  int concurrency = 16, runs = 3, batch_size = 100, stream_window = 16, connections = 2, deadline_ms = 2000,
      scenes = 200;
  bool json = false, stack = false, explained = false;
  client::StackFlags stack_args;
  client::ClientSecurity security;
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
  // --explained: every scene carries labels (the data's own when it has
  // them, else a fixed pair), so uncertain scenes take the corrected route
  // and no free text goes to the LLM labeller.
  for (auto& r : pool) {
    const bool labelled = r.has_explanation() && r.explanation().labels_size() > 0;
    if (!a.explained || !labelled) r.clear_explanation();
    if (a.explained && !labelled) {
      for (auto [category, pole] : {std::pair{grace::v1::EXPLANATION_CATEGORY_ROBOT_PROXIMITY, grace::v1::POLE_NEGATIVE},
                                    std::pair{grace::v1::EXPLANATION_CATEGORY_CROWD, grace::v1::POLE_NEGATIVE}}) {
        auto* l = r.mutable_explanation()->add_labels();
        l->set_category(category);
        l->set_pole(pole);
      }
    }
  }
  if (a.scenes > 0 && static_cast<int>(pool.size()) > a.scenes) pool.resize(static_cast<size_t>(a.scenes));
  return pool;
}

// One pass over the pool so every LLM answer is cached before measuring;
// counts the pool's routes into `routes` (route name -> scenes).
Status WarmCache(const std::string& target, const rpc::ChannelSecurityOptions& security,
                 const std::vector<grace::v1::AssessRequest>& pool, json* routes) {
  GRACE_ASSIGN_OR_RETURN(auto channel, rpc::MakeChannel(target, "grace.v1.OrchestratorService", security));
  auto stub = grace::v1::OrchestratorService::NewStub(channel);
  for (size_t i = 0; i < pool.size(); i += 50) {
    grace::v1::AssessBatchRequest req;
    for (size_t j = i; j < std::min(pool.size(), i + 50); ++j) *req.add_requests() = pool[j];
    grace::v1::AssessBatchResponse resp;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    const grpc::Status st = stub->AssessBatch(&ctx, req, &resp);
    if (!st.ok()) return rpc::FromGrpc(st, "warming the cache");
    for (const auto& r : resp.responses()) {
      GRACE_RETURN_IF_ERROR(api::StatusFromProto(r.error()).WithContext("warming the cache: scene " + r.scene_id()));
      const std::string route = grace::v1::Route_Name(r.route());
      (*routes)[route] = routes->value(route, 0) + 1;
    }
  }
  return Status::Ok();
}

json RssJson(client::Stack& stack) {
  json out = json::object();
  for (auto* p : stack.All()) out[p->name()] = static_cast<double>(client::ResidentBytes(p->pid())) / (1024.0 * 1024.0);
  return out;
}

Status RunBenchCommand(const BenchArgs& a) {
  std::unique_ptr<client::Stack> stack;
  client::DataChoice data;
  std::string target = a.orchestrator;
  GRACE_ASSIGN_OR_RETURN(rpc::ChannelSecurityOptions security, client::ResolveClientSecurity(a.security, &target));
  json report = {{"machine", MachineJson()}};
  // --tls is about the stack the bench starts: it implies --stack.
  if (a.stack || a.stack_args.tls) {
    client::StackFlags sa = a.stack_args;
    if (sa.llm_backend == "auto") sa.llm_backend = "sim";  // the bench needs answers for every scene
    GRACE_ASSIGN_OR_RETURN(stack, client::BringUp(sa, &data));
    target = stack->orchestrator().address();
    security = stack->ClientSecurity();
    std::cerr << "stack:\n" << stack->Describe();
    std::this_thread::sleep_for(std::chrono::seconds(1));
    report["rss_mb_idle"] = RssJson(*stack);
    report["data"] = data.description;
  }
  if (!a.stack_args.service_cpus.empty()) report["service_cpus"] = a.stack_args.service_cpus;
  if (!a.client_cpus.empty()) {
    // After the stack is up (its services were given their own CPUs) and
    // before any load thread starts, so every thread of the generator
    // inherits the binding.
    GRACE_ASSIGN_OR_RETURN(const std::vector<int> cpus, client::ParseCpuList(a.client_cpus, "--client-cpus"));
    GRACE_RETURN_IF_ERROR(client::PinThisProcess(cpus));
    report["client_cpus"] = client::CpuListText(cpus);
    std::cerr << "load generator bound to CPUs " << client::CpuListText(cpus) << "\n";
  }
  GRACE_ASSIGN_OR_RETURN(const auto pool, BenchPool(a, stack ? &data : nullptr));
  std::cerr << "warming the LLM cache with " << pool.size() << " scenes\n";
  json routes = json::object();
  GRACE_RETURN_IF_ERROR(WarmCache(target, security, pool, &routes));
  report["pool_routes"] = routes;
  report["explained"] = a.explained;
  std::cerr << "routes of the pool's scenes: " << routes.dump() << "\n";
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
    o.security = security;
    o.mode = mode;
    o.duration_s = a.duration_s;
    o.warmup_s = a.warmup_s;
    o.concurrency = a.concurrency;
    o.batch_size = a.batch_size;
    o.stream_window = a.stream_window;
    o.connections = a.connections;
    o.deadline_ms = a.deadline_ms;
    o.runs = a.runs;
    o.pool = pool;
    if (mode == "overload") {
      client::OverloadOptions ov;
      ov.load = o;
      ov.capacity_concurrency = a.concurrency;
      ov.factor = a.overload_factor;
      GRACE_ASSIGN_OR_RETURN(const auto result, client::RunOverload(ov));
      if (!a.json) std::cout << result.ToText() << std::flush;
      report["results"].push_back(result.ToJson());
      continue;
    }
    GRACE_ASSIGN_OR_RETURN(const auto result, client::RunLoad(o));
    if (!a.json) std::cout << result.ToText() << std::flush;
    report["results"].push_back(result.ToJson());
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
    // Overload refuses by design; only other errors count there.
    const bool failed = r["median"].contains("errors") ? r["median"]["errors"].get<int64_t>() > 0
                                                       : r["median"]["other_errors"].get<int64_t>() > 0;
    if (failed) ExitCode() = 2;
  }
  return Status::Ok();
}

void RegisterBench(CLI::App& root) {
  CLI::App* bench = GetOrAddSubcommand(root, "bench", "Benchmarks");
  bench->require_subcommand(1);
  auto a = std::make_shared<BenchArgs>();
  CLI::App* cmd = bench->add_subcommand(
      "assess", "Closed-loop load on the orchestrator's Assess (loopback only): calls/s and latency percentiles");
  client::AddOrchestratorFlag(cmd, a->orchestrator);
  cmd->add_option("--mode", a->mode,
                  "unary, batch, stream, all (the three), or overload: unloaded p99, capacity at --concurrency, "
                  "then --overload-factor x capacity open loop against the orchestrator's --max-inflight")
      ->check(CLI::IsMember({"unary", "batch", "stream", "all", "overload"}))
      ->capture_default_str();
  cmd->add_option("--overload-factor", a->overload_factor, "Offered load as a multiple of the capacity (overload mode)")
      ->check(CLI::Range(0.1, 10.0))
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
  cmd->add_flag("--explained", a->explained,
                "Every scene carries an explanation (labels): uncertain scenes take the corrected route "
                "(with --orchestrator-arg=--ask-rate=1, every scene does)");
  cmd->add_option("--client-cpus", a->client_cpus,
                  "CPUs the load generator runs on, e.g. 1 (with --stack --service-cpus 0: services and client "
                  "apart, as on separate machines; default: all)");
  cmd->add_flag("--json", a->json, "Print the report as JSON");
  cmd->add_option("--json-out", a->json_out, "Also write the JSON report here");
  cmd->add_flag("--stack", a->stack,
                "Start the four services first (like grace up, sim LLM; --tls: mutual TLS and tokens on every hop) "
                "and stop them after");
  a->stack_args.dir = "grace-bench";
  client::AddStackFlags(cmd, a->stack_args);
  // --stack is taken (start a stack): a running stack's file is --stack-file.
  client::AddClientSecurityFlags(cmd, a->security, "--stack-file");
  cmd->callback([a] { client::RunReportingFailure([&] { return RunBenchCommand(*a); }); });
}

}  // namespace

static CommandGroup kGroup("bench-assess", RegisterBench);

}  // namespace grace::cli
