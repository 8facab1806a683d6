#!/usr/bin/env bash
# Installs the Debian packages the build and tests need (only those missing),
# then configures and builds into ${GRACE_BUILD_DIR:-build} (all targets, or
# those in GRACE_BUILD_TARGETS). Sourced by
# scripts/test.sh and scripts/demo.sh; safe to run again.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${GRACE_BUILD_DIR:-$repo/build}

mapfile -t wanted < <(grep -v '^#' "$repo/.ci/packages.txt" | sed '/^$/d')
missing=()
for p in "${wanted[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${#missing[@]} missing packages: ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup: not root; run as root or install them: apt-get install ${missing[*]}" >&2
    exit 1
  fi
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

export CCACHE_DIR=${CCACHE_DIR:-/var/cache/grace-ccache}
# Paths relative to the clone, so a fresh clone elsewhere (CI) hits the cache.
export CCACHE_BASEDIR=$repo CCACHE_NOHASHDIR=true
mkdir -p "$CCACHE_DIR"
jobs=${GRACE_JOBS:-$(nproc)}
cmake -S "$repo" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=${GRACE_BUILD_TYPE:-RelWithDebInfo} ${GRACE_CMAKE_ARGS:-} >/dev/null
# GRACE_BUILD_TARGETS: build only these (scripts/test-sanitizers.sh tsan).
cmake --build "$build" -j "$jobs" ${GRACE_BUILD_TARGETS:+--target $GRACE_BUILD_TARGETS}
