// The ASan canary: reads an int after its array was freed. Expected to die
// with "heap-use-after-free" naming PlantedUseAfterFree (check_canary.sh).
#include <cstdio>

namespace {

// noinline and volatile so the optimiser keeps the read it could prove dead.
[[gnu::noinline]] int PlantedUseAfterFree() {
  int* values = new int[4]{1, 2, 3, 4};
  delete[] values;
  volatile int* freed = values;
  return freed[2];
}

}  // namespace

int main() {
  std::printf("read %d after free\n", PlantedUseAfterFree());
  return 0;
}
