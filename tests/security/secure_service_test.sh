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
#   3. a client whose permissions do not cover the client topics is refused (no request sent);
#   4. the service started with a permissions file changed after signing does not start;
#   5. each client certificate reads only its own reply partitions (make-pki.sh's grants): while
#      client "client" is served, the certificate "client2" is refused a reader (dds_probe) on the
#      reply and progress topics in client's partition rdesign.client.client-0 (and allowed one
#      in its own), the real client with client2's certificate and client's ids fails at once
#      naming --client-id-prefix, the CLI with the default id fails naming --client-id, and
#      client2 with its own ids (client2-0, client2-1) is answered. Beyond the local check: a
#      client2 reader moved into client's partition by set_qos gets nothing (the service's
#      writers refuse it; the same move into client2's own partition gets replies), and a
#      request client2 sends under client's id is answered to nobody (held by the service).
# Usage: secure_service_test.sh BIN_DIR TESTS_BIN_DIR SOURCE_DIR   (exit 77 = SKIP)
set -uo pipefail
BIN=$1 TBIN=$2 SRC=$3
HERE=$(cd "$(dirname "$0")" && pwd)
source "$HERE/../netns/netns.sh"
netns_require
DAEMON=$TBIN/rdesignd-scale
LOAD=$BIN/rdesign-load
CLI=$BIN/rdesign
PROBE=$TBIN/dds_probe
SPOOF=$TBIN/spoof_client
for exe in "$DAEMON" "$LOAD" "$CLI" "$PROBE" "$SPOOF"; do [[ -x $exe ]] || { echo "SKIP: $exe not built"; exit 77; }; done
command -v tcpdump >/dev/null || { echo "SKIP: tcpdump missing"; exit 77; }
WORK=$(mktemp -d)
NETNS_MULTICAST=0 netns_make_hosts svc cli
trap 'netns_cleanup; rm -rf "$WORK"' EXIT
PKI=$WORK/pki
RDESIGN_SEC_PEERS="$(netns_addr svc) $(netns_addr cli)" \
  bash "$SRC/deploy/security/make-pki.sh" "$PKI" --client client --client client2 \
  --with-test-identities >/dev/null || exit 1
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
client_load secure "$PKI/secure-client.xml" rdesign_secure_client --failover-timeout 20 \
  --client-id-prefix client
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
    --client-id client-cli \
    --no-progress --timeout 150 --output "$WORK/weighting.json" >"$WORK/cli.out" 2>&1
  rc=$?
  if [[ $rc -eq 0 ]] && jq -e '.schema == "rdesign/weighting-result/1" and (.d | length) > 0' "$WORK/weighting.json" >/dev/null; then
    ok "rdesign CLI got the paper weighting result over the secured link"
  else
    bad "rdesign CLI over security: exit $rc $(tail -3 "$WORK/cli.out")"
  fi
fi

# 2. Rogue certificate (another CA): nothing, and the service says so.
# Its ids are in its (rogue-signed) grant, so only the authentication keeps it out.
client_load rogue "$PKI/secure-rogue.xml" rdesign_secure_rogue --failover-timeout 6 \
  --client-id-prefix client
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
# It has no grant on the reply topics at all, so its first reply-partition reader is refused
# (Fast DDS logs on stdout), before any request is sent.
if [[ $rc -ne 0 ]] && ! jq -e '.ok > 0' "$WORK/limited.json" >/dev/null 2>&1 \
  && grep -a -q "rdesign/progress topic not found in allow rule" "$WORK/limited.out"; then
  ok "limited identity refused (exit $rc): rdesign/progress topic not found in allow rule"
else
  bad "limited identity was served"
fi

# 5. Each client certificate reads only its own reply partitions.
echo '{"spin_ms": 400, "seed": 5}' >"$WORK/slow.json"
FASTRTPS_DEFAULT_PROFILES_FILE=$PKI/secure-client.xml netns_exec cli timeout 120 "$LOAD" \
  --profile rdesign_secure_client --client-id-prefix client --clients 1 --requests 20 \
  --request "test_spin=$WORK/slow.json" --failover-timeout 20 --output "$WORK/served.json" \
  >"$WORK/served.out" 2>"$WORK/served.err" &
