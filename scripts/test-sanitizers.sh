#!/usr/bin/env bash
# The sanitizer suites (README "Proof of robustness"), run by .ci/run after
# scripts/test.sh.
#   bash scripts/test-sanitizers.sh [asan|tsan|all|ci|ci-asan|ci-tsan]     (default all)
# ci: both suites, each on its CI subset below (asan_ci_tests, tsan_ci_tests):
#     the binaries whose full run under the sanitizer has been seen free of
#     reports, so that CI stays green and inside its hour (README "Proof of
#     robustness" says what is left out and why). asan/tsan/all: everything.
# ci-asan, ci-tsan: one suite on its CI subset.
# asan: AddressSanitizer + UBSan build in build-asan (GRACE_ASAN_BUILD_DIR),
#       the whole ctest suite minus the exclusions below.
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
what=${1:-all}
case "$what" in asan|tsan|all|ci|ci-asan|ci-tsan) ;; *) echo "usage: $0 [asan|tsan|all|ci|ci-asan|ci-tsan]" >&2; exit 2 ;; esac
scope=full
case "$what" in ci*) scope=ci ;; esac

# The CI subsets, by test binary (see the usage above). Grow them as full
# runs of more binaries come out clean.
asan_ci_tests=(core_test rpc_test llm_worker_pool_test llm_rate_limiter_test llm_cache_test llm_prompt_test
  llm_prompt_key_memo_test llm_labeller_test llm_redis_cache_test llm_openai_backend_test llm_cache_key_test
  api_test api_convert_test data_csv_test data_test security_test security_redaction_test memory_test
  store_spec_test gate_service_test autoencoder_service_test llm_service_test orchestrator_service_test
  orchestrator_ask_rate_test cpu_affinity_test data_llm_results_test data_sim_llm_test ml_rbf_kernel_test nn_layers_test
  ml_gate_test rpc_transport_security_test grace_model_test score_cv_test)
# The fuzz corpus replays (ctest label fuzz) join the ASan CI subset: every
# committed corpus goes through its parser under ASan + UBSan on each
# submission (11 compiles on libraries the subset builds anyway).
asan_ci_fuzz_replays=(autoencoder_artifact gate_artifact l2_record mannersdb_csv openai_chat openai_completions
  own_csv own_jsonl proto_request replay)
# The whole suite under ASan (`asan`: the 27 integration tests, eval, batch,
# twin, interactive, llm_process) has run clean, but its cold build and test
# time do not fit CI's hour beside the rest (README "Proof of robustness").
tsan_ci_tests=(rpc_test rpc_transport_security_test llm_worker_pool_test llm_rate_limiter_test llm_cache_test
  llm_redis_cache_test llm_prompt_key_memo_test llm_labeller_test llm_prompt_test llm_openai_backend_test
  gate_service_test llm_service_test autoencoder_service_test orchestrator_service_test orchestrator_ask_rate_test
  integration_resilience_test integration_cancellation_test integration_overload_test integration_interactive_test)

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

# Fails when a report file exists; prints the reports.
check_logs() {
  local logs=$1 name=$2
  if compgen -G "$logs/*" >/dev/null; then
    echo "$name: sanitizer reports written (the suite fails even where ctest passed):" >&2
    for f in "$logs"/*; do echo "== $f" >&2; head -60 "$f" >&2; done
    return 1
  fi
  echo "$name: no sanitizer report"
}

run_asan() {
  local build=${GRACE_ASAN_BUILD_DIR:-$repo/build-asan}
  local t0=$SECONDS
  # Benchmarks are not tests: not built.
  local targets="" select=()
  if [ "$scope" = ci ]; then
    targets="${asan_ci_tests[*]} sanitizer_canary_uaf"
    local f
    for f in "${asan_ci_fuzz_replays[@]}"; do targets+=" fuzz_${f}_replay"; done
    select=(-L "$(label_pattern "${asan_ci_tests[@]}" fuzz)")
  fi
  GRACE_BUILD_DIR=$build GRACE_CMAKE_ARGS="-DGRACE_SANITIZE=ON -DGRACE_BENCHMARKS=OFF ${GRACE_CMAKE_ARGS:-}" \
    GRACE_BUILD_TARGETS="$targets" bash "$repo/scripts/setup.sh" || return 1
  echo "asan: build took $((SECONDS - t0)) s"
  local logs=$build/sanitizer-logs
  rm -rf "$logs" && mkdir -p "$logs"
  # Excluded, with why:
  #   deploy_flags: checks that each runtime image installs the libraries the
  #     binaries load (ldd); sanitized binaries load libasan/libubsan, which
  #     no image has, by design. It runs in the normal suite.
  #   label containers: the podman compose stack, not part of any ctest run
  #     in CI (ctest -LE containers there too).
  #   Soak.*: its pass criterion is resident memory, which ASan's quarantine
  #     (freed memory held back to catch use-after-free) makes grow by design.
  local exclude='^deploy_flags$|^Soak\.'
  # errexit does not apply inside a function called with ||: keep the codes.
  local t1=$SECONDS rc=0
  (
    cd "$build"
    export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:log_path=$logs/asan:detect_stack_use_after_return=0${GRACE_ASAN_OPTIONS:+:$GRACE_ASAN_OPTIONS}"
    export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:log_path=$logs/ubsan"
    export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
    ctest --output-on-failure -j "${GRACE_TEST_JOBS:-2}" -LE containers -E "$exclude" "${select[@]}"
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
  llm_redis_cache_test llm_rate_limiter_test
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

run_tsan() {
  local build=${GRACE_TSAN_BUILD_DIR:-$repo/build-tsan}
  local t0=$SECONDS
  # Only what those tests need (the integration tests depend on the service
  # binaries and `grace`), the canary and the protobuf header check.
  local tests=("${tsan_tests[@]}")
  [ "$scope" = ci ] && tests=("${tsan_ci_tests[@]}")
  GRACE_BUILD_DIR=$build GRACE_CMAKE_ARGS="-DGRACE_TSAN=ON -DGRACE_BENCHMARKS=OFF ${GRACE_CMAKE_ARGS:-}" \
    GRACE_BUILD_TARGETS="${tests[*]} sanitizer_canary_race sanitizer_canary_handler_race sanitizer_protobuf_map_abi" \
    bash "$repo/scripts/setup.sh" || return 1
  echo "tsan: build took $((SECONDS - t0)) s"
  local logs=$build/sanitizer-logs
  rm -rf "$logs" && mkdir -p "$logs"
  local labels
  labels=$(label_pattern "${tests[@]}")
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
    export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:history_size=7:ignore_noninstrumented_modules=1:suppressions=$supp/tsan.supp:log_path=$logs/tsan${GRACE_TSAN_OPTIONS:+:$GRACE_TSAN_OPTIONS}"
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

status=0
case "$what" in asan|all|ci|ci-asan) run_asan || status=1 ;; esac
case "$what" in tsan|all|ci|ci-tsan) run_tsan || status=1 ;; esac
exit $status
