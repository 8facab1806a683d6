// L2 on a real redis-server process: one key per entry with a TTL, AUTH with
// a password that never shows in messages, and Redis killed in the middle
// of a run and started again: every lookup is still answered (the backend
// fills in), the circuit breaker opens and closes (metrics show both), and
// no lookup pays a connect timeout while Redis is down.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <prometheus/registry.h>
#include <prometheus/text_serializer.h>

#include "common/llm/l2_cache.h"
#include "common/llm/topk_cache.h"

extern char** environ;

namespace grace::llm {
namespace {

using namespace std::chrono_literals;

int FreePort() {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t n = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
  close(fd);
  return ntohs(a.sin_port);
}

// redis-server on a loopback port, no persistence.
class RedisProcess {
 public:
  RedisProcess(int port, std::string password) : port_(port), password_(std::move(password)) {}
  ~RedisProcess() { Kill(); }
  bool Start() {
    std::vector<std::string> args = {"/usr/bin/redis-server", "--port", std::to_string(port_), "--bind", "127.0.0.1",
                                     "--save", "", "--appendonly", "no", "--loglevel", "warning"};
    if (!password_.empty()) {
      args.push_back("--requirepass");
      args.push_back(password_);
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return false;
    // Ready when it accepts connections.
    for (int i = 0; i < 200; ++i) {
      int fd = socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_port = htons(static_cast<uint16_t>(port_));
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      const bool ok = connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
      close(fd);
      if (ok) return true;
      std::this_thread::sleep_for(10ms);
    }
    return false;
  }
  void Kill() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  std::string spec(const std::string& password) const {
    return "redis://" + (password.empty() ? "" : ":" + password + "@") + "127.0.0.1:" + std::to_string(port_);
  }

 private:
  int port_;
  std::string password_;
  pid_t pid_ = -1;
};

bool HaveRedis() { return std::filesystem::exists("/usr/bin/redis-server"); }

TopK Answer(double a) { return TopKFromProbabilities({a, 1 - a, 0, 0, 0}); }

TEST(RedisCacheTest, PasswordWorksAndIsNeverShown) {
  if (!HaveRedis()) GTEST_SKIP() << "redis-server not installed";
  RedisProcess redis(FreePort(), "s3cret-pw");
  ASSERT_TRUE(redis.Start());
  auto with = OpenL2Cache(redis.spec("s3cret-pw"));
  ASSERT_TRUE(with.ok()) << with.status().ToString();
  EXPECT_THAT((*with)->location(), ::testing::Not(::testing::HasSubstr("s3cret")));
  L2Options from_file;
  from_file.redis_password = "s3cret-pw";
  EXPECT_TRUE(OpenL2Cache(redis.spec(""), from_file).ok());

  auto without = OpenL2Cache(redis.spec(""));
  ASSERT_FALSE(without.ok());
  EXPECT_EQ(without.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(without.status().message(), ::testing::HasSubstr("NOAUTH"));
  EXPECT_THAT(without.status().message(), ::testing::HasSubstr("--redis-password-file"));
  auto wrong = OpenL2Cache(redis.spec("not-it"));
  ASSERT_FALSE(wrong.ok());
  EXPECT_THAT(wrong.status().message(), ::testing::HasSubstr("AUTH"));
  EXPECT_THAT(wrong.status().message(), ::testing::Not(::testing::HasSubstr("not-it")));
  auto bad_port = OpenL2Cache("redis://:s3cret-pw@127.0.0.1:notaport");
  ASSERT_FALSE(bad_port.ok());
  EXPECT_THAT(bad_port.status().message(), ::testing::Not(::testing::HasSubstr("s3cret")));
  EXPECT_EQ(RedactL2Spec("redis://:pw@h:1/2"), "redis://***@h:1/2");
}

TEST(RedisCacheTest, OneKeyPerEntryWithATtl) {
  if (!HaveRedis()) GTEST_SKIP() << "redis-server not installed";
  RedisProcess redis(FreePort(), "");
  ASSERT_TRUE(redis.Start());
  L2Options options;
  options.redis_ttl_seconds = 600;
  auto l2 = OpenL2Cache(redis.spec(""), options);
  ASSERT_TRUE(l2.ok()) << l2.status().ToString();
  for (int i = 0; i < 3; ++i) {
    CacheRecord r{"m", "t@1", 5, "prompt " + std::to_string(i), Answer(0.25), 1};
    ASSERT_TRUE((*l2)->Put(r.Key(), r).ok());
  }
  auto n = (*l2)->Count();
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, 3);
  CacheRecord r0{"m", "t@1", 5, "prompt 0", Answer(0.25), 1};
  auto got = (*l2)->Get(r0.Key());
  ASSERT_TRUE(got.ok() && got->has_value());
  int records = 0;
  EXPECT_TRUE((*l2)->ForEach([&](const CacheRecord&) {
                    ++records;
                    return Status::Ok();
                  }).ok());
  EXPECT_EQ(records, 3);
  // Each entry is its own key with a TTL (redis-cli as an outside check).
  const std::string port = redis.spec("").substr(redis.spec("").rfind(':') + 1);
  const std::string key = "grace:llm:topk:" + r0.Key().Hex();
  FILE* p = popen(("redis-cli -p " + port + " TTL " + key).c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[64] = {0};
  fgets(buf, sizeof buf, p);
  pclose(p);
  const int ttl = std::atoi(buf);
  EXPECT_GT(ttl, 500) << buf;
  EXPECT_LE(ttl, 600);
}

TEST(RedisCacheTest, RedisKilledMidRunAndRestartedLosesNoLookup) {
  if (!HaveRedis()) GTEST_SKIP() << "redis-server not installed";
  const int port = FreePort();
  auto redis = std::make_unique<RedisProcess>(port, "");
  ASSERT_TRUE(redis->Start());
  auto l2 = OpenL2Cache(redis->spec(""));
  ASSERT_TRUE(l2.ok()) << l2.status().ToString();
  auto registry = std::make_shared<prometheus::Registry>();
  auto metrics = std::make_shared<LlmMetrics>(registry, "test");
  // L1 off, so every lookup goes to L2 (or the backend).
  TopKCache cache(0, 0ms, std::move(*l2), metrics);
  int backend_calls = 0;
  auto compute = [&]() -> StatusOr<TopK> {
    ++backend_calls;
    return Answer(0.5);
  };
  std::vector<double> outage_ms;
  bool saw_open = false;
  int i = 0;
  auto lookup = [&](bool outage) {
    const std::string prompt = "p" + std::to_string(i++ % 200);  // outlives the subject's views
    CacheSubject subject{"m", "t@1", prompt, 5};
    const auto begin = std::chrono::steady_clock::now();
    auto got = cache.GetOrCompute(subject, subject.Key(), compute);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
    EXPECT_TRUE(got.ok()) << got.status().ToString();
    if (outage) outage_ms.push_back(ms);
    saw_open = saw_open || cache.l2_circuit_open();
  };
  for (int k = 0; k < 300; ++k) lookup(false);
  redis->Kill();
  for (int k = 0; k < 2000; ++k) {
    lookup(true);
    if (k % 100 == 0) std::this_thread::sleep_for(20ms);  // lets the breaker probe now and then
  }
  EXPECT_TRUE(saw_open);
  EXPECT_TRUE(cache.l2_circuit_open());
  redis = std::make_unique<RedisProcess>(port, "");
  ASSERT_TRUE(redis->Start());
  const auto until = std::chrono::steady_clock::now() + 15s;
  while (cache.l2_circuit_open() && std::chrono::steady_clock::now() < until) {
    lookup(false);
    std::this_thread::sleep_for(20ms);
  }
  EXPECT_FALSE(cache.l2_circuit_open()) << "the circuit did not close after Redis came back";
  std::sort(outage_ms.begin(), outage_ms.end());
  const double p99 = outage_ms[outage_ms.size() * 99 / 100];
  EXPECT_LT(p99, 300) << "p99 lookup during the outage " << p99 << " ms";
  std::cout << "outage: " << outage_ms.size() << " lookups, p50 " << outage_ms[outage_ms.size() / 2]
            << " ms, p99 " << p99 << " ms, max " << outage_ms.back() << " ms\n";
  const std::string text = prometheus::TextSerializer().Serialize(registry->Collect());
  EXPECT_THAT(text, ::testing::HasSubstr("grace_llm_cache_l2_circuit_changes_total{tier=\"redis\",to=\"open\"}"));
  EXPECT_THAT(text, ::testing::Not(::testing::HasSubstr(
                        "grace_llm_cache_l2_circuit_changes_total{tier=\"redis\",to=\"closed\"} 0")));
  EXPECT_THAT(text, ::testing::HasSubstr("grace_llm_cache_l2_circuit_open{tier=\"redis\"} 0"));
}

}  // namespace
}  // namespace grace::llm