served_pid=$!
sleep 3  # the load client is up: its reply reader sits in rdesign.client.client-0
# Past the local check: a reader made in client2's own partition (allowed; the service makes a
# reply writer there on discovering it) then moved into client's partition with set_qos, which
# Fast DDS 2.9 does not re-check locally. The service's side must refuse it: its writers check
# the remote reader against client2's grant (check_remote_datareader) on every rediscovery.
netns_exec cli timeout 30 "$PROBE" sub --xml "$PKI/secure-client2.xml" --profile rdesign_secure_client2 \
  --topic rdesign/test_spin/reply --type-name rdesign::idl::GenericReply --durability volatile \
  --partition rdesign.client.client2-probe --switch-partition rdesign.client.client-0 \
  --wait-match-s 8 --timeout-s 4 >"$WORK/switch.log" 2>&1 &
switch_pid=$!
# A request from client2 under client's id (header.client_id=client-0): the service routes the
# reply by that id, into rdesign.client.client-0, where client2 has no reader; the route's
# writer never matches a reader of the requesting participant, so the reply is held (and
# dropped at the hold TTL), not written to client-0's readers either.
FASTRTPS_DEFAULT_PROFILES_FILE=$PKI/secure-client2.xml netns_exec cli timeout 40 "$SPOOF" \
  --profile rdesign_secure_client2 --kind test_spin --request "$WORK/spin.json" \
  --client-id client-0 --own-id client2-spoof --instance svc --wait-s 5 >"$WORK/spoof.log" 2>&1 &
spoof_pid=$!
probe_reader() {  # name topic partition: dds_probe with client2's certificate, on the cli host
  netns_exec cli timeout 30 "$PROBE" sub --xml "$PKI/secure-client2.xml" \
    --profile rdesign_secure_client2 --topic "$2" --partition "$3" --timeout-s 2 \
    >"$WORK/$1.log" 2>&1
}
for topic in rdesign/test_spin/reply rdesign/progress; do
  name=steal-${topic##*/}
  probe_reader "$name" "$topic" rdesign.client.client-0
  rc=$?
  if [[ $rc -eq 4 ]] && grep -q "rdesign.client.client-0 partition not found in rule" "$WORK/$name.log"; then
    ok "client2's certificate refused a reader on $topic in client's partition (exit 4: $(grep -o -m1 "rdesign.client.client-0 partition not found in rule" "$WORK/$name.log"))"
  else
    bad "client2 reader on $topic in rdesign.client.client-0: exit $rc $(tail -3 "$WORK/$name.log")"
  fi
done
# The control: the same reader in client2's own partition is created (3: made, nothing came).
probe_reader own rdesign/test_spin/reply rdesign.client.client2-probe
rc=$?
if [[ $rc -eq 3 ]]; then
  ok "client2's certificate may read rdesign/test_spin/reply in its own partition rdesign.client.client2-probe"
else
  bad "client2 reader in its own partition: exit $rc $(tail -3 "$WORK/own.log")"
fi
wait "$switch_pid"
switch_rc=$?
wait "$spoof_pid"
spoof_rc=$?
wait "$served_pid"
spoof_id=$(grep -o "sent request_id=[0-9]*" "$WORK/spoof.log" | cut -d= -f2)
if [[ $spoof_rc -eq 3 && -n $spoof_id ]] \
  && grep -a -q "event=reply_held kind=test_spin client=client-0 request=$spoof_id " "$WORK/secure.svc.log" \
  && ! grep -a -q "event=reply kind=test_spin client=client-0 request=$spoof_id " "$WORK/secure.svc.log" \
  && [[ $(jq -r '"\(.duplicated)/\(.uncorrelated)"' "$WORK/served.json" 2>/dev/null) == 0/0 ]]; then
  ok "client2's request under id client-0 (request $spoof_id): no reply to client2, the service held it (not written), client-0 got no stray reply (duplicated/uncorrelated 0/0)"
else
  bad "spoofed client id: exit $spoof_rc $(tr '\n' ' ' <"$WORK/spoof.log" | cut -c1-300) $(grep -a "request=${spoof_id:-none} " "$WORK/secure.svc.log" | cut -c1-200)"
fi
if [[ $switch_rc -eq 0 ]] && grep -q "before the switch: matched=1" "$WORK/switch.log" \
  && grep -q "partition switched to rdesign.client.client-0" "$WORK/switch.log" \
  && grep -q "after the switch: matched=[0-9]* data=0$" "$WORK/switch.log" \
  && grep -a -q "rdesign.client.client-0 partition not found in rule" "$WORK/secure.svc.log"; then
  ok "client2's reader moved into client's partition (set_qos) gets no sample, the service refused it: $(grep -a -m1 -o "Error checking create remote reader[^)]*)" "$WORK/secure.svc.log")"
