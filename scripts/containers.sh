#!/usr/bin/env bash
# GRACE's container images with podman, on a Debian bookworm machine that
# reaches Debian's package mirror but no container registry.
#
#   bash scripts/containers.sh [COMMAND...]        (default: all)
#
#   tools       install podman, runc and mmdebstrap, and kubectl
#               (kubernetes-client) when none is on PATH; only what is missing
#   base        make the debian:bookworm and debian:bookworm-slim base images
#               with mmdebstrap + podman import, when they are missing
#   build       the four images from docker/*.Dockerfile, multi-stage: the
#               shared build stage compiles the project once (the users' path)
#   build-host  the four images from the runtime stage of docker/*.Dockerfile,
#               with the binaries of the host build in GRACE_BUILD_DIR (same
#               Debian bookworm) instead of the build stage: no second
#               compile (the test and CI path)
#   stand-ins   Redis and Prometheus images from Debian's packages
#               (tests/containers/*.Dockerfile), for the compose test
#   sizes       each image's size
#   all         tools base build sizes
#
# Environment: GRACE_IMAGE_TAG (0.1.0), GRACE_BUILD_DIR (build), and
# CONTAINERS_CONF (docker/podman/containers.conf: runc, no ulimits).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${GRACE_BUILD_DIR:-$repo/build}
tag=${GRACE_IMAGE_TAG:-0.1.0}
export CONTAINERS_CONF=${CONTAINERS_CONF:-$repo/docker/podman/containers.conf}

services=(orchestrator gate llm autoencoder)
# The base image names the Dockerfiles use (FROM debian:bookworm ...).
base_images=(docker.io/library/debian:bookworm docker.io/library/debian:bookworm-slim)
# The stand-ins the compose test runs in place of redis:7.0-bookworm and
# prom/prometheus:v2.42.0 (Debian bookworm ships the same versions).
stand_ins=(redis:grace-redis-debian:7.0 prometheus:grace-prometheus-debian:2.42)

log() { echo "containers: $*" >&2; }
die() { log "$*"; exit 1; }

# podman build: host network (apt reaches the mirror as on the host, no
# bridge), the Docker image format (OCI images drop HEALTHCHECK), never pull.
# The host's apt lists and downloaded packages are lent to the RUN steps as
# overlays (:O): apt finds what the host has already fetched, and whatever a
# step writes or deletes there stays out of both the host and the image.
podman_build() {
  local cache=()
  [ -d /var/cache/apt/archives ] && cache+=(-v /var/cache/apt/archives:/var/cache/apt/archives:O)
  [ -d /var/lib/apt/lists ] && cache+=(-v /var/lib/apt/lists:/var/lib/apt/lists:O)
  podman build --network host --format docker --pull=never --layers "${cache[@]}" "$@"
}

timed() {
  local start=$SECONDS
  "$@"
  log "$1 took $((SECONDS - start)) s"
}

