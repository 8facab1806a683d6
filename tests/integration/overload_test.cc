// Overload at twice the measured capacity against a real orchestrator with
// --max-inflight (the four services, sim LLM): what does not depend on the
// machine's speed is checked (no crash, every refusal RESOURCE_EXHAUSTED and
// fast, no other error, the orchestrator's memory bounded); the served p99
// against the unloaded p99 is printed, not asserted (README "Reliability"
// gives the median of 3 runs of `grace bench assess --mode overload`).
#include <gtest/gtest.h>

#include <iostream>

#include "tests/integration/test_support.h"
#include "tools/grace/client/overload.h"
#include "tools/grace/client/process.h"

namespace grace::itest {
namespace {

TEST(Overload, TwiceCapacityRefusesFastAndServesTheRest) {
  GRACE_REQUIRE_STACK(f);
  const std::string dir = TestDir("overload");
  StackSpec spec;
  spec.orchestrator_args = {"--max-inflight", "8"};
  auto stack = StartStack(f, dir, spec);
  ASSERT_TRUE(stack.ok()) << stack.status().ToString();
  client::OverloadOptions o;
  o.load.target = (*stack)->orchestrator().address();
  o.load.pool = FixtureScenes(f, 200);
  o.load.duration_s = 3;
  o.load.warmup_s = 0.5;
  o.load.runs = 1;
  o.load.connections = 2;
  o.load.deadline_ms = 10000;  // a served call is slow on a loaded machine, never failed
  o.capacity_concurrency = 8;  // = --max-inflight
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
  EXPECT_LT(rss, 100 << 20) << "orchestrator RSS " << rss / (1 << 20) << " MiB";
  RecordProperty("served_p99_over_unloaded_p99", std::to_string(report->p99_ratio));
  std::cout << "orchestrator RSS after overload: " << rss / 1024 << " KiB\n";
}

}  // namespace
}  // namespace grace::itest