else
  bad "partition switch: exit $switch_rc $(grep "dds_probe:" "$WORK/switch.log" | tr '\n' ' ')"
fi
served=$(jq -r .ok "$WORK/served.json" 2>/dev/null)
[[ $served == 20 ]] && ok "client (id client-0) served 20/20 meanwhile" \
  || bad "client beside the refused readers: $(cat "$WORK/served.json" 2>/dev/null) $(tail -3 "$WORK/served.err")"
# The real client with client2's certificate and client's ids: refused at once, naming the option.
start_s=$SECONDS
FASTRTPS_DEFAULT_PROFILES_FILE=$PKI/secure-client2.xml netns_exec cli timeout 60 "$LOAD" \
  --profile rdesign_secure_client2 --client-id-prefix client --clients 1 --requests 1 \
  --request "test_spin=$WORK/spin.json" --failover-timeout 20 >"$WORK/other-id.out" 2>"$WORK/other-id.err"
rc=$?
if [[ $rc -eq 2 ]] && grep -q "INVALID_ARGUMENT: --client-id-prefix.*rdesign.client.client-0" "$WORK/other-id.err"; then
  ok "rdesign-load with client2's certificate and id client-0 fails in $((SECONDS - start_s)) s naming the option: $(grep -m1 -o "INVALID_ARGUMENT: --client-id-prefix[^;]*" "$WORK/other-id.err")"
else
  bad "rdesign-load with another client's id: exit $rc $(tail -3 "$WORK/other-id.err")"
fi
# The CLI under security with its default id (<host>-<pid>-<random>, in no grant).
FASTRTPS_DEFAULT_PROFILES_FILE=$PKI/secure-client.xml netns_exec cli timeout 60 "$CLI" weighting \
  "$SRC/examples/weighting_paper.request.json" --profile rdesign_secure_client --no-artifacts --no-progress \
  --failover-timeout 20 --output "$WORK/default-id.json" >"$WORK/default-id.out" 2>&1
rc=$?
if [[ $rc -eq 2 ]] && grep -q "INVALID_ARGUMENT: --client-id (env RDESIGN_CLIENT_ID)" "$WORK/default-id.out"; then
  ok "rdesign with the default client id under security fails naming --client-id (exit 2)"
else
  bad "rdesign with the default client id under security: exit $rc $(tail -3 "$WORK/default-id.out")"
fi
# client2 with ids in its own namespace is served; meanwhile the same partition switch into
# client2-0's partition, which client2's grant covers, does get its replies (the control: the
# switch check above can fail).
FASTRTPS_DEFAULT_PROFILES_FILE=$PKI/secure-client2.xml netns_exec cli timeout 120 "$LOAD" \
  --profile rdesign_secure_client2 --client-id-prefix client2 --clients 2 --requests 12 \
  --request "test_spin=$WORK/slow.json" --failover-timeout 20 --output "$WORK/client2.json" \
  >"$WORK/client2.out" 2>"$WORK/client2.err" &
client2_pid=$!
netns_exec cli timeout 30 "$PROBE" sub --xml "$PKI/secure-client2.xml" --profile rdesign_secure_client2 \
  --topic rdesign/test_spin/reply --type-name rdesign::idl::GenericReply --durability volatile \
  --partition rdesign.client.client2-probe2 --switch-partition rdesign.client.client2-0 \
  --wait-match-s 8 --timeout-s 8 >"$WORK/switch-own.log" 2>&1
switch_rc=$?
wait "$client2_pid"
[[ $(jq -r .ok "$WORK/client2.json" 2>/dev/null) == 24 ]] \
  && ok "client2 with its own ids (client2-0, client2-1) answered 24/24" \
  || bad "client2 with its own ids: $(cat "$WORK/client2.json" 2>/dev/null) $(tail -3 "$WORK/client2.err")"
if [[ $switch_rc -eq 0 ]] && grep -q "after the switch: matched=1 data=[1-9]" "$WORK/switch-own.log"; then
  ok "control: the same switch into client2-0's partition gets its replies ($(grep -o "after the switch.*" "$WORK/switch-own.log"))"
else
  bad "control switch into client2-0's partition: exit $switch_rc $(grep "dds_probe:" "$WORK/switch-own.log" | tr '\n' ' ')"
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
