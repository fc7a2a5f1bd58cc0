#!/usr/bin/env bash
# The main job: install what is missing, build, start the design service rdesignd on the
# embedded default (this machine, DDS domain ${RDESIGN_DOMAIN:-0}, Fast DDS builtin transports,
# no other infrastructure), send every examples/<kind>_*.request.json to it with `rdesign`
# (not --local), show each result's summary and plots, and stop the service (SIGTERM).
# Results, plots and the service log land in out/examples/.
set -euo pipefail
cd "$(dirname "$0")/.."
# RDESIGN_BUILD_DIR picks the build tree (default build/); RDESIGN_SKIP_BUILD=1 reuses it as is.
if [[ "${RDESIGN_SKIP_BUILD:-0}" != 1 ]]; then
  scripts/install-deps.sh
  # Only what the main job runs; the test command builds the tests and benchmarks.
  scripts/build.sh rdesign rdesignd
fi
BIN=${RDESIGN_BUILD_DIR:-build}/bin
OUT=out/examples
mkdir -p "$OUT"
export RDESIGN_DOMAIN=${RDESIGN_DOMAIN:-0}

$BIN/rdesignd --workers 2 >"$OUT/rdesignd.log" 2>&1 &
RDESIGND_PID=$!
stop_service() {
  if kill -0 "$RDESIGND_PID" 2>/dev/null; then
    kill -TERM "$RDESIGND_PID"
    wait "$RDESIGND_PID" || true
  fi
}
trap stop_service EXIT
echo "rdesignd started (pid $RDESIGND_PID, domain $RDESIGN_DOMAIN, log $OUT/rdesignd.log)"

kinds=$($BIN/rdesign --help 2>&1 || true)
failed=0
for request in examples/*.request.json; do
  [[ -e "$request" ]] || continue
  name=$(basename "$request" .request.json)
  kind=${name%%_*}
  if ! grep -qE "^  $kind( |$)" <<<"$kinds"; then
    echo "== $kind: $request skipped (this build has no \"$kind\" kind yet)"
    continue
  fi
  echo "== $kind: $request"
  if $BIN/rdesign "$kind" "$request" --output "$OUT/$name.result.json" \
      --failover-timeout 30 --no-progress; then
    # The result's one-line summary: the top-level one, else the first nested one (placement's
    # design summary). Results are written with two-space indentation.
    { grep -m1 '^  "summary"' "$OUT/$name.result.json" || grep -m1 '"summary"' "$OUT/$name.result.json"; } |
      sed 's/^ *"summary": /   summary: /' || true
  else
    failed=1
  fi
done

stop_service
trap - EXIT
echo "rdesignd stopped: $(grep -o 'event=stopped.*' "$OUT/rdesignd.log" || echo 'no stop record')"
echo "results and plots in $OUT/:"
ls "$OUT"
exit "$failed"
