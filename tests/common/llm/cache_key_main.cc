// Helper process of cache_key_test.cc: reads key requests (one per line,
// cache_key_request.h) from stdin and prints each one's cache key in hex,
// or "error: ..." for a line it cannot read.
#include <iostream>
#include <string>

#include "tests/common/llm/cache_key_request.h"

int main() {
  std::ios::sync_with_stdio(false);
  for (std::string line; std::getline(std::cin, line);) {
    auto request = grace::llm::keytest::FromLine(line);
    if (!request.ok()) {
      std::cout << "error: " << request.status().ToString() << "\n";
      continue;
    }
    auto key = grace::llm::keytest::KeyOf(*request);
    std::cout << (key.ok() ? key->Hex() : "error: " + key.status().ToString()) << "\n";
  }
  return 0;
}
