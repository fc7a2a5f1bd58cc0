#!/usr/bin/env bash
# Soak: rdesign-load against one rdesignd (the real service code plus the CPU-bound test kind)
# for a bounded time with a request mix, while the service's resident memory is sampled:
#   - no lost and no duplicated reply, every OK result equal to the first for the same file
#     (--verify), no error except the INVALID_ARGUMENT the mix asks for (a deliberately bad file);
#   - resident memory flat: after the warm-up (first quarter) it grows by less than
#     RDESIGN_SOAK_MAX_GROWTH_MB (default 24 MiB) to the end.
# RDESIGN_SOAK_SECONDS (default 45; the long run: 1800). One host, loopback, own DDS domain.
# Figures as "soak: key=value" lines. Usage: soak_test.sh BIN_DIR TESTS_BIN_DIR SOURCE_DIR
set -uo pipefail
BIN=$1 TBIN=$2 SRC=$3
DAEMON=$TBIN/rdesignd-scale
LOAD=$BIN/rdesign-load
source "$(dirname "$0")/../lib/checks.sh"
checks_require_executables "$DAEMON" "$LOAD"
SECONDS_TOTAL=${RDESIGN_SOAK_SECONDS:-45}
MAX_GROWTH_MB=${RDESIGN_SOAK_MAX_GROWTH_MB:-24}
checks_local_work
export RDESIGN_DOMAIN=$((150 + $$ % 80))   # away from the other tests' domains

"$DAEMON" --instance-id soak --workers 2 --queue-capacity 256 --log-level warn >"$WORK/daemon.log" 2>&1 &
DAEMON_PID=$!
echo '{"spin_ms": 4, "seed": 11}' >"$WORK/spin_small.json"
echo '{"spin_ms": 25, "seed": 12}' >"$WORK/spin_large.json"
echo '{"spin_ms": -1}' >"$WORK/bad_negative.json"          # INVALID_ARGUMENT at $.spin_ms
echo '{"spin_ms": 1, "colour": "red"}' >"$WORK/bad_key.json" # INVALID_ARGUMENT: unknown key
mix=(--request "test_spin=$WORK/spin_small.json@6" --request "test_spin=$WORK/spin_large.json@2"
     --request "test_spin=$WORK/bad_negative.json@1" --request "test_spin=$WORK/bad_key.json@1")
if [[ -f $SRC/examples/weighting_paper.request.json && -z ${RDESIGN_SOAK_NO_WEIGHTING:-} ]]; then
  mix+=(--request "weighting=$SRC/examples/weighting_paper.request.json@0.2")
fi

rss_kb() { awk '/^VmRSS/ {print $2}' "/proc/$DAEMON_PID/status" 2>/dev/null; }
timeout $((SECONDS_TOTAL + 120)) "$LOAD" --clients 4 --duration "$SECONDS_TOTAL" --rate ${RDESIGN_SOAK_RATE:-30} \
  --max-outstanding 4 --verify --timeout 60 --failover-timeout 20 "${mix[@]}" \
  --output "$WORK/soak.json" >"$WORK/load.out" 2>"$WORK/load.err" &
LOAD_PID=$!
samples=()
start=$(date +%s)
while kill -0 "$LOAD_PID" 2>/dev/null; do
  r=$(rss_kb)
  [[ -n $r ]] && samples+=("$(( $(date +%s) - start )):$r")
  sleep 1
done
wait "$LOAD_PID"
load_rc=$?
kill -0 "$DAEMON_PID" 2>/dev/null && ok "rdesignd alive after the soak" || bad "rdesignd died during the soak"

if [[ $load_rc -ne 0 || ! -s $WORK/soak.json ]]; then
  bad "rdesign-load exit $load_rc"; cat "$WORK/load.err" "$WORK/load.out" | tail -20; tail -5 "$WORK/daemon.log"; exit 1
fi
j() { jq -r "$1" "$WORK/soak.json"; }
sent=$(j .requests) okc=$(j .ok) lost=$(j .lost) dup=$(j .duplicated) mism=$(j '.mismatched_results // 0')
unc=$(j '.uncorrelated // 0')
invalid=$(j '.errors.INVALID_ARGUMENT // 0')
other=$(j '[.errors | to_entries[] | select(.key != "INVALID_ARGUMENT") | .value] | add // 0')
echo "soak: seconds=$SECONDS_TOTAL requests=$sent ok=$okc invalid_argument=$invalid other_errors=$other lost=$lost duplicated=$dup uncorrelated=$unc mismatched=$mism"
echo "soak: throughput_rps=$(j .throughput_rps) latency_ms=$(jq -c .latency_ms "$WORK/soak.json")"
((sent > 0)) && [[ $lost == 0 && $dup == 0 ]] && ok "no lost, no duplicated reply ($sent requests)" \
  || bad "lost=$lost duplicated=$dup of $sent"
[[ $other == 0 ]] && ok "no error that was not asked for" || bad "unrequested errors: $(j -c .errors)"
((invalid > 0)) && ok "the deliberately bad requests got INVALID_ARGUMENT ($invalid)" || bad "no INVALID_ARGUMENT for the bad files"
((okc + invalid == sent)) && ok "every request answered: $okc OK + $invalid INVALID_ARGUMENT" || bad "ok+invalid != sent"
[[ $mism == 0 ]] && ok "every OK result equal to the first for its file" || bad "$mism results differ"

n=${#samples[@]}
if ((n < 4)); then bad "too few RSS samples ($n)"; else
  warm_index=$((n / 4))
  warm=${samples[$warm_index]#*:}
  last=${samples[$((n - 1))]#*:}
  first=${samples[0]#*:}
  peak=0
  for s in "${samples[@]}"; do v=${s#*:}; ((v > peak)) && peak=$v; done
  growth_kb=$((last - warm))
  echo "soak: rss_kb first=$first after_warmup=$warm last=$last peak=$peak growth_after_warmup_kb=$growth_kb samples=$n"
  echo "soak: rss_series_kb=$(IFS=,; echo "${samples[*]}")"
  ((growth_kb < MAX_GROWTH_MB * 1024)) && ok "resident memory flat after warm-up (+$((growth_kb / 1024)) MiB < $MAX_GROWTH_MB MiB)" \
    || bad "resident memory grew $((growth_kb / 1024)) MiB after warm-up"
fi
checks_finish soak_test tail -20 "$WORK/daemon.log"
