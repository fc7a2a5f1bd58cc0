#!/usr/bin/env bash
# Builds the rdesignd container image from Debian packages only, with no container registry:
# the `debian:12` base of deploy/container/Containerfile is made here with mmdebstrap from this
# host's own apt sources and imported into podman under the name the FROM lines resolve to.
# Then the committed tree (git archive HEAD, so no build directory is copied) is built with
# the Containerfile, and the image is checked by running `rdesignd --help` in it.
#
#   deploy/container/build-image.sh               # image localhost/rdesignd:latest
#   IMAGE=rdesignd:test deploy/container/build-image.sh
#
# Needs (optional deploy step, not in scripts/install-deps.sh): apt-get install podman mmdebstrap
# Environment:
#   IMAGE            the image to build (default localhost/rdesignd:latest)
#   STORAGE_DRIVER   podman storage driver (default vfs: works where overlay mounts do not,
#                    e.g. inside another container; set overlay on a normal host)
#   ISOLATION        buildah isolation for RUN steps (default chroot: no user namespaces needed)
#   APT_SOURCES      apt sources for the base image (default this host's debian.sources)
#   REBUILD_BASE=1   make the base image again even if it exists
#   RUNTIME          OCI runtime for the check (default runc when installed; see below)
#   RUN_FLAGS        podman run flags for the check (default: rlimits within the hard limits)
set -euo pipefail

repo=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
IMAGE=${IMAGE:-localhost/rdesignd:latest}
STORAGE_DRIVER=${STORAGE_DRIVER:-vfs}
ISOLATION=${ISOLATION:-chroot}
BASE=docker.io/library/debian:12 # what `FROM debian:12` resolves to; never pulled (--pull=never)
if [[ -z ${APT_SOURCES:-} ]]; then
  for candidate in /etc/apt/sources.list.d/debian.sources /etc/apt/sources.list; do
    if [[ -s $candidate ]]; then
      APT_SOURCES=$candidate
      break
    fi
  done
fi

for tool in podman mmdebstrap git; do
  command -v "$tool" >/dev/null || {
    echo "build-image: $tool is missing (apt-get install podman mmdebstrap)" >&2
    exit 1
  }
done
podman=(podman --storage-driver "$STORAGE_DRIVER")
work=$(mktemp -d /tmp/rdesign-image.XXXXXX)
trap 'rm -rf "$work"' EXIT

if [[ ${REBUILD_BASE:-0} == 1 ]] || ! "${podman[@]}" image exists "$BASE"; then
  echo "build-image: making $BASE with mmdebstrap from $APT_SOURCES"
  mmdebstrap --variant=apt --include=ca-certificates bookworm "$work/debian12.tar" "$APT_SOURCES"
  "${podman[@]}" import "$work/debian12.tar" "$BASE"
  rm -f "$work/debian12.tar"
fi

echo "build-image: context = git archive $(git -C "$repo" rev-parse --short HEAD)"
mkdir "$work/context"
git -C "$repo" archive HEAD | tar -x -C "$work/context"
"${podman[@]}" build --pull=never --isolation "$ISOLATION" \
  -f "$work/context/deploy/container/Containerfile" -t "$IMAGE" "$work/context"

echo "build-image: checking the image"
# Where podman cannot raise the container's rlimits above the sandbox's hard limits (its
# defaults are 1048576 files) or crun refuses a hybrid cgroup hierarchy, runc with limits at or
# below the hard ones works: `apt-get install runc`.
RUN_FLAGS=${RUN_FLAGS:---ulimit nofile=$(ulimit -Hn):$(ulimit -Hn) --ulimit nproc=4096:4096}
runner=("${podman[@]}")
if [[ -n ${RUNTIME:-} ]]; then
  runner+=(--runtime "$RUNTIME")
elif command -v runc >/dev/null; then
  runner+=(--runtime runc)
fi
# shellcheck disable=SC2086 # RUN_FLAGS is a list of flags
"${runner[@]}" run --rm $RUN_FLAGS "$IMAGE" --help >"$work/help.txt"
grep -q -- '--data-dir' "$work/help.txt" || {
  echo "build-image: rdesignd --help in $IMAGE does not look right:" >&2
  cat "$work/help.txt" >&2
  exit 1
}
"${podman[@]}" image ls "$IMAGE"
echo "build-image: built $IMAGE"
