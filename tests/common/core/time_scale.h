// Wall-clock upper bounds in tests, scaled under the sanitizers: a TSan or
// ASan build runs the same code several times slower, so a bound such as
// "answers within 300 ms of the deadline" measures the sanitizer and the
// machine's load, not the code. scripts/test-sanitizers.sh sets
// GRACE_TEST_TIME_SCALE; the normal suite leaves it unset (factor 1), so
// the bounds there are the ones the tests state.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

namespace grace::test_time {

// GRACE_TEST_TIME_SCALE, a factor in [1, 50]; anything else is a mistake in
// the environment, reported once and read as 1 (the strict bound).
inline double TimeScale() {
  static const double scale = [] {
    const char* v = std::getenv("GRACE_TEST_TIME_SCALE");
    if (v == nullptr || *v == '\0') return 1.0;
    char* end = nullptr;
    const double f = std::strtod(v, &end);
    if (end == v || *end != '\0' || !(f >= 1.0 && f <= 50.0)) {
      std::fprintf(stderr, "GRACE_TEST_TIME_SCALE='%s': expected a number in [1, 50]; using 1\n", v);
      return 1.0;
    }
    return f;
  }();
  return scale;
}

// An upper bound in milliseconds, scaled.
inline double ScaledMs(double ms) { return ms * TimeScale(); }

}  // namespace grace::test_time
