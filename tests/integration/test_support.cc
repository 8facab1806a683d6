#include "tests/integration/test_support.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "common/api/convert.h"
#include "common/core/schema.h"
#include "common/rpc/channel.h"
#include "tools/grace/client/artifacts.h"
#include "tools/grace/client/process.h"
#include "tools/grace/client/scene_file.h"

namespace grace::itest {
namespace fs = std::filesystem;

std::string BinDir() { return GRACE_BINARY_DIR; }
std::string GraceBinary() { return BinDir() + "/tools/grace"; }

std::string MissingBinaries(const std::vector<std::string>& services) {
  std::string missing;
  std::error_code ec;
  if (!fs::exists(GraceBinary(), ec)) missing += GraceBinary() + " ";
  for (const auto& s : services) {
    const std::string bin = client::ServiceBinary(BinDir(), s);
    if (!fs::exists(bin, ec)) missing += bin + " ";
  }
  return missing;
}

std::string TestDir(const std::string& name) {
  const fs::path dir = fs::path(BinDir()) / "tests" / "integration" / "runs" / (name + "-" + std::to_string(getpid()));
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir, ec);
  return dir.string();
}

namespace {

// Identity of the `grace` build that trained the fixture; artifacts of an
// older build are retrained.
std::string BuildStamp() {
  std::error_code ec;
  const auto t = fs::last_write_time(GraceBinary(), ec);
  return std::to_string(t.time_since_epoch().count());
}

Status Train(const std::vector<std::string>& argv, const std::string& log) {
  GRACE_ASSIGN_OR_RETURN(const int rc, client::RunCommand(argv, log));
  if (rc != 0) return Internal(argv[1] + " " + argv[2] + " failed (exit " + std::to_string(rc) + "):\n" + client::TailOfFile(log));
  return Status::Ok();
}

bool CommandExists(const std::vector<std::string>& words) {
  std::vector<std::string> argv{GraceBinary()};
  argv.insert(argv.end(), words.begin(), words.end());
  argv.push_back("--help");
  auto rc = client::RunCommand(argv, "/dev/null");
  return rc.ok() && *rc == 0;
}

Status BuildFixture(const Fixture& f) {
  for (const auto& cmd : std::vector<std::vector<std::string>>{{"data", "synth"}, {"train", "gate"}, {"train", "autoencoder"}}) {
    if (!CommandExists(cmd)) return FailedPrecondition("`grace " + cmd[0] + " " + cmd[1] + "` does not exist yet");
  }
  const std::string g = GraceBinary();
  const std::string twin = f.dir + "/twin";
  // A small twin (3 x 150 scenes) keeps training to seconds.
  GRACE_RETURN_IF_ERROR(Train({g, "data", "synth", "--seed", "7", "--scenes-per-robot", "150", "--out", twin},
                              f.dir + "/synth.log"));
  GRACE_RETURN_IF_ERROR(Train({g, "train", "gate", "--data", f.data, "--model", "svm", "--no-cv", "--candidates", "2",
                               "--out", f.gate_model},
                              f.dir + "/train-gate.log"));
  GRACE_RETURN_IF_ERROR(Train({g, "train", "gate", "--data", f.data, "--model", "lr", "--no-cv", "--candidates", "2",
                               "--out", f.gate_model_alt},
                              f.dir + "/train-gate-alt.log"));
  GRACE_RETURN_IF_ERROR(Train({g, "train", "autoencoder", "--data", f.data, "--llm", "flan-t5-xxl", "--max-epochs", "5", "--out",
                               f.autoencoder_model},
                              f.dir + "/train-ae.log"));
  return Status::Ok();
}

}  // namespace

