# Sourced by the scale-out tests (scaleout_test.sh, scaling_ratio_test.sh): the five hosts they
# share (a primary and a backup discovery server ds1/ds2, service hosts svc1/svc2, a client host
# cli; network namespaces from tests/netns/netns.sh, multicast off), the discovery-server client
# profile, and the report helper (ok/bad come from tests/lib/checks.sh). Expects BIN, TBIN, SRC
# and HERE to be set.
# REPORT_PREFIX names the "prefix: key=value" lines; SCALEOUT_EXIT_HOOK runs first on exit.

source "$HERE/../netns/netns.sh"

# Exits 77 (SKIP) without namespaces or a binary the tests run; sets DAEMON and LOAD.
scaleout_require() {
  netns_require
  DAEMON=$TBIN/rdesignd-scale
  LOAD=$BIN/rdesign-load
  local exe
  for exe in "$DAEMON" "$LOAD"; do
    [[ -x $exe ]] || { echo "SKIP: $exe not built"; exit 77; }
  done
  command -v fast-discovery-server >/dev/null || { echo "SKIP: fast-discovery-server missing"; exit 77; }
}

# Makes WORK and the hosts, removes both on exit, and points every participant at the two
# discovery servers (deploy/multi-host/render-profiles.sh, lease 3 s).
scaleout_make_hosts() {
  WORK=$(mktemp -d)
  NETNS_MULTICAST=0 netns_make_hosts ds1 ds2 svc1 svc2 cli
  trap 'eval "${SCALEOUT_EXIT_HOOK:-}"; netns_cleanup; [[ -n "${KEEP_WORK:-}" ]] || rm -rf "$WORK"' EXIT
  XML=$WORK/discovery.xml
  RDESIGN_DS_PRIMARY=$(netns_addr ds1):11811 RDESIGN_DS_BACKUP=$(netns_addr ds2):11811 \
    RDESIGN_DDS_LEASE_S=3 bash "$SRC/deploy/multi-host/render-profiles.sh" "$XML" /dev/null >/dev/null
  export FASTRTPS_DEFAULT_PROFILES_FILE=$XML
  export RDESIGN_DDS_PROFILE=rdesign_ds_client
  export RDESIGN_DOMAIN=0
}

source "$HERE/../lib/checks.sh"
REPORT=()
report() { echo "$REPORT_PREFIX: $1=$2"; REPORT+=("\"$1\": $2"); }

start_server() {  # host profile; the BACKUP server's database file lives in WORK/<host>/
  mkdir -p "$WORK/$1"
  (cd "$WORK/$1" && exec ip netns exec "$(netns_name "$1")" fast-discovery-server -x "$2@$XML") \
    >>"$WORK/$1.log" 2>&1 &
}
start_service() {  # host status-period-ms log-level: a one-worker rdesignd-scale named after its host
  netns_exec "$1" "$DAEMON" --instance-id "$1" --workers 1 --queue-capacity 256 \
    --status-period-ms "$2" --log-level "$3" >>"$WORK/$1.log" 2>&1 &
}
