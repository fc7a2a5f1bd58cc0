#!/usr/bin/env bash
# deploy/security/make-pki.sh, checked with openssl alone: identities chain to the CA and the
# rogue does not; the signed documents verify and a changed one does not; private keys are 0600;
# the permissions name each certificate's subject; a second run into another directory works
# without prompts (CI).
set -uo pipefail
MAKE_PKI=$1
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
FAILURES=0
check() {  # description command...
  local what=$1
  shift
  if "$@" >/dev/null 2>&1; then echo "ok: $what"; else echo "FAIL: $what"; FAILURES=$((FAILURES + 1)); fi
}
check_not() {
  local what=$1
  shift
  if "$@" >/dev/null 2>&1; then echo "FAIL: $what"; FAILURES=$((FAILURES + 1)); else echo "ok: $what"; fi
}
bash "$MAKE_PKI" "$WORK/a" --with-test-identities </dev/null || { echo "FAIL: make-pki run"; exit 1; }
bash "$MAKE_PKI" "$WORK/b" </dev/null || { echo "FAIL: make-pki second run"; exit 1; }
A=$WORK/a
for id in service client limited; do
  check "$id certificate chains to the CA" openssl verify -CAfile "$A/ca.cert.pem" "$A/$id.cert.pem"
  subject=$(openssl x509 -in "$A/$id.cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  check "permissions name the $id subject" grep -q "<subject_name>$subject</subject_name>" "$A/permissions.xml"
  check "$id private key is 0600" test "$(stat -c %a "$A/$id.key.pem")" = 600
done
check_not "rogue certificate does not chain to the CA" openssl verify -CAfile "$A/ca.cert.pem" "$A/rogue.cert.pem"
check "rogue certificate chains to its own CA" openssl verify -CAfile "$A/rogue-ca.cert.pem" "$A/rogue.cert.pem"
for doc in governance permissions; do
  check "$doc.p7s verifies against the CA" openssl smime -verify -in "$A/$doc.p7s" -CAfile "$A/ca.cert.pem" -out /dev/null
  check_not "$doc.p7s does not verify against the rogue CA" openssl smime -verify -in "$A/$doc.p7s" -CAfile "$A/rogue-ca.cert.pem" -out /dev/null
done
sed 's#<default>DENY</default>#<default>ALLOW</default>#' "$A/permissions.p7s" >"$WORK/tampered.p7s"
check_not "a changed permissions.p7s no longer verifies" openssl smime -verify -in "$WORK/tampered.p7s" -CAfile "$A/ca.cert.pem" -out /dev/null
check "governance refuses unauthenticated participants" grep -q "<allow_unauthenticated_participants>false<" "$A/governance.xml"
check "client may publish the request topic" bash -c "sed -n '/grant name=\"rdesign_client\"/,/<subscribe>/p' '$A/permissions.xml' | grep -qF 'rdesign/*/request'"
check_not "service grant does not publish requests" bash -c "sed -n '/grant name=\"rdesign_service\"/,/<subscribe>/p' '$A/permissions.xml' | grep -qF 'rdesign/*/request'"
check_not "two runs make different CAs (no fixed keys in the tree)" cmp -s "$A/ca.key.pem" "$WORK/b/ca.key.pem"
((FAILURES == 0)) || { echo "make_pki_test: $FAILURES failure(s)"; exit 1; }
echo "make_pki_test: all checks passed"
