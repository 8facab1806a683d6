#include "tools/grace/client/cpu_affinity.h"

#include <sched.h>

#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace grace::client {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::vector<int> Allowed() {
  cpu_set_t set;
  CPU_ZERO(&set);
  sched_getaffinity(0, sizeof set, &set);
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &set)) cpus.push_back(c);
  }
  return cpus;
}

TEST(CpuAffinityTest, ParsesListsAndRangesOfAllowedCpus) {
  const std::vector<int> allowed = Allowed();
  ASSERT_FALSE(allowed.empty());
  const int first = allowed.front();
  auto one = ParseCpuList(std::to_string(first), "--service-cpus");
  ASSERT_TRUE(one.ok()) << one.status().message();
  EXPECT_THAT(*one, ElementsAre(first));
  // A repeated CPU and a one-CPU range give it once.
  auto repeated = ParseCpuList(std::to_string(first) + "," + std::to_string(first) + "-" + std::to_string(first),
                               "--service-cpus");
  ASSERT_TRUE(repeated.ok()) << repeated.status().message();
  EXPECT_THAT(*repeated, ElementsAre(first));
  if (allowed.size() >= 2 && allowed[1] == first + 1) {
    auto range = ParseCpuList(std::to_string(first) + "-" + std::to_string(first + 1), "--client-cpus");
    ASSERT_TRUE(range.ok()) << range.status().message();
    EXPECT_THAT(*range, ElementsAre(first, first + 1));
    EXPECT_EQ(CpuListText(*range), std::to_string(first) + "," + std::to_string(first + 1));
  }
}

TEST(CpuAffinityTest, BadListsNameTheFlagAndTheValue) {
  for (const std::string bad : {"", "x", "1,", "-1", "2-1", "0x1", "99999"}) {
    auto r = ParseCpuList(bad, "--client-cpus");
    ASSERT_FALSE(r.ok()) << "'" << bad << "' was accepted";
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(r.status().message(), HasSubstr("--client-cpus"));
  }
  // A CPU this process may not use (one past the highest allowed) is refused.
  const int beyond = Allowed().back() + 1;
  auto r = ParseCpuList(std::to_string(beyond), "--service-cpus");
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("CPU " + std::to_string(beyond) + " is not one this process may use"));
}

TEST(CpuAffinityTest, PinningBindsThreadsStartedBeforeAndAfter) {
  const std::vector<int> allowed = Allowed();
  const int target = allowed.back();
  std::vector<int> before_pin, after_pin;
  // A thread that exists before the pin.
  std::atomic<bool> pinned{false};
  std::thread early([&] {
    while (!pinned) std::this_thread::yield();
    cpu_set_t set;
    sched_getaffinity(0, sizeof set, &set);
    for (int c = 0; c < CPU_SETSIZE; ++c) {
      if (CPU_ISSET(c, &set)) before_pin.push_back(c);
    }
  });
  ASSERT_TRUE(PinThisProcess({target}).ok());
  pinned = true;
  early.join();
  std::thread late([&] {
    cpu_set_t set;
    sched_getaffinity(0, sizeof set, &set);
    for (int c = 0; c < CPU_SETSIZE; ++c) {
      if (CPU_ISSET(c, &set)) after_pin.push_back(c);
    }
  });
  late.join();
  EXPECT_THAT(before_pin, ElementsAre(target));
  EXPECT_THAT(after_pin, ElementsAre(target));
  // Back to every CPU for whatever runs next in this process.
  ASSERT_TRUE(PinThisProcess(allowed).ok());
}

}  // namespace
}  // namespace grace::client
