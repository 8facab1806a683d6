// `grace batch` against an in-process orchestrator stand-in over real gRPC:
// input it cannot send becomes error records (not a crash), a retried
// failure leaves one record, a changed input is refused on resume, and the
// real `grace batch` process killed with SIGKILL and run again writes every
// scene exactly once -- also as a property: killed at random times, or its
// output cut at a random byte, then rerun, every scene is there once.
#include "tools/grace/client/batch_runner.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <grpcpp/grpcpp.h>

#include "common/core/utf8.h"
#include "grace/v1/orchestrator.grpc.pb.h"
#include "tests/common/core/random_scene.h"
#include "tools/grace/client/process.h"
#include "tools/grace/client/scene_file.h"

extern char** environ;

namespace grace::client {
namespace {

using nlohmann::json;

// Answers every scene CERTAIN with score 3, except that a scene whose id
// starts with "flaky" fails (INVALID_ARGUMENT, not transient) the first time
// it is seen. Each call sleeps delay_ms.
class FakeOrchestrator final : public grace::v1::OrchestratorService::Service {
 public:
  std::atomic<int> delay_ms{0};

  grpc::Status Assess(grpc::ServerContext*, const grace::v1::AssessRequest* req,
                      grace::v1::AssessResponse* resp) override {
    Answer(*req, resp);
    return grpc::Status::OK;
  }
  grpc::Status AssessBatch(grpc::ServerContext*, const grace::v1::AssessBatchRequest* req,
                           grace::v1::AssessBatchResponse* resp) override {
    if (delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms.load()));
    for (const auto& r : req->requests()) Answer(r, resp->add_responses());
    return grpc::Status::OK;
  }

 private:
  void Answer(const grace::v1::AssessRequest& req, grace::v1::AssessResponse* resp) {
    const std::string& id = req.scene().scene_id();
    resp->set_scene_id(id);
    if (id.rfind("flaky", 0) == 0) {
      std::lock_guard<std::mutex> lock(mu_);
      if (failed_once_.insert(id).second) {
        resp->mutable_error()->set_code(grpc::StatusCode::INVALID_ARGUMENT);
        resp->mutable_error()->set_message("flaky scene refused once");
        return;
      }
    }
    resp->set_route(grace::v1::ROUTE_CERTAIN);
    resp->set_p_uncertain(0.1);
    auto* s = resp->add_final_scores();
    s->set_action(grace::v1::ACTION_CLEANING);
    s->set_score(3.0);
  }
  std::mutex mu_;
  std::set<std::string> failed_once_;
};

pid_t Spawn(const std::vector<std::string>& args, const std::string& log) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

class BatchRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (std::filesystem::temp_directory_path() / ("grace-batch-test-" + std::to_string(getpid()) + "-" +
                                                       ::testing::UnitTest::GetInstance()->current_test_info()->name()))
               .string();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
    builder.RegisterService(&fake_);
    server_ = builder.BuildAndStart();
    ASSERT_NE(port_, 0);
  }
  void TearDown() override {
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(200));
    std::filesystem::remove_all(dir_);
  }

  // Built as text: the id may hold bytes that are not UTF-8 (json::dump
  // would refuse them).
  static std::string SceneLine(const std::string& id) {
    json features = json::array();
    for (int i = 0; i < 29; ++i) features.push_back(i % 3);
    return "{\"scene_id\":\"" + id + "\",\"features\":" + features.dump() + "}";
  }
  void WriteLines(const std::string& path, const std::vector<std::string>& lines) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    for (const auto& l : lines) out << l << "\n";
  }
  BatchOptions Options(const std::string& out) {
    BatchOptions o;
    o.orchestrator = "127.0.0.1:" + std::to_string(port_);
    o.out_path = out;
    o.batch_size = 16;
    o.progress = false;
    return o;
  }
  // scene_id -> records of it, in file order; every line must parse.
  static std::map<std::string, std::vector<json>> Records(const std::string& path) {
    std::map<std::string, std::vector<json>> by_id;
    std::ifstream in(path, std::ios::binary);
    std::string line;
    while (std::getline(in, line)) {
      EXPECT_TRUE(core::IsValidUtf8(line)) << line;
      json j = json::parse(line, nullptr, false);
      EXPECT_FALSE(j.is_discarded()) << "not JSON: " << line;
      if (!j.is_discarded()) by_id[j["scene_id"].get<std::string>()].push_back(j);
    }
    return by_id;
  }

  // Reruns `grace batch` with `args` to its end, then checks the output
  // holds every scene-0..n-1 exactly once and answered.
  void RerunAndExpectEverySceneOnce(const std::vector<std::string>& args, const std::string& log,
                                    const std::string& out, int scenes) {
    fake_.delay_ms = 0;
    const pid_t rerun = Spawn(args, log);
    ASSERT_GT(rerun, 0);
    int status = 0;
    waitpid(rerun, &status, 0);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
        << "rerun exit status " << status << "; log:\n" << TailOfFile(log);
    const auto records = Records(out);
    EXPECT_EQ(records.size(), static_cast<size_t>(scenes));
    for (int i = 0; i < scenes; ++i) {
      const std::string id = "scene-" + std::to_string(i);
      auto it = records.find(id);
      ASSERT_NE(it, records.end()) << id << " missing";
      ASSERT_EQ(it->second.size(), 1u) << id;
      EXPECT_TRUE(it->second[0]["error"].is_null()) << id;
    }
  }

  std::string dir_;
  FakeOrchestrator fake_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
};

