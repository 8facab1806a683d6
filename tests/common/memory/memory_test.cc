// Preference memory: recall (k nearest within a cut-off, distance and
// recency weights) and both store tiers (a real SQLite file; a real
// redis-server when installed): per-user isolation, cap, TTL, forget.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "common/memory/memory_store.h"
#include "common/memory/recall.h"
#include "tests/services/llm/process_util.h"

namespace grace::memory {
namespace {

constexpr int64_t kDay = 24LL * 3600 * 1000;

MemoryRecord Record(const std::string& user, std::vector<double> features, double label0, int64_t t) {
  MemoryRecord r;
  r.id = NewMemoryId();
  r.user_id = user;
  r.scene_id = "scene-" + std::to_string(t);
  r.features = std::move(features);
  r.labels = core::NeutralLabels();
  r.labels[0] = label0;
  r.created_unix_ms = t;
  return r;
}

TEST(Recall, NearestWithinTheCutOffWeightedByDistanceAndAge) {
  const int64_t now = 100 * kDay;
  std::vector<MemoryRecord> m{Record("u", {0, 0}, 1.0, now), Record("u", {0.3, 0}, 0.0, now),
                              Record("u", {5, 5}, 0.0, now)};
  RecallOptions o;
  o.k = 3;
  o.max_distance = 0.5;
  const std::vector<double> at{0.0, 0.0};
  auto r = Recall(m, at, now, o);
  ASSERT_TRUE(r.has_value());
  // The far memory is beyond the cut-off; the exact one weighs 1, the
  // other 1 - 0.212 / 0.5.
  ASSERT_EQ(r->ids.size(), 2u);
  EXPECT_EQ(r->ids[0], m[0].id);
  const double w1 = 1.0 - FeatureDistance(m[1].features, at) / 0.5;
  EXPECT_NEAR(r->labels[0], 1.0 / (1.0 + w1), 1e-12);
  EXPECT_DOUBLE_EQ(r->labels[3], 0.5);
  EXPECT_DOUBLE_EQ(r->nearest_distance, 0.0);
  // k = 1 keeps the nearest only.
  o.k = 1;
  r = Recall(m, at, now, o);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->ids.size(), 1u);
  EXPECT_DOUBLE_EQ(r->labels[0], 1.0);
  // Nothing close enough.
  EXPECT_FALSE(Recall(m, std::vector<double>{2.0, 2.0}, now, o).has_value());
  // Another feature length is never similar.
  EXPECT_FALSE(Recall(m, std::vector<double>{0.0}, now, o).has_value());
}

TEST(Recall, OlderMemoriesWeighLess) {
  const int64_t now = 100 * kDay;
  RecallOptions o;
  o.k = 2;
  o.half_life_ms = 10 * kDay;
  // Same distance: the new "yes" and a 10-day-old "no" (half weight).
  std::vector<MemoryRecord> m{Record("u", {0.1}, 1.0, now), Record("u", {-0.1}, 0.0, now - 10 * kDay)};
  auto r = Recall(m, std::vector<double>{0.0}, now, o);
  ASSERT_TRUE(r.has_value());
  EXPECT_NEAR(r->labels[0], 1.0 / 1.5, 1e-9);
}

void ExerciseStore(MemoryStore& store) {
  const int64_t now = 1000 * kDay;
  ASSERT_TRUE(store.Forget("alice").ok());
  ASSERT_TRUE(store.Forget("bob").ok());
  const MemoryRecord a1 = Record("alice", {1, 2, 3}, 1.0, now - 2);
  const MemoryRecord a2 = Record("alice", {1, 2, 4}, 0.0, now - 1);
  const MemoryRecord b1 = Record("bob", {1, 2, 3}, 0.0, now);
  ASSERT_TRUE(store.Add(a1).ok());
  ASSERT_TRUE(store.Add(a2).ok());
  ASSERT_TRUE(store.Add(b1).ok());
  auto alice = store.List("alice", now);
  ASSERT_TRUE(alice.ok()) << alice.status().ToString();
  ASSERT_EQ(alice->size(), 2u);
  EXPECT_EQ((*alice)[0].id, a2.id);  // newest first
  EXPECT_EQ((*alice)[1].id, a1.id);
  EXPECT_EQ((*alice)[1].features, a1.features);
  EXPECT_EQ((*alice)[1].labels, a1.labels);
  EXPECT_EQ((*alice)[1].scene_id, a1.scene_id);
  for (const auto& r : *alice) EXPECT_EQ(r.user_id, "alice");
  // The cap (3 in these stores) drops the oldest.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(store.Add(Record("alice", {0}, 0.5, now + i)).ok());
  alice = store.List("alice", now + 10);
  ASSERT_TRUE(alice.ok());
  EXPECT_EQ(alice->size(), 3u);
  for (const auto& r : *alice) EXPECT_NE(r.id, a1.id);
  // The TTL (10 days): listed later, bob's memory is gone.
  auto bob = store.List("bob", now + 11 * kDay);
  ASSERT_TRUE(bob.ok());
  EXPECT_TRUE(bob->empty());
  // Forget removes one user only.
  ASSERT_TRUE(store.Add(Record("bob", {0}, 1.0, now)).ok());
  auto removed = store.Forget("alice");
  ASSERT_TRUE(removed.ok());
  EXPECT_EQ(*removed, 3);
  EXPECT_TRUE(store.List("alice", now)->empty());
  EXPECT_EQ(store.List("bob", now)->size(), 1u);
  // A user id that is a prefix or pattern of another is its own user.
  EXPECT_TRUE(store.List("bo", now)->empty());
  EXPECT_TRUE(store.List("*", now)->empty());
}

MemoryLimits TestLimits() {
  MemoryLimits l;
  l.per_user_cap = 3;
  l.ttl_ms = 10 * kDay;
  return l;
}

TEST(MemoryStore, SqliteFileKeepsUsersApartAndSurvivesReopening) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("grace_memory_test_" + std::to_string(::getpid()) + "/memory.sqlite"))
                               .string();
  std::filesystem::remove_all(std::filesystem::path(path).parent_path());
  {
    auto store = OpenMemoryStore("sqlite:" + path, TestLimits());
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    EXPECT_EQ((*store)->kind(), "sqlite");
    ExerciseStore(**store);
  }
  auto reopened = OpenMemoryStore("sqlite:" + path, TestLimits());
  ASSERT_TRUE(reopened.ok());
  EXPECT_EQ((*reopened)->List("bob", 1000 * kDay)->size(), 1u);
  std::filesystem::remove_all(std::filesystem::path(path).parent_path());
}

