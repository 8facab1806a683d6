#!/usr/bin/env bash
# The README's main command. On a fresh Debian machine: installs what is
# missing and builds (scripts/setup.sh), trains the gate and the autoencoder
# (real MANNERS-DB when ../shared/data/mannersdb is present, the synthetic
# twin otherwise), starts the four services on loopback, scores a batch of
# scenes through the orchestrator, sends a few uncertain scenes again with an
# example free-text explanation (route UNCERTAIN_CORRECTED), prints the
# summary and a few lines of each service's /metrics, and stops the
# services. Everything it starts is stopped on any exit. GRACE_TLS=1 runs the
# same over mutual TLS on every hop, clients authenticating with a token
# (grace up --tls; the credentials are listed in the work dir's stack.json).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${GRACE_BUILD_DIR:-$repo/build}
mannersdb=${GRACE_MANNERSDB_DIR:-$repo/../shared/data/mannersdb}
work=${GRACE_DEMO_DIR:-$build/demo}

say() { printf '\n== %s\n' "$*"; }

if [ "${GRACE_SKIP_SETUP:-0}" = 1 ]; then
  say "setup skipped (GRACE_SKIP_SETUP=1): using the build in $build"
else
  say "setup: packages and build ($build)"
  bash "$repo/scripts/setup.sh"
fi
grace=$build/tools/grace
mkdir -p "$work"
work=$(cd "$work" && pwd)

cleanup() {
  local rc=$?
  if [ -f "$work/stack.json" ]; then
    echo "demo: stopping the services"
    "$grace" down --dir "$work" >/dev/null 2>&1 || true
  fi
  if [ $rc -ne 0 ]; then
    echo "demo: FAILED (exit $rc); service logs are in $work/*.log" >&2
  fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

if [ -f "$mannersdb/not_normallized.csv" ]; then
  say "data: real MANNERS-DB ($mannersdb)"
  data=$mannersdb
  scenes=$mannersdb/not_normallized.csv
  # The replay backend answers with the real flan-t5-xxl probabilities, which
  # exist for the 100 test scenes: score exactly those.
  select=(--only "$mannersdb/manners_db_t5_results.csv")
  llm=(--llm-backend replay --replay "$mannersdb/manners_db_t5_results.csv")
  real=1
else
  say "data: real MANNERS-DB not found at $mannersdb; using the SYNTHETIC MANNERS-DB+ twin (numbers are synthetic)"
  # Without real scenes to resample, the twin's scenes come from its generator.
  [ -f "$work/twin/annotations.csv" ] || "$grace" data synth --seed 1 --generate --out "$work/twin"
  data=$work/twin
  scenes=$work/twin/annotations.csv
  select=(--limit 1000)
  llm=(--llm-backend sim --sim-preset flan-t5-xxl)
  real=0
fi

tls=()
client=()
if [ "${GRACE_TLS:-0}" = 1 ]; then
  tls=(--tls)
  # CA, client certificate and token for every client call below.
  client=(--stack "$work/stack.json")
fi

say "train (missing artifacts only) and start the four services$([ ${#tls[@]} -gt 0 ] && echo ' (mutual TLS, tokens)')"
"$grace" up --detach --dir "$work" --data "$data" "${llm[@]}" "${tls[@]}"

orchestrator=127.0.0.1:$(sed -E 's/.*"grpc":([0-9]+).*/\1/' "$work/orchestrator.port.json")

say "score a batch through the orchestrator ($orchestrator)"
rm -f "$work/assessments.jsonl"
"$grace" batch --in "$scenes" "${select[@]}" --out "$work/assessments.jsonl" \
  --orchestrator "$orchestrator" "${client[@]}" --concurrency 4 --batch-size 25 --summary-json "$work/summary.json"

say "first records ($work/assessments.jsonl)"
head -n 2 "$work/assessments.jsonl" | cut -c1-400

# A few uncertain scenes again, now with an explanation: the llm service
# labels the free text and the autoencoder corrects the LLM scores (route
# UNCERTAIN_CORRECTED). Real MANNERS-DB has no explanations, so these are
# EXAMPLE explanations written into this script, standing in for the answer
# a person would give to the explanation request. With real MANNERS-DB the
# autoencoder serves its 8 actions and was trained on the twin's MANNERS-DB
# view (grace up says so).
examples=(
  "The robot is too close to the people."
  "The people are busy listening to music; the robot should not disturb them."
  "The room is crowded, so it is not safe for the robot to move around."
)
# The first uncertain scenes by id (the batch writes records in completion
# order), those still waiting for an explanation first.
ids_with_route() {
  { grep -E "\"route\":\"$1\"" "$work/assessments.jsonl" || true; } |
    sed -E 's/.*"scene_id":"([^"]*)".*/\1/' | sort -V
}
mapfile -t uncertain < <({ ids_with_route UNCERTAIN_NEEDS_EXPLANATION; ids_with_route UNCERTAIN_CORRECTED; } |
  head -n ${#examples[@]})
if [ ${#uncertain[@]} -eq 0 ]; then
  say "no uncertain scene in the batch: nothing to correct"
else
  say "${#uncertain[@]} uncertain scenes again, each with an EXAMPLE explanation supplied by this demo$([ "$real" = 1 ] && echo ' (MANNERS-DB has none)')"
  echo "(free text -> labelled by the llm service -> the autoencoder corrects the LLM scores;"
  echo " columns: llm = before, corrected = after, final = what the robot uses)"
  [ "$real" = 1 ] && echo "(the other real scenes stay without explanation: CERTAIN or UNCERTAIN_NEEDS_EXPLANATION)"
  for i in "${!uncertain[@]}"; do
    echo
    echo "example explanation (supplied by the demo): \"${examples[$i]}\""
    "$grace" assess --orchestrator "$orchestrator" "${client[@]}" --from "$scenes" --scene-id "${uncertain[$i]}" \
      --explanation-text "${examples[$i]}"
  done
fi

say "a few lines of each service's /metrics"
for f in "$work"/*.port.json; do
  name=$(basename "$f" .port.json)
  port=$(sed -E 's/.*"metrics":([0-9]+).*/\1/' "$f")
  echo "-- $name (http://127.0.0.1:$port/metrics)"
  metrics=$(curl -sf "http://127.0.0.1:$port/metrics" || true)
  grep -E '^grace_(rpc_requests_total|model_info|llm_cache_lookups_total)' <<<"$metrics" | head -n 5 || true
  grep -E '^grace_route_total' <<<"$metrics" || true
done

say "stop the services"
"$grace" down --dir "$work"
echo "demo: done (records $work/assessments.jsonl, summary $work/summary.json, logs $work/*.log)"
