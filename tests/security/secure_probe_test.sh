#!/usr/bin/env bash
# DDS Security with the PKI, governance and permissions that deploy/security/make-pki.sh makes,
# checked between two test hosts (network namespaces) with the dds_probe participant:
#   1. a secured client's sample reaches a secured service reader, and a capture of the client's
#      link does not contain the known plaintext (while, as a control, the same exchange without
#      security does show it in the capture: the check can fail);
#   2. a rogue client (certificate from another CA) gets no match, and the service side logs the
#      refused participant;
#   3. a participant without security gets no match;
#   4. the "limited" identity, whose permissions do not cover the request topic, is refused a
#      writer on it (and is allowed what it is granted: reading status);
#   5. a permissions document changed after signing is rejected (no participant).
# Usage: secure_probe_test.sh MAKE_PKI DDS_PROBE     (exit 77 = SKIP: no namespaces or tcpdump)
set -uo pipefail
MAKE_PKI=$1
PROBE=$2
HERE=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=../netns/netns.sh
source "$HERE/../netns/netns.sh"
netns_require
if ! command -v tcpdump >/dev/null; then
  echo "SKIP: tcpdump is missing (scripts/install-deps.sh installs it)"
  exit 77
fi

WORK=$(mktemp -d)
FAILURES=0
fail() { echo "FAIL: $*"; FAILURES=$((FAILURES + 1)); }
pass() { echo "ok: $*"; }
# Multicast off: the secured profiles discover by initial peers only (RDESIGN_SEC_PEERS), the
# set-up docs/security.md prescribes (no discovery server under DDS Security in Fast DDS 2.9).
NETNS_MULTICAST=0 netns_make_hosts svc cli
RDESIGN_SEC_PEERS="$(netns_addr svc) $(netns_addr cli)" \
  bash "$MAKE_PKI" "$WORK/pki" --with-test-identities >/dev/null || { echo "FAIL: make-pki"; exit 1; }
trap 'netns_cleanup; rm -rf "$WORK"' EXIT
PKI=$WORK/pki
SECRET="rdesign-known-plaintext-$RANDOM$RANDOM"

# run_pair NAME SUB_ARGS -- PUB_ARGS : sub on svc, pub on cli; sets SUB_RC, PUB_RC; logs in WORK.
run_pair() {
  local name=$1
  shift
  local sub_args=() pub_args=()
  while [[ $1 != -- ]]; do sub_args+=("$1"); shift; done
  shift
  pub_args=("$@")
  netns_exec svc timeout 30 "$PROBE" sub --topic rdesign/weighting/request --expect "$SECRET" \
    --timeout-s "${WAIT_S:-10}" "${sub_args[@]}" >"$WORK/$name.sub.log" 2>&1 &
  local sub_pid=$!
  sleep 0.5
  netns_exec cli timeout 30 "$PROBE" pub --topic rdesign/weighting/request --text "$SECRET" --count 3 \
    --wait-match-s "${WAIT_S:-10}" "${pub_args[@]}" >"$WORK/$name.pub.log" 2>&1
  PUB_RC=$?
  wait "$sub_pid"
  SUB_RC=$?
}

capture_start() { netns_capture_start cli "$1" || fail "no capture: tcpdump did not start"; }
capture_stop() { netns_capture_stop "$1" || fail "incomplete capture $(basename "$1")"; }

# 1. Control: without security the plaintext is visible on the wire (the unsecured pair also
# discovers by initial peers: deploy/multi-host/single-host.xml-like peers list, written here).
netns_udp_peers_profile plain_peers svc cli >"$WORK/plain.xml"
capture_start "$WORK/plain.pcap"
run_pair plain --xml "$WORK/plain.xml" --profile plain_peers -- --xml "$WORK/plain.xml" --profile plain_peers
capture_stop "$WORK/plain.pcap"
if [[ $SUB_RC -eq 0 && $PUB_RC -eq 0 ]] && grep -a -q "$SECRET" "$WORK/plain.pcap"; then
  pass "control: unsecured exchange delivered, plaintext visible in the capture"
else
  fail "control: unsecured exchange sub=$SUB_RC pub=$PUB_RC or plaintext not in the capture"
fi

# 1. Secured client -> secured service; nothing readable on the wire.
capture_start "$WORK/secure.pcap"
run_pair secure --xml "$PKI/secure-service.xml" --profile rdesign_secure_service -- \
  --xml "$PKI/secure-client.xml" --profile rdesign_secure_client
