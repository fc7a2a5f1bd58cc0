#!/usr/bin/env bash
# The deploy/ files, checked as their tools read them: the systemd unit with systemd-analyze
# verify; every XML profile well-formed and loadable by Fast DDS (through dds_probe, which exits 2
# when Fast DDS refuses a file); render-profiles.sh output loadable and bad input refused; the
# environment file in KEY=VALUE form; the Containerfile's COPY sources present in the tree.
# Usage: deploy_files_test.sh SOURCE_DIR DDS_PROBE [RDESIGND]
set -uo pipefail
SRC=$1
PROBE=$2
RDESIGND=${3:-}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
source "$(dirname "$0")/../lib/checks.sh"

# systemd unit (ExecStart pointed at a binary that exists here, the rest verbatim).
if command -v systemd-analyze >/dev/null; then
  exe=${RDESIGND:-/bin/true}
  [[ -x "$exe" ]] || exe=/bin/true
  sed "s#/usr/local/bin/rdesignd#$exe#" "$SRC/deploy/systemd/rdesignd.service" >"$WORK/rdesignd.service"
  if out=$(systemd-analyze verify "$WORK/rdesignd.service" 2>&1) && [[ -z "$out" ]]; then
    ok "systemd-analyze verify rdesignd.service (ExecStart=$exe)"
  else
    bad "systemd-analyze verify: $out"
  fi
else
  echo "note: systemd-analyze missing, unit not verified"
fi

# Profiles Fast DDS must accept: load each and create a participant with each participant profile.
load_profile() {  # file profile
  timeout 20 "$PROBE" pub --xml "$1" --profile "$2" --topic rdesign_probe/x --wait-match-s 0.2 \
    >"$WORK/probe.log" 2>&1
  local rc=$?
  # 3 = created, no match (expected: nobody listens); 2 = XML refused; 5 = participant refused.
  if [[ $rc -eq 3 ]]; then ok "Fast DDS loads $2 from $(basename "$1")"; else
    bad "Fast DDS refused $2 from $1 (exit $rc)"; cat "$WORK/probe.log"; fi
}
load_profile "$SRC/deploy/multi-host/single-host.xml" rdesign_single_host
RDESIGN_DS_PRIMARY=127.0.0.1:21811 RDESIGN_DS_BACKUP=127.0.0.1:21812 \
  bash "$SRC/deploy/multi-host/render-profiles.sh" "$WORK/discovery.xml" /dev/null >/dev/null \
  || bad "render-profiles.sh failed"
for p in rdesign_ds_client rdesign_ds_super_client; do load_profile "$WORK/discovery.xml" "$p"; done
if RDESIGN_DS_PRIMARY=10.0.0.1 RDESIGN_DS_BACKUP=10.0.0.2:1 \
  bash "$SRC/deploy/multi-host/render-profiles.sh" "$WORK/bad.xml" /dev/null >/dev/null 2>&1; then
  bad "render-profiles.sh accepted an address without a port"
else
  ok "render-profiles.sh refuses an address without a port"
fi
# The env file's example addresses render too (the file is read when no variable is set).
env -u RDESIGN_DS_PRIMARY -u RDESIGN_DS_BACKUP bash "$SRC/deploy/multi-host/render-profiles.sh" \
  "$WORK/from-env.xml" "$SRC/deploy/rdesignd.env" >/dev/null && grep -q "10.0.0.10" "$WORK/from-env.xml" \
  && ok "render-profiles.sh reads deploy/rdesignd.env" || bad "render-profiles.sh with deploy/rdesignd.env"
if command -v fast-discovery-server >/dev/null; then
  # Stopped once it has said it runs (or exited): no fixed window to start in.
  fast-discovery-server -x "rdesign_ds_primary@$WORK/discovery.xml" >"$WORK/ds.log" 2>&1 &
  ds_pid=$!
  ds_said() { grep -q "Server GUID prefix" "$WORK/ds.log" || ! kill -0 "$ds_pid" 2>/dev/null; }
  checks_wait_until 30 ds_said
  kill "$ds_pid" 2>/dev/null
  wait "$ds_pid" 2>/dev/null
  if grep -q "Server is running" "$WORK/ds.log" && grep -q "44.53.00.5f" "$WORK/ds.log"; then
    ok "fast-discovery-server runs the rdesign_ds_primary profile"
  else
    bad "fast-discovery-server with rdesign_ds_primary"; cat "$WORK/ds.log"
  fi
fi

# Environment file: comments, blank lines or KEY=VALUE (systemd EnvironmentFile syntax).
if grep -v -E '^\s*(#.*)?$' "$SRC/deploy/rdesignd.env" | grep -v -E '^[A-Z_][A-Z0-9_]*=("[^"]*"|[^ "]*)$'; then
  bad "deploy/rdesignd.env has lines that are not KEY=VALUE"
else
  ok "deploy/rdesignd.env is KEY=VALUE"
fi

# Containerfile: Debian 12 base, the one package list, COPY sources present.
CF=$SRC/deploy/container/Containerfile
grep -q '^FROM debian:12' "$CF" && grep -q 'install-deps.sh' "$CF" && ok "Containerfile: Debian 12, scripts/install-deps.sh" \
  || bad "Containerfile base or package list"
missing=0
while read -r -a words; do
  # COPY [--from=x] SRC... DEST: check local sources only.
  [[ ${words[1]} == --from=* ]] && continue
  n=${#words[@]}
  for ((i = 1; i < n - 1; i++)); do
    src=${words[$i]}
    [[ $src == "\\" ]] && continue
    [[ -e "$SRC/$src" ]] || { echo "  missing COPY source: $src"; missing=1; }
  done
done < <(sed -e ':a' -e '/\\$/N; s/\\\n//; ta' "$CF" | grep '^COPY ')
((missing == 0)) && ok "Containerfile COPY sources exist" || bad "Containerfile COPY sources"

checks_finish deploy_files_test