TEST_F(BatchRunnerTest, NonUtf8IdAndNonStringFieldGetErrorRecordsNotACrash) {
  const std::string in = dir_ + "/scenes.jsonl";
  json typed = json::parse(SceneLine("s-typed"));
  typed["explanation"] = {{"text", 5}};  // not a string
  json typed2 = json::parse(SceneLine("s-typed2"));
  typed2["explanation_text"] = json::array({1, 2});
  WriteLines(in, {SceneLine("s1"), SceneLine("bad\xFF\xFEid"), typed.dump(), typed2.dump(), SceneLine("s4")});
  auto file = ReadSceneFile(in);
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  EXPECT_EQ(file->requests.size(), 2u);
  ASSERT_EQ(file->rejected.size(), 3u);
  EXPECT_EQ(file->rejected[0].scene_id, "bad\\xFF\\xFEid");
  EXPECT_NE(file->rejected[0].message.find("UTF-8"), std::string::npos) << file->rejected[0].message;
  EXPECT_NE(file->rejected[1].message.find("explanation.text"), std::string::npos) << file->rejected[1].message;
  EXPECT_NE(file->rejected[2].message.find("explanation_text"), std::string::npos) << file->rejected[2].message;

  const std::string out = dir_ + "/out.jsonl";
  for (int run = 0; run < 2; ++run) {
    auto summary = RunBatch(file->requests, Options(out), file->rejected);
    ASSERT_TRUE(summary.ok()) << summary.status().ToString();
    const auto records = Records(out);
    ASSERT_EQ(records.size(), 5u) << "run " << run;
    for (const auto& [id, recs] : records) EXPECT_EQ(recs.size(), 1u) << id << " run " << run;
    EXPECT_EQ(records.at("bad\\xFF\\xFEid")[0]["error"]["code"], "INVALID_ARGUMENT");
    EXPECT_EQ(records.at("s-typed")[0]["error"]["code"], "INVALID_ARGUMENT");
    EXPECT_TRUE(records.at("s1")[0]["error"].is_null());
  }
}

TEST_F(BatchRunnerTest, ARetriedFailureLeavesOneRecord) {
  const std::string in = dir_ + "/scenes.jsonl";
  WriteLines(in, {SceneLine("a"), SceneLine("flaky-1"), SceneLine("b")});
  auto file = ReadSceneFile(in);
  ASSERT_TRUE(file.ok());
  const std::string out = dir_ + "/out.jsonl";
  auto first = RunBatch(file->requests, Options(out));
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(first->failed, 1);
  EXPECT_EQ(Records(out).at("flaky-1")[0]["error"]["code"], "INVALID_ARGUMENT");
  auto second = RunBatch(file->requests, Options(out));
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(second->skipped_done, 2);
  EXPECT_EQ(second->scored, 1);
  const auto records = Records(out);
  ASSERT_EQ(records.size(), 3u);
  ASSERT_EQ(records.at("flaky-1").size(), 1u) << "the old error record stayed next to the new answer";
  EXPECT_TRUE(records.at("flaky-1")[0]["error"].is_null());
}