cmd_tools() {
  local wanted=(podman runc mmdebstrap) missing=() p
  for p in "${wanted[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
  done
  # Any kubectl will do for `kubectl kustomize`; Debian's conflicts with
  # another package's /usr/bin/kubectl, so install it only when none exists.
  command -v kubectl >/dev/null || missing+=(kubernetes-client)
  [ ${#missing[@]} -eq 0 ] && return 0
  [ "$(id -u)" -eq 0 ] || die "not root; install them first: apt-get install ${missing[*]}"
  log "installing ${missing[*]}"
  apt-get update -q
  # runc named explicitly: podman depends on crun | runc, and crun does not
  # work on cgroup v1 hosts like these.
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
}

# apt options of the host that the images need too (the development machines'
# apt accepts Release files past their Valid-Until date: a snapshot mirror).
host_aptopts() {
  apt-config dump | awk '$1 == "Acquire::Check-Valid-Until" || $1 == "Acquire::Check-Date" {print $1 " " $2}'
}

# shellcheck disable=SC2016  # "$1" in the hooks is the chroot, expanded by mmdebstrap
cmd_base() {
  local missing=() image
  for image in "${base_images[@]}"; do
    podman image exists "$image" || missing+=("$image")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  command -v mmdebstrap >/dev/null || die "mmdebstrap is not installed (bash scripts/containers.sh tools)"
  local work
  work=$(mktemp -d "${TMPDIR:-/tmp}/grace-base.XXXXXX")
  # shellcheck disable=SC2064
  trap "rm -rf '$work'" EXIT
  local args=(--variant=minbase
    # merged /usr by a hook, not the usrmerge package (which pulls in perl).
    --hook-dir=/usr/share/mmdebstrap/hooks/merged-usr
    # What Docker's debian:*-slim leaves out: manuals, docs, locales.
    --dpkgopt='path-exclude=/usr/share/man/*' --dpkgopt='path-exclude=/usr/share/info/*'
    --dpkgopt='path-exclude=/usr/share/doc/*' --dpkgopt='path-include=/usr/share/doc/*/copyright'
    --dpkgopt='path-exclude=/usr/share/locale/*' --dpkgopt='path-include=/usr/share/locale/locale.alias'
    --dpkgopt='path-exclude=/usr/share/lintian/*' --dpkgopt='path-exclude=/usr/share/linda/*'
    # ... and its apt settings (no packages or caches left in the layers).
    # They tell apt to keep no binary caches, so apt-get clean in mmdebstrap's
    # cleanup no longer knows to remove the ones made so far.
    --customize-hook="upload $repo/docker/podman/apt-docker-image.conf /etc/apt/apt.conf.d/docker-image"
    --customize-hook='rm -f "$1"/var/cache/apt/*.bin')
  local opt
  while IFS= read -r opt; do args+=(--aptopt="$opt"); done < <(host_aptopts)
  # The host's own sources (same mirror, updates and security), if it has
  # them, with its package lists as a head start (apt then fetches only what
  # changed since).
  local sources=()
  if [ -f /etc/apt/sources.list.d/debian.sources ]; then
    sources=(/etc/apt/sources.list.d/debian.sources)
    [ -d /var/lib/apt/lists ] && args+=(--setup-hook='mkdir -p "$1/var/lib/apt/lists"'
      --setup-hook='sync-in /var/lib/apt/lists /var/lib/apt/lists')
  fi
  log "making ${missing[*]} with mmdebstrap (minbase, slim)"
  # Debian's own tools first on PATH: mmdebstrap runs its helpers through
  # `env python3`, and a python3 of another installation (pyenv's shim on the
  # development machines) costs seconds for each of the ~90 packages.
  PATH=/usr/sbin:/usr/bin:/sbin:/bin mmdebstrap "${args[@]}" bookworm "$work/rootfs.tar" "${sources[@]}"
  podman import --change 'CMD ["bash"]' "$work/rootfs.tar" "${missing[0]}" >/dev/null
  for image in "${missing[@]:1}"; do podman tag "${missing[0]}" "$image"; done
  rm -rf "$work"
}

need_base() {
  local image
  for image in "${base_images[@]}"; do
    podman image exists "$image" || die "no $image (bash scripts/containers.sh base)"
  done
}

cmd_build() {
  need_base
  local s
  for s in "${services[@]}"; do
    log "building grace-$s:$tag from docker/$s.Dockerfile"
    podman_build -f "$repo/docker/$s.Dockerfile" -t "grace-$s:$tag" "$repo"
  done
}

binary_path() {  # the build-tree path of a service's binary
  echo "services/$1/grace-$1"
}

cmd_build_host() {
  need_base
  # The binaries load the host's shared libraries; the image installs the
  # same Debian release's packages, so the host must be that release.
  local codename
  codename=$(sed -n "s/^VERSION_CODENAME=//p" /etc/os-release)
  [ "$codename" = bookworm ] || die "build-host needs a Debian bookworm host (this is ${codename:-unknown}); use build"
  local ctx=$build/containers/context s
  for s in "${services[@]}"; do
    [ -x "$build/$(binary_path "$s")" ] || die "$build/$(binary_path "$s") is not built (GRACE_BUILD_DIR=$build bash scripts/setup.sh)"
  done
  [ -x "$build/tools/grace" ] || die "$build/tools/grace is not built"
  rm -rf "$ctx"
  mkdir -p "$ctx/tools"
  strip -o "$ctx/tools/grace" "$build/tools/grace"
  for s in "${services[@]}"; do
    mkdir -p "$ctx/services/$s"
    strip -o "$ctx/$(binary_path "$s")" "$build/$(binary_path "$s")"
    # The Dockerfile's last stage as it is, copying from the context (the
    # host build's layout) instead of the build stage's /src/build.
    awk '/^FROM /{stage++} {lines[stage] = lines[stage] $0 "\n"} END {printf "%s", lines[stage]}' \
      "$repo/docker/$s.Dockerfile" | sed 's#^COPY --from=build /src/build/#COPY #' >"$build/containers/$s.Dockerfile"
    grep -q '^COPY --from' "$build/containers/$s.Dockerfile" && die "docker/$s.Dockerfile: runtime stage copies from another stage than build"
    log "building grace-$s:$tag from the runtime stage of docker/$s.Dockerfile with $build's binaries"
    podman_build -f "$build/containers/$s.Dockerfile" -t "grace-$s:$tag" "$ctx"
  done
}

cmd_stand_ins() {
  need_base
  local entry name image
  for entry in "${stand_ins[@]}"; do
    name=${entry%%:*}
    image=${entry#*:}
    log "building $image from tests/containers/$name.Dockerfile"
    podman_build -f "$repo/tests/containers/$name.Dockerfile" -t "$image" "$repo/tests/containers"
  done
}

cmd_sizes() {
  local image
  for image in "${services[@]/#/grace-}"; do
    image=$image:$tag
    if podman image exists "$image"; then
      podman image inspect --format '{{.Size}}' "$image" | awk -v i="$image" '{printf "%-32s %6.1f MB\n", i, $1 / 1e6}'
    else
      echo "$image: not built"
    fi
  done
}

[ $# -gt 0 ] || set -- all
for c in "$@"; do
  case $c in
    all) timed cmd_tools; timed cmd_base; timed cmd_build; cmd_sizes ;;
    tools | base | build | sizes) timed "cmd_$c" ;;
    build-host) timed cmd_build_host ;;
    stand-ins) timed cmd_stand_ins ;;
    *) die "unknown command $c (see the head of $0)" ;;
  esac
done
