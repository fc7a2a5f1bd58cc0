#!/usr/bin/env bash
# deploy/security/make-pki.sh, checked with openssl alone: identities chain to the CA and the
# rogue does not; the signed documents verify and a changed one does not; private keys are 0600;
# the permissions name each certificate's subject; a second run into another directory works
# without prompts (CI). The grants, read with xmllint from the signed permissions (what Fast DDS
# reads): each client identity (--client NAME, CN=NAME) subscribes to the reply and progress
# topics only in its own partitions rdesign.client.NAME and rdesign.client.NAME-*, in exactly one
# allow_rule (Fast DDS takes the first rule whose topics match); the service publishes them in
# rdesign.client.* only; requests, cancel and status keep partition *; bad client names are
# refused.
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
command -v xmllint >/dev/null || { echo "FAIL: xmllint missing (scripts/install-deps.sh: libxml2-utils)"; exit 1; }
bash "$MAKE_PKI" "$WORK/a" --client client --client client2 --with-test-identities </dev/null \
  || { echo "FAIL: make-pki run"; exit 1; }
bash "$MAKE_PKI" "$WORK/b" </dev/null || { echo "FAIL: make-pki second run"; exit 1; }
A=$WORK/a
for id in service client client2 limited; do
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

# The grants as Fast DDS reads them: the signed text of permissions.p7s.
# (-text strips the MIME header; S/MIME text is signed with CRLF line ends.)
signed_text() { openssl smime -verify -text -in "$1" -CAfile "$2" 2>/dev/null | tr -d '\r'; }
signed_text "$A/permissions.p7s" "$A/ca.cert.pem" >"$WORK/signed.xml"
check "the signed permissions are permissions.xml" cmp -s "$WORK/signed.xml" "$A/permissions.xml"
# partitions GRANT DIRECTION TOPIC: the sorted partitions of the allow_rules of GRANT whose
# DIRECTION (publish|subscribe) lists TOPIC, one per line.
partitions() {
  xmllint --xpath "//grant[@name='$1']/allow_rule/$2[topics/topic='$3']/partitions/partition" \
    "$WORK/signed.xml" 2>/dev/null | sed 's#</partition>#\n#g; s#<partition>##g; s#<partition/>##g' \
    | sed '/^$/d' | sort | paste -sd' '
}
rules() {  # GRANT DIRECTION TOPIC: how many allow_rules of GRANT list TOPIC under DIRECTION
  xmllint --xpath "count(//grant[@name='$1']/allow_rule[$2/topics/topic='$3'])" "$WORK/signed.xml"
}
expect() {  # description actual expected
  if [[ "$2" == "$3" ]]; then echo "ok: $1 ($2)"; else echo "FAIL: $1: got '$2', want '$3'"; FAILURES=$((FAILURES + 1)); fi
}
for name in client client2; do
  g=rdesign_client_$name
  expect "$name certificate has CN=$name" \
    "$(openssl x509 -in "$A/$name.cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')" \
    "CN=$name,O=rdesign,C=ES"
  for topic in 'rdesign/*/reply' rdesign/progress; do
    expect "$name subscribes to $topic only in its own partitions" \
      "$(partitions "$g" subscribe "$topic")" "rdesign.client.$name rdesign.client.$name-*"
    expect "$name has one allow_rule for $topic" "$(rules "$g" subscribe "$topic")" 1
    expect "$name does not publish $topic" "$(rules "$g" publish "$topic")" 0
  done
  for topic in 'rdesign/*/request' rdesign/cancel; do
    expect "$name publishes $topic in *" "$(partitions "$g" publish "$topic")" '*'
  done
  expect "$name subscribes to rdesign/status in *" "$(partitions "$g" subscribe rdesign/status)" '*'
  expect "$name does not publish rdesign/status" "$(rules "$g" publish rdesign/status)" 0
done
for topic in 'rdesign/*/reply' rdesign/progress; do
  expect "service publishes $topic in every client partition only" \
    "$(partitions rdesign_service publish "$topic")" 'rdesign.client.*'
  expect "service does not subscribe to $topic" "$(rules rdesign_service subscribe "$topic")" 0
done
expect "service publishes rdesign/status in *" "$(partitions rdesign_service publish rdesign/status)" '*'
for topic in 'rdesign/*/request' rdesign/cancel; do
  expect "service subscribes to $topic in *" "$(partitions rdesign_service subscribe "$topic")" '*'
  expect "service does not publish $topic" "$(rules rdesign_service publish "$topic")" 0
done
expect "limited subscribes to rdesign/status only" \
  "$(xmllint --xpath "count(//grant[@name='rdesign_limited']//topic)" "$WORK/signed.xml")/$(partitions rdesign_limited subscribe rdesign/status)" '1/*'
expect "every grant defaults to DENY" \
  "$(xmllint --xpath "count(//grant[default='DENY'])" "$WORK/signed.xml")/$(xmllint --xpath "count(//grant)" "$WORK/signed.xml")" 4/4
expect "rogue impersonates the first client (CN=client)" \
  "$(openssl x509 -in "$A/rogue.cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')" "CN=client,O=rdesign,C=ES"
# Without --client: one client identity "client", the file names the tests and docs use.
for f in client.cert.pem client.key.pem secure-client.xml; do check "default run writes $f" test -f "$WORK/b/$f"; done
expect "default client grant: own partitions" \
  "$(signed_text "$WORK/b/permissions.p7s" "$WORK/b/ca.cert.pem" \
    | xmllint --xpath "//grant[@name='rdesign_client_client']/allow_rule/subscribe[topics/topic='rdesign/progress']/partitions" - \
    | tr -d ' \n')" "<partitions><partition>rdesign.client.client</partition><partition>rdesign.client.client-*</partition></partitions>"
for bad_name in a-b 'a*' service '' "$(printf 'x%.0s' {1..65})"; do
  check_not "make-pki refuses --client '${bad_name:0:12}'" bash "$MAKE_PKI" "$WORK/bad" --client "$bad_name"
done
check_not "make-pki refuses a client name given twice" bash "$MAKE_PKI" "$WORK/bad" --client x --client x
check_not "make-pki refuses the replaced RDESIGN_TOPICS_SERVICE_WRITES" \
  env RDESIGN_TOPICS_SERVICE_WRITES=x bash "$MAKE_PKI" "$WORK/bad"
check_not "two runs make different CAs (no fixed keys in the tree)" cmp -s "$A/ca.key.pem" "$WORK/b/ca.key.pem"
((FAILURES == 0)) || { echo "make_pki_test: $FAILURES failure(s)"; exit 1; }
echo "make_pki_test: all checks passed"