TEST_F(BatchRunnerTest, AChangedInputIsRefusedOnResume) {
  const std::string in = dir_ + "/scenes.jsonl";
  const std::string out = dir_ + "/out.jsonl";
  WriteLines(in, {SceneLine("a"), SceneLine("b")});
  ASSERT_TRUE(CheckInputUnchanged(in, out, false).ok());
  auto file = ReadSceneFile(in);
  ASSERT_TRUE(RunBatch(file->requests, Options(out)).ok());
  EXPECT_TRUE(CheckInputUnchanged(in, out, false).ok()) << "same input, resumed";
  WriteLines(in, {SceneLine("a"), SceneLine("c")});
  const Status changed = CheckInputUnchanged(in, out, false);
  EXPECT_EQ(changed.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(changed.message().find("--allow-changed-input"), std::string::npos) << changed.message();
  EXPECT_TRUE(CheckInputUnchanged(in, out, true).ok());
  EXPECT_TRUE(CheckInputUnchanged(in, out, false).ok()) << "the new fingerprint was kept";
}

size_t LineCount(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  size_t n = 0;
  std::string line;
  while (std::getline(in, line)) ++n;
  return n;
}

TEST_F(BatchRunnerTest, SigkillMidwayThenRerunGivesEverySceneExactlyOnce) {
  const std::string grace = std::string(GRACE_BINARY_DIR) + "/tools/grace";
  ASSERT_TRUE(std::filesystem::exists(grace)) << grace;
  constexpr int kScenes = 5000;
  const std::string in = dir_ + "/scenes.jsonl";
  std::vector<std::string> lines;
  for (int i = 0; i < kScenes; ++i) lines.push_back(SceneLine("scene-" + std::to_string(i)));
  WriteLines(in, lines);
  const std::string out = dir_ + "/out.jsonl";
  const std::string log = dir_ + "/batch.log";
  const std::vector<std::string> args = {grace, "batch", "--orchestrator", "127.0.0.1:" + std::to_string(port_),
                                         "--in", in, "--out", out, "--quiet", "--batch-size", "16",
                                         "--concurrency", "4"};
  fake_.delay_ms = 20;  // ~3,200 scenes/s: the kill lands mid-way
  const pid_t first = Spawn(args, log);
  ASSERT_GT(first, 0);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (LineCount(out) < 1000 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(kill(first, SIGKILL), 0);
  int status = 0;
  waitpid(first, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  const size_t written = LineCount(out);
  ASSERT_LT(written, static_cast<size_t>(kScenes)) << "the run finished before the kill";
  {
    // A write torn by the kill, as a crash inside fwrite leaves it.
    std::ofstream torn(out, std::ios::binary | std::ios::app);
    torn << "{\"scene_id\":\"scene-4999\",\"route\":\"CERT";
  }
  RerunAndExpectEverySceneOnce(args, log, out, kScenes);
}

// Property: wherever the run is stopped -- SIGKILL at a random time (before
// the first answer, mid-way or after the end), with or without the output
// then cut at a random byte, or a finished output cut at a random byte --
// the rerun leaves every scene exactly once, without error, and every line
// whole. Seeded (GRACE_PROPERTY_SEED); a failure names the seed and trial.
TEST_F(BatchRunnerTest, RandomKillOrTruncationThenRerunGivesEverySceneExactlyOnce) {
  const std::string grace = std::string(GRACE_BINARY_DIR) + "/tools/grace";
  ASSERT_TRUE(std::filesystem::exists(grace)) << grace;
  const uint64_t seed = core::proptest::PropertySeed();
  std::mt19937_64 rng(seed);
  constexpr int kScenes = 600;
  constexpr int kTrials = 12;
  const std::string in = dir_ + "/scenes.jsonl";
  std::vector<std::string> lines;
  for (int i = 0; i < kScenes; ++i) lines.push_back(SceneLine("scene-" + std::to_string(i)));
  WriteLines(in, lines);
  const std::string log = dir_ + "/batch.log";
  int killed_midway = 0, cut = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    SCOPED_TRACE("seed " + std::to_string(seed) + " trial " + std::to_string(trial));
    const std::string out = dir_ + "/out-" + std::to_string(trial) + ".jsonl";
    const std::vector<std::string> args = {grace, "batch", "--orchestrator", "127.0.0.1:" + std::to_string(port_),
                                           "--in", in, "--out", out, "--quiet", "--batch-size",
                                           std::to_string(1 + rng() % 32), "--concurrency",
                                           std::to_string(1 + rng() % 4)};
    const bool kill_it = trial % 3 != 2;  // two in three trials kill, the rest cut a finished file
    int status = 0;
    fake_.delay_ms = kill_it ? 10 : 0;
    const pid_t first = Spawn(args, log);
    ASSERT_GT(first, 0);
    if (kill_it) {
      // 0..600 ms: a 600-scene run at 10 ms a batch takes about 0.2-2 s here.
      std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 600));
      kill(first, SIGKILL);
    }
    waitpid(first, &status, 0);
    const size_t written = LineCount(out);
    if (kill_it && WIFSIGNALED(status) && written < static_cast<size_t>(kScenes)) ++killed_midway;
    if (!kill_it || rng() % 2) {
      // Cut at a random byte, as a crash inside fwrite or a full disk leaves it.
      std::error_code ec;
      const auto size = std::filesystem::file_size(out, ec);
      if (!ec && size > 0) {
        std::filesystem::resize_file(out, rng() % (size + 1));
        ++cut;
      }
    }
    RerunAndExpectEverySceneOnce(args, log, out, kScenes);
    if (HasFatalFailure()) return;
  }
  std::cout << kTrials << " trials: " << killed_midway << " killed mid-way, " << cut << " outputs cut at a random byte\n";
  // Most kills must land mid-way, or the property was not exercised.
  EXPECT_GE(killed_midway, 3) << "of " << kTrials << " trials";
}

}  // namespace
}  // namespace grace::client