TEST(MemoryStore, RedisServer) {
  const std::string redis = testing::FindRedisServer();
  if (redis.empty()) GTEST_SKIP() << "redis-server is not installed (apt-get install redis-server)";
  const int port = testing::FreePort();
  const std::string log = (std::filesystem::temp_directory_path() / ("grace_memory_redis_" + std::to_string(::getpid()) + ".log")).string();
  testing::ChildProcess server({redis, "--port", std::to_string(port), "--bind", "127.0.0.1", "--save", "",
                                "--appendonly", "no"},
                               log);
  for (int i = 0; i < 200 && !testing::RedisAnswers(port); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(testing::RedisAnswers(port)) << server.Log();
  auto store = OpenMemoryStore("redis://127.0.0.1:" + std::to_string(port), TestLimits());
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  EXPECT_EQ((*store)->kind(), "redis");
  ExerciseStore(**store);
}

// The Redis tier takes a password (in the spec or from a password file, as
// the LLM cache does); a wrong or missing one is FAILED_PRECONDITION that
// says where the password comes from and never shows it.
TEST(MemoryStore, RedisServerWithPassword) {
  const std::string redis = testing::FindRedisServer();
  if (redis.empty()) GTEST_SKIP() << "redis-server is not installed (apt-get install redis-server)";
  const int port = testing::FreePort();
  const std::string log =
      (std::filesystem::temp_directory_path() / ("grace_memory_redis_pw_" + std::to_string(::getpid()) + ".log")).string();
  testing::ChildProcess server({redis, "--port", std::to_string(port), "--bind", "127.0.0.1", "--save", "",
                                "--appendonly", "no", "--requirepass", "memory-s3cret"},
                               log);
  // Ready when it accepts the password (PING without it is refused).
  const std::string at = "127.0.0.1:" + std::to_string(port);
  auto in_spec = OpenMemoryStore("redis://:memory-s3cret@" + at, TestLimits());
  for (int i = 0; i < 200 && !in_spec.ok(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    in_spec = OpenMemoryStore("redis://:memory-s3cret@" + at, TestLimits());
  }
  ASSERT_TRUE(in_spec.ok()) << in_spec.status().ToString() << server.Log();
  EXPECT_EQ((*in_spec)->location().find("s3cret"), std::string::npos) << (*in_spec)->location();
  ExerciseStore(**in_spec);
  auto from_file = OpenMemoryStore("redis://" + at, TestLimits(), "--memory", "grace:memory2:", "memory-s3cret");
  ASSERT_TRUE(from_file.ok()) << from_file.status().ToString();
  auto missing = OpenMemoryStore("redis://" + at, TestLimits());
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(missing.status().message().find("--memory-password-file"), std::string::npos) << missing.status().message();
  auto wrong = OpenMemoryStore("redis://:not-it@" + at, TestLimits());
  ASSERT_FALSE(wrong.ok());
  EXPECT_EQ(wrong.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(wrong.status().message().find("not-it"), std::string::npos) << wrong.status().message();
}

TEST(MemoryStore, Errors) {
  EXPECT_EQ(OpenMemoryStore("none", {}).value(), nullptr);
  auto bad = OpenMemoryStore("postgres://x", {});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("--memory"), std::string::npos);
  MemoryLimits zero;
  zero.per_user_cap = 0;
  EXPECT_EQ(OpenMemoryStore("none", zero).status().code(), StatusCode::kInvalidArgument);
  auto unreachable = OpenMemoryStore("redis://127.0.0.1:1", {});
  ASSERT_FALSE(unreachable.ok());
  EXPECT_EQ(unreachable.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(unreachable.status().message().find("127.0.0.1:1"), std::string::npos);
  // A file that is not a database.
  const std::string junk = (std::filesystem::temp_directory_path() / ("grace_memory_junk_" + std::to_string(::getpid()))).string();
  { std::ofstream(junk) << "not sqlite at all, definitely not a database header................................"; }
  auto not_db = OpenMemoryStore("sqlite:" + junk, {});
  EXPECT_EQ(not_db.status().code(), StatusCode::kFailedPrecondition);
  std::filesystem::remove(junk);
  EXPECT_EQ(ParseMemory("{", "x").status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(ParseMemory(R"({"id":"a","user_id":"u","features":[],"labels":[1],"created_unix_ms":1})", "x").status().code(),
            StatusCode::kDataLoss);
}

}  // namespace
}  // namespace grace::memory
