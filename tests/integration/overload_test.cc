// Overload at twice the measured capacity against a real orchestrator with
// --max-inflight (the four services, sim LLM), in the configuration of the
// README's figure: the services on one CPU, this load generator on another
// (when there are two), one call in flight per serving core. What does not
// depend on the machine's speed is checked (no crash, every refusal
// RESOURCE_EXHAUSTED and fast, no other error, the orchestrator's memory
// bounded); the served p99 against the unloaded p99 is printed, not
// asserted (README "Reliability" gives the medians of `grace bench assess
// --mode overload`).
#include <sched.h>

#include <gtest/gtest.h>

#include <iostream>

#include "tests/integration/test_support.h"
#include "tools/grace/client/cpu_affinity.h"
#include "tools/grace/client/overload.h"
#include "tools/grace/client/process.h"

namespace grace::itest {
namespace {

TEST(Overload, TwiceCapacityRefusesFastAndServesTheRest) {
  GRACE_REQUIRE_STACK(f);
  const std::string dir = TestDir("overload");
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  ASSERT_EQ(sched_getaffinity(0, sizeof allowed, &allowed), 0);
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &allowed)) cpus.push_back(c);
  }
  const bool apart = cpus.size() >= 2;
  StackSpec spec;
  if (apart) spec.cpus = {cpus.front()};
  const int limit = static_cast<int>(spec.cpus.empty() ? cpus.size() : spec.cpus.size());
  spec.orchestrator_args = {"--max-inflight", std::to_string(limit)};
  auto stack = StartStack(f, dir, spec);
  ASSERT_TRUE(stack.ok()) << stack.status().ToString();
  if (apart) {
    ASSERT_TRUE(client::PinThisProcess(std::vector<int>(cpus.begin() + 1, cpus.end())).ok());
  }
  client::OverloadOptions o;
  o.load.target = (*stack)->orchestrator().address();
  o.load.pool = FixtureScenes(f, 200);
  o.load.duration_s = 3;
  o.load.warmup_s = 0.5;
  o.load.runs = 1;
  o.load.connections = 2;
  o.load.deadline_ms = 10000;  // a served call is slow on a loaded machine, never failed
  o.capacity_concurrency = limit;  // = --max-inflight
  o.factor = 2;
  auto report = client::RunOverload(o);
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  std::cout << report->ToText() << std::flush;
  const client::OverloadRun& r = report->median;
  EXPECT_TRUE((*stack)->orchestrator().Running()) << "the orchestrator died under overload";
  EXPECT_GT(r.served, 0);
  EXPECT_EQ(r.other_errors, 0) << report->ToJson().dump();
  EXPECT_EQ(r.not_sent, 0);
  EXPECT_GT(r.refused, 0) << "2x capacity was never refused: the limit did not act";
  // At once, not after a queue: generous for a shared 2-core machine.
  EXPECT_LT(r.refused_p99_ms, 1000);
  const int64_t rss = client::ResidentBytes((*stack)->orchestrator().pid());
#if !defined(GRACE_ASAN) && !defined(GRACE_TSAN)
  // Not under ASan, whose shadow memory and quarantine (freed blocks held
  // back) are most of the resident memory there (about 460 MiB after this
  // run): the bound would measure the sanitizer, as in limits_test. Nor
  // under TSan (its shadow memory: 216 MiB after this run, the TSan suite).
  EXPECT_LT(rss, 100 << 20) << "orchestrator RSS " << rss / (1 << 20) << " MiB";
#endif
  RecordProperty("served_p99_over_unloaded_p99", std::to_string(report->p99_ratio));
  std::cout << "orchestrator RSS after overload: " << rss / 1024 << " KiB; --max-inflight " << limit
            << (apart ? ", services and load generator on separate CPUs\n" : ", one CPU for all\n");
  if (apart) {
    EXPECT_TRUE(client::PinThisProcess(cpus).ok());
  }
}

}  // namespace
}  // namespace grace::itest
