#!/usr/bin/env bash
# DDS Security with the real rdesignd (service code + the test kind) and the real clients, on two
# network-namespace hosts with multicast off (simple discovery with initial peers, as
# docs/security.md prescribes):
#   1. a secured client (rdesign-load, and the rdesign CLI with the paper's weighting example)
#      gets answers from the secured service; a capture of the client's link holds no plaintext
#      of the request ("test_spin", in the topic names and the request header), while an
#      unsecured control run shows it;
#   2. a client with a certificate from another CA gets nothing (no instance found), and the
#      service logs "refused participant" with its GUID (and "authorized participant" for the
#      secured client);
#   3. a client whose permissions do not cover the request topic is refused (no request sent);
#   4. the service started with a permissions file changed after signing does not start.
# Usage: secure_service_test.sh BIN_DIR TESTS_BIN_DIR SOURCE_DIR   (exit 77 = SKIP)
set -uo pipefail
BIN=$1 TBIN=$2 SRC=$3
HERE=$(cd "$(dirname "$0")" && pwd)
source "$HERE/../netns/netns.sh"
netns_require
DAEMON=$TBIN/rdesignd-scale
LOAD=$BIN/rdesign-load
CLI=$BIN/rdesign
for exe in "$DAEMON" "$LOAD" "$CLI"; do [[ -x $exe ]] || { echo "SKIP: $exe not built"; exit 77; }; done
command -v tcpdump >/dev/null || { echo "SKIP: tcpdump missing"; exit 77; }
WORK=$(mktemp -d)
NETNS_MULTICAST=0 netns_make_hosts svc cli
trap 'netns_cleanup; rm -rf "$WORK"' EXIT
PKI=$WORK/pki
RDESIGN_SEC_PEERS="$(netns_addr svc) $(netns_addr cli)" \
  bash "$SRC/deploy/security/make-pki.sh" "$PKI" --with-test-identities >/dev/null || exit 1
# Unsecured control profile: the same initial peers, UDP only like the secured profiles.
netns_udp_peers_profile plain_peers svc cli >"$WORK/plain.xml"
export RDESIGN_DOMAIN=0
FAILURES=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*"; FAILURES=$((FAILURES + 1)); }
echo '{"spin_ms": 5, "seed": 3}' >"$WORK/spin.json"

start_service() {  # name profile-xml profile
  FASTRTPS_DEFAULT_PROFILES_FILE=$2 netns_exec svc "$DAEMON" --instance-id svc --workers 2 \
    --profile "$3" --log-level info >"$WORK/$1.svc.log" 2>&1 &
  SERVICE_PID=$!
  sleep 2
}
stop_service() { netns_kill_host svc; wait "$SERVICE_PID" 2>/dev/null; }
client_load() {  # name profile-xml profile [extra]
  local name=$1 xml=$2 profile=$3
  shift 3
  FASTRTPS_DEFAULT_PROFILES_FILE=$xml netns_exec cli timeout 120 "$LOAD" --profile "$profile" \
    --clients 1 --requests 5 --request "test_spin=$WORK/spin.json" --output "$WORK/$name.json" "$@" \
    >"$WORK/$name.out" 2>"$WORK/$name.err"
}
capture_start() { netns_capture_start cli "$1" || bad "no capture: tcpdump did not start"; }
capture_stop() { netns_capture_stop "$1" || bad "incomplete capture $(basename "$1")"; }
capture_udp_packets() { netns_capture_udp_packets "$1" svc cli; }

# Control: the same exchange without security shows the plaintext.
start_service plain "$WORK/plain.xml" plain_peers
capture_start "$WORK/plain.pcap"
client_load plain "$WORK/plain.xml" plain_peers --failover-timeout 15
capture_stop "$WORK/plain.pcap"
stop_service
# Both ends are UDP only and on different hosts, so an answered exchange crossed the captured
# link: a control capture without the plaintext is a failure of the capture, not inconclusive.
plain_packets=$(capture_udp_packets "$WORK/plain.pcap")
if [[ $(jq -r .ok "$WORK/plain.json" 2>/dev/null) != 5 ]]; then
  bad "control run: $(cat "$WORK/plain.json" 2>/dev/null) / not answered"
elif grep -a -q "test_spin" "$WORK/plain.pcap"; then
  ok "control: unsecured run answered, \"test_spin\" readable in its capture ($plain_packets UDP packets)"
else
  bad "control run: $plain_packets UDP packets captured but plaintext not found"
fi

