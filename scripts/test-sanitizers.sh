#!/usr/bin/env bash
# The sanitizer suites (README "Proof of robustness"), run by .ci/run after
# scripts/test.sh.
#   bash scripts/test-sanitizers.sh [build|test] [asan|tsan|all]    (default: both phases, all)
# build / test: only that phase (.ci/run builds in the background while the
# tests before run, then tests; without a phase, each suite builds then tests).
# asan: AddressSanitizer + UBSan build in build-asan (GRACE_ASAN_BUILD_DIR),
#       clang by default (below), the whole ctest suite minus the exclusions
#       below.
# tsan: ThreadSanitizer build in build-tsan (GRACE_TSAN_BUILD_DIR) of only
#       the concurrent parts (common/llm, common/rpc, the services, the
#       orchestrator, the integration tests) and their tests.
# Every sanitizer report goes to a file under <build>/sanitizer-logs (child
# processes too: the integration tests' services inherit the options), and a
# suite passes only when ctest passes AND no report file was written, so a
# report in a service process that the test itself did not notice still
# fails the suite. Each suite also runs its canary (tests/sanitizer): a
# planted defect that must be caught, named in the report.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
phase=both
case "${1:-}" in build|test) phase=$1; shift ;; esac
what=${1:-all}
case "$what" in asan|tsan|all) ;; *) echo "usage: $0 [build|test] [asan|tsan|all]" >&2; exit 2 ;; esac

# Tests' wall-clock upper bounds are multiplied by this under the sanitizers
# (tests/common/core/time_scale.h): the same code runs several times slower
# there, and such a bound would measure the sanitizer, not the code.
export GRACE_TEST_TIME_SCALE=${GRACE_TEST_TIME_SCALE:-4}

# ctest -L pattern for these binaries and the canary.
label_pattern() { echo "^($(IFS='|'; echo "$*")|sanitizer_canary)\$"; }
supp=$repo/tests/sanitizer

# Fails unless the canary test is registered in this build: a suite whose
# canary silently stopped being built would no longer prove anything.
check_canary_registered() {
  local build=$1 name=$2 test=$3
  if ! (cd "$build" && ctest -N -R "^$test\$" | grep -q "Total Tests: 1"); then
    echo "$name: the canary test $test is not in $build" >&2
    return 1
  fi
}

