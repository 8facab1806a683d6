#!/usr/bin/env bash
# Runs one libFuzzer target (tests/fuzz) for a given time:
#   bash scripts/fuzz.sh TARGET SECONDS [libFuzzer flags...]
#   bash scripts/fuzz.sh list
# TARGET is a name from tests/fuzz/CMakeLists.txt (mannersdb_csv, own_csv,
# own_jsonl, gate_artifact, autoencoder_artifact, openai_chat,
# openai_completions, replay, l2_record, proto_request). Builds the clang
# fuzz build in ${GRACE_FUZZ_BUILD_DIR:-build-fuzz} (-DGRACE_FUZZ=ON: ASan +
# UBSan + coverage), then fuzzes niced, one process, starting from the
# committed seed corpus (read only: new inputs go to
# <build>/fuzz-corpus/TARGET, crashes to <build>/fuzz-findings/TARGET).
# Prints libFuzzer's final stats; the line "stat::number_of_executed_units"
# is the execution count the README reports. Exit status: libFuzzer's (0 =
# no finding).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${GRACE_FUZZ_BUILD_DIR:-$repo/build-fuzz}
targets=$(sed -n 's/^grace_fuzz_target(\([a-z0-9_]*\) .*/\1/p' "$repo/tests/fuzz/CMakeLists.txt")
if [ "${1:-}" = list ]; then echo "$targets"; exit 0; fi
if [ $# -lt 2 ]; then echo "usage: $0 TARGET SECONDS [libFuzzer flags...] | $0 list" >&2; exit 2; fi
target=$1 seconds=$2
shift 2
if ! grep -qx "$target" <<<"$targets"; then
  echo "fuzz: unknown target '$target'; one of: $(echo $targets)" >&2
  exit 2
fi
case "$seconds" in ''|*[!0-9]*) echo "fuzz: SECONDS '$seconds' is not a whole number" >&2; exit 2 ;; esac
command -v clang++ >/dev/null || { echo "fuzz: clang++ not installed (apt-get install clang libclang-rt-14-dev)" >&2; exit 1; }

GRACE_BUILD_DIR=$build \
  GRACE_CMAKE_ARGS="-DCMAKE_CXX_COMPILER=clang++ -DGRACE_FUZZ=ON -DGRACE_BENCHMARKS=OFF ${GRACE_CMAKE_ARGS:-}" \
  GRACE_BUILD_TARGETS=fuzz_$target bash "$repo/scripts/setup.sh"

corpus=$build/fuzz-corpus/$target findings=$build/fuzz-findings/$target
mkdir -p "$corpus" "$findings"
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# nice: the machine is shared; one process (no -jobs/-workers).
exec nice -n "${GRACE_FUZZ_NICE:-10}" "$build/tests/fuzz/fuzz_$target" \
  -max_total_time="$seconds" -print_final_stats=1 -artifact_prefix="$findings/" \
  "$@" "$corpus" "$repo/tests/fuzz/corpus/$target"
