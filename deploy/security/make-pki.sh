#!/usr/bin/env bash
# Creates the DDS Security set-up for rdesign in OUT_DIR (no prompts; safe to run in CI):
#   ca.cert.pem / ca.key.pem          the identity and permissions CA (ECDSA P-256, self-signed)
#   <id>.cert.pem / <id>.key.pem      identities signed by that CA: service, limited, and one per
#                                     client name (--client NAME, repeatable; default: "client")
#   governance.xml / governance.p7s   domain rules, S/MIME-signed by the CA
#   permissions.xml / permissions.p7s grants per identity, S/MIME-signed by the CA
#   secure-<id>.xml                   a Fast DDS participant profile "rdesign_secure_<id>" with the
#                                     builtin PKI-DH, Access-Permissions and AES-GCM-GMAC plugins
# With --with-test-identities also:
#   rogue.cert.pem / rogue.key.pem    an identity signed by a *different* CA (rogue-ca.*), with the
#                                     CN of the first client
#
# Usage: make-pki.sh OUT_DIR [--client NAME]... [--with-test-identities]
#   A client NAME is 1-64 letters, digits or '_' (no '-': it separates the name from the rest of
#   a client id, below); not service, limited, rogue or ca. Its certificate has CN=NAME.
#
# Who may do what (permissions.xml; default DENY in every grant, so everything not allowed is
# denied). Every grant has one allow_rule per partition set, because Fast DDS 2.9 (Permissions.cpp)
# decides a topic by the FIRST allow_rule whose topics match it and then accepts any partition
# listed anywhere in that rule (all its <publish> or all its <subscribe> criteria together), so
# topics with different partition sets must not share a rule. Partitions are matched as fnmatch
# patterns (StringMatching::matchPattern, FNM_NOESCAPE): "*" also matches the default (empty)
# partition, "rdesign.client.*" every client reply partition.
#   service  rule 1: publishes replies, progress  in partitions rdesign.client.*  (every client's)
#            rule 2: publishes status             in *
#                    subscribes to requests, cancel in *
#   client NAME (one grant each, subject CN=NAME)
#            rule 1: subscribes to replies, progress in partitions rdesign.client.NAME and
#                    rdesign.client.NAME-* only: its own reply partitions. A client with this
#                    certificate must use client id NAME or NAME-<anything> (rdesign --client-id,
#                    rdesign-load --client-id-prefix); a reader in another client's partition is
#                    refused by Access-Permissions (locally when it is created, and by the service
#                    when it would match: check_remote_datareader applies the same grant).
#            rule 2: publishes requests, cancel  in *
#                    subscribes to status        in *
#   limited  subscribes to status only (a monitoring identity; the tests use it to show that a
#            client whose permissions do not cover the request topic is refused)
#
# Topic names: the defaults below are the service's (service/, idl/); override with the
# environment (space-separated lists, fnmatch patterns allowed) if they change:
#   RDESIGN_TOPICS_CLIENT_WRITES   requests and cancel       (default "rdesign/*/request rdesign/cancel")
#   RDESIGN_TOPICS_CLIENT_REPLIES  written into the client partitions (default
#                                  "rdesign/*/reply rdesign/progress")
#   RDESIGN_TOPICS_STATUS          the service's status (default "rdesign/status")
# Other knobs: RDESIGN_SEC_DOMAIN_MAX (domain ids 0..max covered, default 232),
#   RDESIGN_SEC_PEERS (space-separated host addresses: the secure-*.xml profiles then use simple
#   discovery with these initial peers and no multicast, for networks without multicast),
#   RDESIGN_SEC_DAYS (certificate validity, default 3650), RDESIGN_SEC_PROTECTION (ENCRYPT|SIGN,
#   default ENCRYPT), RDESIGN_SEC_ORG (subject O=, default rdesign).
set -euo pipefail