# Fails when a report file exists; prints the reports. TSan's files go
# through tests/sanitizer/triage_tsan.py, which lets one exact third-party
# shape through (gRPC's tag dispatch against gRPC's own write whose stack TSan
# could not restore, so tsan.supp cannot name it) and fails on anything else.
check_logs() {
  local logs=$1 name=$2
  if [ "$name" = tsan ] && compgen -G "$logs/*" >/dev/null; then
    python3 "$supp/triage_tsan.py" "$logs"/* || { echo "$name: unexplained sanitizer reports (above)" >&2; return 1; }
    echo "$name: only the known gRPC tag-dispatch report (triage_tsan.py)"
    return 0
  fi
  if compgen -G "$logs/*" >/dev/null; then
    echo "$name: sanitizer reports written (the suite fails even where ctest passed):" >&2
    for f in "$logs"/*; do echo "== $f" >&2; head -60 "$f" >&2; done
    return 1
  fi
  echo "$name: no sanitizer report"
}

asan_build=${GRACE_ASAN_BUILD_DIR:-$repo/build-asan}
tsan_build=${GRACE_TSAN_BUILD_DIR:-$repo/build-tsan}

build_asan() {
  local t0=$SECONDS
  # Benchmarks are not tests: not built (GRACE_BENCHMARKS=OFF).
  # clang when it is installed (.ci/packages.txt has it, for the fuzz
  # targets): this build's cold compile is CI's longest step, and gcc's UBSan
  # doubles it. Five of the heaviest sources at -O1 -g1, CPU seconds: gcc
  # -fsanitize=address,undefined 160, gcc address alone 75, clang
  # address,undefined 92. GRACE_ASAN_CXX picks another compiler.
  local cxx=${GRACE_ASAN_CXX:-}
  if [ -z "$cxx" ]; then cxx=$(command -v clang++ || command -v c++); fi
  GRACE_BUILD_DIR=$asan_build GRACE_CMAKE_ARGS="-DCMAKE_CXX_COMPILER=$cxx -DGRACE_SANITIZE=ON -DGRACE_BENCHMARKS=OFF ${GRACE_CMAKE_ARGS:-}" \
    bash "$repo/scripts/setup.sh" || return 1
  echo "asan: build with $cxx took $((SECONDS - t0)) s"
}

test_asan() {
  local build=$asan_build
  local logs=$build/sanitizer-logs
  rm -rf "$logs" && mkdir -p "$logs"
  # Excluded, with why:
  #   deploy_flags: checks that each runtime image installs the libraries the
  #     binaries load (ldd); sanitized binaries load libasan/libubsan, which
  #     no image has, by design. It runs in the normal suite.
  #   label containers: the podman compose stack, whose images are made from
  #     the normal build's binaries; it runs in the normal suite.
  #   Soak.*: its pass criterion is resident memory, which ASan's quarantine
  #     (freed memory held back to catch use-after-free) makes grow by design.
  local exclude='^deploy_flags$|^Soak\.'
  # errexit does not apply inside a function called with ||: keep the codes.
  local t1=$SECONDS rc=0
  (
    cd "$build"
    # One log_path for both: clang links ASan and UBSan as one runtime, which
    # reads its common flags from both variables (UBSAN_OPTIONS last), so
    # ASan's reports would go to UBSan's path anyway. The report names its
    # sanitizer.
    export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:log_path=$logs/report:detect_stack_use_after_return=0${GRACE_ASAN_OPTIONS:+:$GRACE_ASAN_OPTIONS}"
    export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:log_path=$logs/report"
    export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
    ctest --output-on-failure -j "${GRACE_TEST_JOBS:-2}" -LE containers -E "$exclude"
  ) || rc=1
  echo "asan: tests took $((SECONDS - t1)) s"
  check_canary_registered "$build" asan sanitizer_canary_asan || rc=1
  check_logs "$logs" asan || rc=1
  return $rc
}

# The tests of the concurrent parts, by binary (tests/CMakeLists.txt labels
# each GoogleTest test with its binary's name).
tsan_tests=(
  llm_openai_backend_test llm_cache_test llm_labeller_test llm_prompt_key_memo_test llm_worker_pool_test
  llm_redis_cache_test llm_rate_limiter_test llm_prompt_test
  rpc_test rpc_transport_security_test
  gate_service_test llm_service_test llm_process_test autoencoder_service_test
  orchestrator_service_test orchestrator_ask_rate_test
  integration_routes_test integration_resilience_test integration_mannersdb_routes_test
  integration_limits_test integration_interactive_test integration_cancellation_test integration_overload_test
)
# Not here: integration_soak_test (its criterion is resident memory, and
# TSan's shadow memory grows with what the process touches), and
# integration_security_test (a Python script, no binary label to select it
# by; the TLS reload it drives is in rpc_transport_security_test).

build_tsan() {
  local t0=$SECONDS
  # Only what those tests need (the integration tests depend on the service
  # binaries and `grace`), the canary and the protobuf header check.
  GRACE_BUILD_DIR=$tsan_build GRACE_CMAKE_ARGS="-DGRACE_TSAN=ON -DGRACE_BENCHMARKS=OFF ${GRACE_CMAKE_ARGS:-}" \
    GRACE_BUILD_TARGETS="${tsan_tests[*]} sanitizer_canary_race sanitizer_canary_handler_race sanitizer_protobuf_map_abi" \
    bash "$repo/scripts/setup.sh" || return 1
  echo "tsan: build took $((SECONDS - t0)) s"
}

test_tsan() {
  local build=$tsan_build
  local logs=$build/sanitizer-logs
  rm -rf "$logs" && mkdir -p "$logs"
  local labels
  labels=$(label_pattern "${tsan_tests[@]}")
  # errexit does not apply inside a function called with ||: keep the codes.
  local t1=$SECONDS rc=0
  (
    cd "$build"
    # ignore_noninstrumented_modules: Debian's gRPC, protobuf and Abseil are
    # not built with TSan, so the memcpy/free interceptors called from them
    # would record accesses whose synchronisation TSan cannot see (see
    # tsan.supp for the rest). history_size=7 (the most: 4M accesses per
    # thread, default 128K): tsan.supp's entries name gRPC's frames in the
    # earlier access's stack too (often an object built long before), and a
    # stack TSan failed to restore matches nothing.
    # halt_on_error=0 and exitcode=0: a report does not end the process;
    # the suite judges the report files afterwards (check_logs), so the one
    # known gRPC shape that tsan.supp cannot match (an earlier stack TSan
    # could not restore) does not fail a test, and every other report fails
    # the suite.
    export TSAN_OPTIONS="halt_on_error=0:exitcode=0:second_deadlock_stack=1:history_size=7:ignore_noninstrumented_modules=1:suppressions=$supp/tsan.supp:log_path=$logs/tsan${GRACE_TSAN_OPTIONS:+:$GRACE_TSAN_OPTIONS}"
    ctest --output-on-failure -j "${GRACE_TEST_JOBS:-2}" -L "$labels" ${GRACE_TSAN_CTEST_ARGS:-}
  ) || rc=1
  echo "tsan: tests took $((SECONDS - t1)) s"
  # The plain-thread race and the three races inside gRPC callbacks (a
  # handler, a reactor, a client call's callback) with the hand-over
  # annotations in place.
  for canary in sanitizer_canary_tsan sanitizer_canary_tsan_handler sanitizer_canary_tsan_reaction \
      sanitizer_canary_tsan_client; do
    check_canary_registered "$build" tsan "$canary" || rc=1
  done
  check_logs "$logs" tsan || rc=1
  return $rc
}

# One suite's phases: a failed build skips its tests.
run() {
  local suite=$1
  case "$phase" in
    build) "build_$suite" ;;
    test) "test_$suite" ;;
    both) "build_$suite" && "test_$suite" ;;
  esac
}

status=0
case "$what" in asan|all) run asan || status=1 ;; esac
case "$what" in tsan|all) run tsan || status=1 ;; esac
exit $status