# 1. Secured service, secured client.
start_service secure "$PKI/secure-service.xml" rdesign_secure_service
capture_start "$WORK/secure.pcap"
client_load secure "$PKI/secure-client.xml" rdesign_secure_client --failover-timeout 20
capture_stop "$WORK/secure.pcap"
okc=$(jq -r .ok "$WORK/secure.json" 2>/dev/null)
[[ $okc == 5 ]] && ok "secured client answered by the secured service (5/5)" \
  || { bad "secured client: $(cat "$WORK/secure.json" "$WORK/secure.err" 2>/dev/null | tail -5)"; }
packets=$(capture_udp_packets "$WORK/secure.pcap")
if ((packets > 20)) && ! grep -a -q "test_spin" "$WORK/secure.pcap"; then
  ok "secured capture: $packets UDP packets between the hosts, no \"test_spin\" plaintext"
else
  bad "secured capture: $packets UDP packets, plaintext present or nothing captured"
fi
if [[ -f $SRC/examples/weighting_paper.request.json ]]; then
  FASTRTPS_DEFAULT_PROFILES_FILE=$PKI/secure-client.xml netns_exec cli timeout 180 "$CLI" weighting \
    "$SRC/examples/weighting_paper.request.json" --profile rdesign_secure_client --no-artifacts \
    --no-progress --timeout 150 --output "$WORK/weighting.json" >"$WORK/cli.out" 2>&1
  rc=$?
  if [[ $rc -eq 0 ]] && jq -e '.schema == "rdesign/weighting-result/1" and (.d | length) > 0' "$WORK/weighting.json" >/dev/null; then
    ok "rdesign CLI got the paper weighting result over the secured link"
  else
    bad "rdesign CLI over security: exit $rc $(tail -3 "$WORK/cli.out")"
  fi
fi

# 2. Rogue certificate (another CA): nothing, and the service says so.
client_load rogue "$PKI/secure-rogue.xml" rdesign_secure_rogue --failover-timeout 6
rc=$?
if [[ $rc -ne 0 ]] && ! jq -e '.ok > 0' "$WORK/rogue.json" >/dev/null 2>&1; then
  ok "rogue certificate: no instance found, nothing answered (exit $rc)"
else
  bad "rogue client was answered"
fi
# rdesignd logs each authentication outcome (service/dds/participant.h, ParticipantEventLogger):
# a warning with "refused participant" and the rogue's GUID (the log is flushed per line).
refused=$(grep -a -m1 "refused participant" "$WORK/secure.svc.log")
if [[ $refused =~ guid=[0-9a-f.|]+ ]]; then
  ok "the service logged the refused participant: $(cut -c1-200 <<<"$refused")"
else
  bad "the service did not log the refused participant with its GUID: '${refused}'"
fi
if grep -a -q "authorized participant" "$WORK/secure.svc.log"; then
  ok "the service logged the authorized client: $(grep -a -m1 "authorized participant" "$WORK/secure.svc.log" | cut -c1-200)"
else
  bad "the service did not log the authorized secured client"
fi

# 3. Permissions that do not cover the request topic.
client_load limited "$PKI/secure-limited.xml" rdesign_secure_limited --failover-timeout 6
rc=$?
if [[ $rc -ne 0 ]] && ! jq -e '.ok > 0' "$WORK/limited.json" >/dev/null 2>&1; then
  ok "limited identity refused (exit $rc): $(grep -a -m1 -o "topic not found in allow rule\|cannot create[^.]*" "$WORK/limited.err" | head -1)"
else
  bad "limited identity was served"
fi
stop_service

# 4. Tampered permissions: the service does not start.
mkdir -p "$WORK/tampered"
cp "$PKI"/* "$WORK/tampered/"
sed -i 's#<default>DENY</default>#<default>ALLOW</default>#' "$WORK/tampered/permissions.p7s"
sed "s#$PKI/#$WORK/tampered/#g" "$PKI/secure-service.xml" >"$WORK/tampered/secure-service.xml"
FASTRTPS_DEFAULT_PROFILES_FILE=$WORK/tampered/secure-service.xml netns_exec svc timeout 20 "$DAEMON" \
  --instance-id svc --profile rdesign_secure_service >"$WORK/tampered.svc.log" 2>&1
rc=$?
if [[ $rc -ne 0 && $rc -ne 124 ]]; then
  ok "service with tampered permissions refused to start (exit $rc): $(grep -m1 -i "participant" "$WORK/tampered.svc.log" | cut -c1-140)"
else
  bad "service with tampered permissions: exit $rc"
fi

((FAILURES == 0)) || { for f in "$WORK"/*.svc.log; do echo "== $f"; tail -15 "$f"; done; echo "secure_service_test: $FAILURES failure(s)"; exit 1; }
echo "secure_service_test: all checks passed"