StatusOr<Fixture> SharedFixture() {
  Fixture f;
  f.dir = BinDir() + "/tests/integration/fixture";
  f.data = f.dir + "/twin/annotations.csv";
  f.gate_model = f.dir + "/gate-svm.model";
  f.gate_model_alt = f.dir + "/gate-lr.model";
  f.autoencoder_model = f.dir + "/autoencoder.model";
  std::error_code ec;
  fs::create_directories(f.dir, ec);
  // ctest runs test processes in parallel: one trains, the others wait.
  const int lock = ::open((f.dir + "/.lock").c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (lock < 0) return Internal("cannot open the fixture lock in " + f.dir);
  flock(lock, LOCK_EX);
  const std::string stamp_file = f.dir + "/stamp";
  std::string stamp;
  std::ifstream(stamp_file) >> stamp;
  Status st = Status::Ok();
  if (stamp != BuildStamp() || !fs::exists(f.autoencoder_model, ec) || !fs::exists(f.gate_model_alt, ec)) {
    fs::remove(stamp_file, ec);
    for (const auto& p : {f.gate_model, f.gate_model_alt, f.autoencoder_model}) fs::remove(p, ec);
    st = BuildFixture(f);
    if (st.ok()) std::ofstream(stamp_file) << BuildStamp();
  }
  flock(lock, LOCK_UN);
  ::close(lock);
  if (!st.ok()) return st;
  return f;
}

StatusOr<std::unique_ptr<client::Stack>> StartStack(const Fixture& f, const std::string& dir, const StackSpec& spec) {
  client::StackOptions o;
  o.bin_dir = BinDir();
  o.work_dir = dir;
  o.gate_model = f.gate_model;
  o.autoencoder_model = f.autoencoder_model;
  o.llm_args = spec.llm_args.empty() ? std::vector<std::string>{"--backend", "sim", "--sim-preset", "flan-t5-xxl"}
                                     : spec.llm_args;
  o.orchestrator_args = spec.orchestrator_args;
  o.gate_replicas = o.llm_replicas = o.autoencoder_replicas = spec.replicas;
  o.log_level = spec.log_level;
  o.cpus = spec.cpus;
  o.ready_timeout = std::chrono::milliseconds(60000);
  return client::Stack::Start(o);
}

std::vector<grace::v1::AssessRequest> FixtureScenes(const Fixture& f, size_t max) {
  auto file = client::ReadSceneFile(f.data);
  if (!file.ok()) return {};
  auto out = std::move(file->requests);
  for (auto& r : out) r.clear_explanation();
  if (max > 0 && out.size() > max) out.resize(max);
  return out;
}

std::unique_ptr<grace::v1::OrchestratorService::Stub> OrchestratorStub(const std::string& address) {
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  return grace::v1::OrchestratorService::NewStub(channel);
}

std::string Metrics(client::ServiceProcess& p) {
  auto text = client::HttpGet(p.metrics_url());
  return text.ok() ? *text : "";
}

FakeLlm::FakeLlm(std::chrono::milliseconds delay) : delay_(delay) {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
  builder.RegisterService(this);
  server_ = builder.BuildAndStart();
  if (server_ && server_->GetHealthCheckService()) server_->GetHealthCheckService()->SetServingStatus(true);
}

FakeLlm::~FakeLlm() {
  if (server_) {
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(100));
    server_->Wait();
  }
}

grpc::Status FakeLlm::Score(grpc::ServerContext* ctx, const grace::v1::ScoreRequest* req,
                            grace::v1::ScoreResponse* resp) {
  ++calls_;
  // Sleeps in small steps so a cancelled call frees the thread early.
  const auto end = std::chrono::steady_clock::now() + delay_;
  while (std::chrono::steady_clock::now() < end && !ctx->IsCancelled()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  for (const auto& scene : req->scenes()) {
    auto* r = resp->add_results();
    r->set_scene_id(scene.scene_id());
    std::vector<core::Action> actions;
    for (int a : req->actions()) actions.push_back(static_cast<core::Action>(a));
    if (actions.empty()) {
      auto s = api::SceneFromProtoUnvalidated(scene, "scene");
      if (s.ok()) actions = core::SceneActions(core::KindOf(*s), s->using_circle());
    }
    for (auto a : actions) {
      auto* s = r->add_scores();
      s->set_action(api::ActionToProto(a));
      s->set_expected_score(3.0);
      s->set_cache_tier(grace::v1::CACHE_TIER_BACKEND);
      for (int k = 0; k < 5; ++k) {
        auto* t = s->add_top_k();
        t->set_token(std::string(1, static_cast<char>('A' + k)));
        t->set_probability(0.2);
        t->set_logprob(std::log(0.2));
      }
    }
  }
  resp->set_backend("fake");
  resp->set_model_id("fake-llm");
  resp->set_template_id("fake");
  resp->set_simulated(true);
  return grpc::Status::OK;
}

grpc::Status FakeLlm::LabelExplanation(grpc::ServerContext*, const grace::v1::LabelExplanationRequest*,
                                       grace::v1::LabelExplanationResponse* resp) {
  api::LabelsToProto(core::NeutralLabels(), std::nullopt, resp->mutable_explanation()->mutable_labels());
  resp->set_simulated(true);
  return grpc::Status::OK;
}

grpc::Status FakeLlm::GetModelInfo(grpc::ServerContext*, const grace::v1::GetModelInfoRequest*,
                                   grace::v1::ModelInfo* resp) {
  resp->set_service("llm");
  resp->set_model_id("fake-llm");
  return grpc::Status::OK;
}

}  // namespace grace::itest