capture_stop "$WORK/secure.pcap"
packets=$(netns_capture_udp_packets "$WORK/secure.pcap" svc cli)
if [[ $SUB_RC -eq 0 && $PUB_RC -eq 0 ]]; then
  pass "secured client reaches the secured service"
else
  fail "secured exchange: sub=$SUB_RC pub=$PUB_RC"; cat "$WORK/secure.sub.log" "$WORK/secure.pub.log"
fi
if ((packets > 10)) && ! grep -a -q "$SECRET" "$WORK/secure.pcap"; then
  pass "capture of $packets packets holds no plaintext of the secured payload"
else
  fail "secured capture: $packets packets, plaintext found or nothing captured"
fi

# 2. Rogue identity (another CA): refused, and the service side says so.
WAIT_S=6 run_pair rogue --xml "$PKI/secure-service.xml" --profile rdesign_secure_service -- \
  --xml "$PKI/secure-rogue.xml" --profile rdesign_secure_rogue
if [[ $SUB_RC -eq 3 && $PUB_RC -eq 3 ]] && grep -q "refused participant" "$WORK/rogue.sub.log"; then
  pass "rogue certificate: no match, service logged the refused participant"
else
  fail "rogue: sub=$SUB_RC pub=$PUB_RC"; cat "$WORK/rogue.sub.log"
fi

# 3. No security at all: no match with the secured service.
WAIT_S=6 run_pair unsecured --xml "$PKI/secure-service.xml" --profile rdesign_secure_service -- \
  --xml "$WORK/plain.xml" --profile plain_peers
if [[ $SUB_RC -eq 3 && $PUB_RC -eq 3 ]]; then
  pass "unsecured participant gets nothing from the secured service"
else
  fail "unsecured: sub=$SUB_RC pub=$PUB_RC"
fi

# 4. Permissions that do not cover the request topic: writer refused.
WAIT_S=4 run_pair limited --xml "$PKI/secure-service.xml" --profile rdesign_secure_service -- \
  --xml "$PKI/secure-limited.xml" --profile rdesign_secure_limited
if [[ $PUB_RC -eq 4 && $SUB_RC -eq 3 ]] && grep -q "not found in allow rule" "$WORK/limited.pub.log"; then
  pass "limited identity refused a writer on rdesign/weighting/request"
else
  fail "limited: sub=$SUB_RC pub=$PUB_RC"; cat "$WORK/limited.pub.log"
fi
# ... and allowed what it is granted (reading status from the service).
netns_exec cli timeout 30 "$PROBE" sub --topic rdesign/status --expect "$SECRET" --timeout-s 10 \
  --xml "$PKI/secure-limited.xml" --profile rdesign_secure_limited >"$WORK/status.sub.log" 2>&1 &
sub_pid=$!
sleep 0.5
netns_exec svc timeout 30 "$PROBE" pub --topic rdesign/status --text "$SECRET" --count 3 \
  --wait-match-s 10 --xml "$PKI/secure-service.xml" --profile rdesign_secure_service \
  >"$WORK/status.pub.log" 2>&1
status_pub=$?
wait "$sub_pid"
status_sub=$?
if [[ $status_pub -eq 0 && $status_sub -eq 0 ]]; then
  pass "limited identity reads the status topic it is granted"
else
  fail "limited status read: pub=$status_pub sub=$status_sub"
fi

# 5. Tampered permissions (one grant widened after signing): the participant is not created.
mkdir -p "$WORK/tampered"
cp "$PKI"/* "$WORK/tampered/"
sed -i 's#<topic>rdesign/status</topic>#<topic>*</topic>#' "$WORK/tampered/permissions.p7s"
sed "s#$PKI/#$WORK/tampered/#g" "$PKI/secure-limited.xml" >"$WORK/tampered/secure-limited.xml"
if cmp -s "$PKI/permissions.p7s" "$WORK/tampered/permissions.p7s"; then
  fail "tampering did not change the permissions file"
fi
netns_exec cli timeout 30 "$PROBE" pub --topic rdesign/weighting/request --text x --wait-match-s 2 \
  --xml "$WORK/tampered/secure-limited.xml" --profile rdesign_secure_limited \
  >"$WORK/tampered.pub.log" 2>&1
rc=$?
if [[ $rc -eq 5 ]]; then
  pass "tampered permissions rejected (participant not created)"
else
  fail "tampered permissions: exit $rc"; cat "$WORK/tampered.pub.log"
fi

if ((FAILURES > 0)); then
  echo "secure_probe_test: $FAILURES failure(s); logs were in $WORK"
  exit 1
fi
echo "secure_probe_test: all checks passed"
