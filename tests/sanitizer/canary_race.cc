// The TSan canary: two threads increment one plain int without a lock, in
// project code. Expected to die with "data race" naming PlantedRace
// (check_canary.sh), under the suite's own suppressions.
#include <cstdio>
#include <thread>

namespace {

int g_counter = 0;

[[gnu::noinline]] void PlantedRace() {
  for (int i = 0; i < 10000; ++i) ++g_counter;
}

}  // namespace

int main() {
  std::thread a(PlantedRace);
  std::thread b(PlantedRace);
  a.join();
  b.join();
  std::printf("counter %d\n", g_counter);
  return 0;
}