usage() { echo "usage: $0 OUT_DIR [--client NAME]... [--with-test-identities]" >&2; exit 2; }
[[ $# -ge 1 ]] || usage
OUT=$1
shift
WITH_TEST=0
CLIENTS=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --with-test-identities) WITH_TEST=1 ;;
    --client)
      [[ $# -ge 2 ]] || usage
      CLIENTS+=("$2")
      shift
      ;;
    *) usage ;;
  esac
  shift
done
((${#CLIENTS[@]} > 0)) || CLIENTS=(client)
for name in "${CLIENTS[@]}"; do
  # No '-' (the separator of the client-id namespace NAME-*: with "a" and "a-b" both allowed,
  # a's namespace would cover b's) and no fnmatch or XML metacharacters.
  if [[ ! $name =~ ^[A-Za-z0-9_]{1,64}$ ]]; then
    echo "make-pki: --client \"$name\": a client name is 1-64 letters, digits or '_'" >&2
    exit 2
  fi
  case "$name" in service | limited | rogue | ca)
    echo "make-pki: --client $name: the name is taken by another identity" >&2; exit 2 ;;
  esac
done
if [[ $(printf '%s\n' "${CLIENTS[@]}" | sort | uniq -d) ]]; then
  echo "make-pki: --client given twice with the same name" >&2
  exit 2
fi
if [[ -n "${RDESIGN_TOPICS_SERVICE_WRITES:-}" ]]; then
  # Split since the per-client grants: say so instead of silently ignoring the old knob.
  echo "make-pki: RDESIGN_TOPICS_SERVICE_WRITES is replaced by RDESIGN_TOPICS_CLIENT_REPLIES and RDESIGN_TOPICS_STATUS" >&2
  exit 2
fi

command -v openssl >/dev/null || { echo "make-pki: openssl not found (scripts/install-deps.sh)" >&2; exit 1; }

# service/dds/endpoints.h: rdesign/<kind>/request, rdesign/<kind>/reply, rdesign/status,
# rdesign/progress, rdesign/cancel (content-filtered topics are checked as their related topic).
CLIENT_WRITES=${RDESIGN_TOPICS_CLIENT_WRITES:-"rdesign/*/request rdesign/cancel"}
CLIENT_REPLIES=${RDESIGN_TOPICS_CLIENT_REPLIES:-"rdesign/*/reply rdesign/progress"}
STATUS_TOPICS=${RDESIGN_TOPICS_STATUS:-"rdesign/status"}
# service/dds/endpoints.h kClientPartitionPrefix: a client's replies and progress travel in
# partition "rdesign.client.<client_id>".
CLIENT_PARTITION_PREFIX=rdesign.client.
DOMAIN_MAX=${RDESIGN_SEC_DOMAIN_MAX:-232}
DAYS=${RDESIGN_SEC_DAYS:-3650}
PROTECTION=${RDESIGN_SEC_PROTECTION:-ENCRYPT}
ORG=${RDESIGN_SEC_ORG:-rdesign}
case "$PROTECTION" in ENCRYPT|SIGN) ;; *) echo "make-pki: RDESIGN_SEC_PROTECTION must be ENCRYPT or SIGN" >&2; exit 2 ;; esac

mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
umask 077   # private keys must not be world readable
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

subject() { echo "/C=ES/O=$ORG/CN=$1"; }
# Fast DDS compares the permissions' subject_name with the certificate's subject as X.509 names;
# the RFC 2253 form (most specific first) is what its examples use.
subject_rfc2253() { openssl x509 -in "$1" -noout -subject -nameopt RFC2253 | sed 's/^subject=//'; }

make_ca() {  # name CN
  local name=$1 cn=$2
  openssl ecparam -name prime256v1 -genkey -noout -out "$OUT/$name.key.pem" 2>/dev/null
  openssl req -new -x509 -sha256 -days "$DAYS" -key "$OUT/$name.key.pem" \
    -subj "$(subject "$cn")" -out "$OUT/$name.cert.pem" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature"
}

make_identity() {  # name CN ca-name
  local name=$1 cn=$2 ca=$3
  openssl ecparam -name prime256v1 -genkey -noout -out "$OUT/$name.key.pem" 2>/dev/null
  openssl req -new -sha256 -key "$OUT/$name.key.pem" -subj "$(subject "$cn")" -out "$WORK/$name.csr"
  cat >"$WORK/$name.ext" <<EXT
basicConstraints=critical,CA:FALSE
keyUsage=critical,digitalSignature,keyAgreement
EXT
  openssl x509 -req -sha256 -days "$DAYS" -in "$WORK/$name.csr" \
    -CA "$OUT/$ca.cert.pem" -CAkey "$OUT/$ca.key.pem" -CAcreateserial -CAserial "$WORK/$ca.srl" \
    -extfile "$WORK/$name.ext" -out "$OUT/$name.cert.pem" 2>/dev/null
  openssl verify -CAfile "$OUT/$ca.cert.pem" "$OUT/$name.cert.pem" >/dev/null
}

topic_list() {  # words -> <topic> lines (patterns stay patterns: no globbing here)
  local - t
  set -f
  for t in $1; do printf '              <topic>%s</topic>\n' "$t"; done
}

make_ca ca "rdesign CA"
make_identity service rdesignd ca
for name in "${CLIENTS[@]}"; do make_identity "$name" "$name" ca; done
make_identity limited rdesign-monitor ca
if ((WITH_TEST)); then
  make_ca rogue-ca "rogue CA"
  make_identity rogue "${CLIENTS[0]}" rogue-ca   # same CN as the first client, wrong CA
fi

# A day of slack for hosts whose clocks disagree a little.
NOT_BEFORE=$(date -u -d "-1 day" +%Y-%m-%dT%H:%M:%S)
NOT_AFTER=$(date -u -d "+$DAYS days" +%Y-%m-%dT%H:%M:%S)

cat >"$OUT/governance.xml" <<EOF2
<?xml version="1.0" encoding="UTF-8"?>
<!-- rdesign governance: only authenticated participants join; discovery, liveliness and every
     topic's data are protected ($PROTECTION); read and write access are checked against the
     signed permissions. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>0</min><max>$DOMAIN_MAX</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>$PROTECTION</discovery_protection_kind>
      <liveliness_protection_kind>$PROTECTION</liveliness_protection_kind>
      <rtps_protection_kind>$PROTECTION</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>$PROTECTION</metadata_protection_kind>
          <data_protection_kind>$PROTECTION</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF2

partition_list() {  # words -> <partition> lines
  local - p
  set -f
  for p in $1; do printf '            <partition>%s</partition>\n' "$p"; done
}

# criteria publish|subscribe topics partitions
criteria() {
  [[ -n "$2" ]] || return 0
  cat <<EOF2
        <$1>
          <topics>
$(topic_list "$2")
          </topics>
          <partitions>
$(partition_list "$3")
          </partitions>
        </$1>
EOF2
}

# allow_rule [publish-topics publish-partitions subscribe-topics subscribe-partitions]
allow_rule() {
  echo "      <allow_rule>"
  echo "        <domains><id_range><min>0</min><max>$DOMAIN_MAX</max></id_range></domains>"
  criteria publish "$1" "$2"
  criteria subscribe "$3" "$4"
  echo "      </allow_rule>"
}

grant_open() {  # name cert
  cat <<EOF2
    <grant name="$1">
      <subject_name>$(subject_rfc2253 "$2")</subject_name>
      <validity>
        <not_before>$NOT_BEFORE</not_before>
        <not_after>$NOT_AFTER</not_after>
      </validity>
EOF2
}
grant_close() {
  cat <<EOF2
      <default>DENY</default>
    </grant>
EOF2
}

{
  cat <<EOF2
<?xml version="1.0" encoding="UTF-8"?>
<!-- rdesign permissions: clients write requests and cancels, read status, and read replies and
     progress only in their own partitions (rdesign.client.NAME, rdesign.client.NAME-*); only the
     service does the reverse, into every client partition. Anything not allowed is denied.
     deploy/security/make-pki.sh explains the rule layout. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
EOF2
  # The order of the rules matters (file header): the per-client-partition topics first.
  grant_open rdesign_service "$OUT/service.cert.pem"
  allow_rule "$CLIENT_REPLIES" "${CLIENT_PARTITION_PREFIX}*" "" ""
  allow_rule "$STATUS_TOPICS" "*" "$CLIENT_WRITES" "*"
  grant_close
  for name in "${CLIENTS[@]}"; do
    grant_open "rdesign_client_$name" "$OUT/$name.cert.pem"
    allow_rule "" "" "$CLIENT_REPLIES" "${CLIENT_PARTITION_PREFIX}$name ${CLIENT_PARTITION_PREFIX}$name-*"
    allow_rule "$CLIENT_WRITES" "*" "$STATUS_TOPICS" "*"
    grant_close
  done
  grant_open rdesign_limited "$OUT/limited.cert.pem"
  allow_rule "" "" "$STATUS_TOPICS" "*"
  grant_close
  cat <<EOF2
  </permissions>
</dds>
EOF2
} >"$OUT/permissions.xml"

sign() {  # name [ca] : name.xml -> name.p7s (S/MIME, clear text, signed by the CA)
  local ca=${2:-ca}
  openssl smime -sign -text -in "$OUT/$1.xml" -out "$OUT/$1.p7s" \
    -signer "$OUT/$ca.cert.pem" -inkey "$OUT/$ca.key.pem"
  openssl smime -verify -in "$OUT/$1.p7s" -CAfile "$OUT/$ca.cert.pem" -out /dev/null 2>/dev/null
}
sign governance
sign permissions
if ((WITH_TEST)); then
  # The rogue is self-consistent (its own CA signed its identity, governance and permissions, the
  # same rules), so it starts; only the real participants' refusal keeps it out.
  cp "$OUT/governance.xml" "$OUT/rogue-governance.xml"
  sed "s#$(subject_rfc2253 "$OUT/${CLIENTS[0]}.cert.pem")#$(subject_rfc2253 "$OUT/rogue.cert.pem")#" \
    "$OUT/permissions.xml" >"$OUT/rogue-permissions.xml"
  sign rogue-governance rogue-ca
  sign rogue-permissions rogue-ca
fi

peers_xml() {  # simple discovery with initial peers (RDESIGN_SEC_PEERS), or nothing
  [[ -n "${RDESIGN_SEC_PEERS:-}" ]] || return 0
  local peer
  echo "        <builtin>"
  echo "          <initialPeersList>"
  for peer in $RDESIGN_SEC_PEERS; do
    echo "            <locator><udpv4><address>$peer</address></udpv4></locator>"
  done
  echo "          </initialPeersList>"
  echo "          <avoid_builtin_multicast>true</avoid_builtin_multicast>"
  echo "        </builtin>"
}

secure_profile() {  # identity [ca governance permissions]
  local id=$1 ca=${2:-ca} gov=${3:-governance} perm=${4:-permissions}
  cat >"$OUT/secure-$id.xml" <<EOF2
<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated by deploy/security/make-pki.sh: participant profile for identity "$id". Combine
     with a discovery profile from deploy/multi-host/ (secured set-ups use simple discovery with
     initial peers: Fast DDS 2.9 has no security on the discovery server). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <!-- UDP only: a secured set-up spans hosts, and shared memory would bypass the wire that
         the crypto plugin protects (and that the tests capture). -->
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>rdesign_secure_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="rdesign_secure_$id">
      <rtps>
        <userTransports><transport_id>rdesign_secure_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.identity_ca</name><value>file://$OUT/$ca.cert.pem</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.identity_certificate</name><value>file://$OUT/$id.cert.pem</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.private_key</name><value>file://$OUT/$id.key.pem</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.permissions_ca</name><value>file://$OUT/$ca.cert.pem</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.governance</name><value>file://$OUT/$gov.p7s</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.permissions</name><value>file://$OUT/$perm.p7s</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
$(peers_xml)
      </rtps>
    </participant>
  </profiles>
</dds>
EOF2
}
for id in service "${CLIENTS[@]}" limited; do secure_profile "$id"; done
if ((WITH_TEST)); then secure_profile rogue rogue-ca rogue-governance rogue-permissions; fi

# Public material readable by the service account; keys stay 0600.
chmod 0644 "$OUT"/*.cert.pem "$OUT"/*.xml "$OUT"/*.p7s
echo "make-pki: wrote $(ls "$OUT" | wc -l) files to $OUT"
