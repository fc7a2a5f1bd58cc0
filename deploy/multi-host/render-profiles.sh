#!/usr/bin/env bash
# Writes the Fast DDS discovery-server profiles for a multi-host rdesign deployment:
#
#   render-profiles.sh OUT.xml [ENV_FILE]
#
# from these variables (read from ENV_FILE, default deploy/rdesignd.env, then the environment):
#   RDESIGN_DS_PRIMARY   address:port of the primary discovery server   (e.g. 10.0.0.10:11811)
#   RDESIGN_DS_BACKUP    address:port of the backup discovery server    (e.g. 10.0.0.11:11811)
#   RDESIGN_DDS_LEASE_S  participant lease duration in seconds (default 10): how long a crashed
#                        host's endpoints stay matched; announcements go at a third of it
#   RDESIGN_DS_KIND      SERVER (default) or BACKUP (keeps its discovery database in
#                        server-<prefix>.json in its working directory and restores it on
#                        restart). Restart a crashed SERVER only after the lease has passed, so
#                        that every participant re-sends it all its endpoints (tests/scaleout:
#                        with BACKUP on Fast DDS 2.9.1, restarted instances were not matched).
#
# Profiles in OUT.xml (select with `--profile NAME` / RDESIGN_DDS_PROFILE, or with
# `fast-discovery-server -x NAME@OUT.xml` for the servers):
#   rdesign_ds_primary       SERVER, GUID prefix of `fast-discovery-server -i 0`, listening on
#                            RDESIGN_DS_PRIMARY, connected to the backup
#   rdesign_ds_backup        SERVER, prefix of `-i 1`, listening on RDESIGN_DS_BACKUP, connected
#                            to the primary (either one alone keeps discovery going)
#   rdesign_ds_client        CLIENT of both servers: rdesignd instances and the rdesign clients
#                            (they discover only the endpoints they match)
#   rdesign_ds_super_client  SUPER_CLIENT of both: monitoring tools that must see every endpoint
#
# Fast DDS 2.9 does not support DDS Security on the discovery server; secured set-ups use simple
# discovery with initial peers instead (deploy/security/make-pki.sh, RDESIGN_SEC_PEERS).
set -euo pipefail
OUT=${1:?usage: render-profiles.sh OUT.xml [ENV_FILE]}
HERE=$(cd "$(dirname "$0")" && pwd)
ENV_FILE=${2:-$HERE/../rdesignd.env}
declare -A from_env=()
for var in RDESIGN_DS_PRIMARY RDESIGN_DS_BACKUP RDESIGN_DDS_LEASE_S RDESIGN_DS_KIND; do
  [[ -n "${!var:-}" ]] && from_env[$var]=${!var}
done
if [[ -f "$ENV_FILE" ]]; then
  set -a
  # shellcheck disable=SC1090
  source "$ENV_FILE"
  set +a
fi
# The caller's environment wins over the file.
for var in "${!from_env[@]}"; do printf -v "$var" '%s' "${from_env[$var]}"; done

PRIMARY=${RDESIGN_DS_PRIMARY:?RDESIGN_DS_PRIMARY (address:port) is not set}
BACKUP=${RDESIGN_DS_BACKUP:?RDESIGN_DS_BACKUP (address:port) is not set}
LEASE=${RDESIGN_DDS_LEASE_S:-10}
KIND=${RDESIGN_DS_KIND:-SERVER}
[[ $KIND == BACKUP || $KIND == SERVER ]] || { echo "render-profiles: RDESIGN_DS_KIND must be BACKUP or SERVER" >&2; exit 2; }
split() {  # address:port -> "address port"
  local addr=${1%:*} port=${1##*:}
  [[ "$addr" != "$1" && "$port" =~ ^[0-9]+$ ]] || { echo "render-profiles: '$1' is not address:port" >&2; exit 2; }
  echo "$addr $port"
}
read -r P_ADDR P_PORT < <(split "$PRIMARY")
read -r B_ADDR B_PORT < <(split "$BACKUP")
[[ "$LEASE" =~ ^[0-9]+$ && $LEASE -ge 2 ]] || { echo "render-profiles: RDESIGN_DDS_LEASE_S must be an integer >= 2" >&2; exit 2; }
ANNOUNCE=$(( LEASE / 3 > 0 ? LEASE / 3 : 1 ))

# The prefixes `fast-discovery-server -i 0` and `-i 1` use ("DS" id "_EPROSIMA").
P_PREFIX=44.53.00.5f.45.50.52.4f.53.49.4d.41
B_PREFIX=44.53.01.5f.45.50.52.4f.53.49.4d.41

locator() {  # address port indent
  cat <<XML
$3<metatrafficUnicastLocatorList>
$3  <locator><udpv4><address>$1</address><port>$2</port></udpv4></locator>
$3</metatrafficUnicastLocatorList>
XML
}
remote() {  # prefix address port
  cat <<XML
            <RemoteServer prefix="$1">
$(locator "$2" "$3" "              ")
            </RemoteServer>
XML
}
timing() {
  cat <<XML
          <leaseDuration><sec>$LEASE</sec></leaseDuration>
          <leaseAnnouncement><sec>$ANNOUNCE</sec></leaseAnnouncement>
XML
}
server() {  # name prefix address port other-prefix other-address other-port
  cat <<XML
    <participant profile_name="$1">
      <rtps>
        <prefix>$2</prefix>
        <builtin>
          <discovery_config>
            <discoveryProtocol>$KIND</discoveryProtocol>
            <discoveryServersList>
$(remote "$5" "$6" "$7")
            </discoveryServersList>
$(timing)
          </discovery_config>
$(locator "$3" "$4" "          ")
        </builtin>
      </rtps>
    </participant>
XML
}
client() {  # name protocol
  cat <<XML
    <participant profile_name="$1">
      <rtps>
        <builtin>
          <discovery_config>
            <discoveryProtocol>$2</discoveryProtocol>
            <discoveryServersList>
$(remote "$P_PREFIX" "$P_ADDR" "$P_PORT")
$(remote "$B_PREFIX" "$B_ADDR" "$B_PORT")
            </discoveryServersList>
            <clientAnnouncementPeriod><sec>$ANNOUNCE</sec></clientAnnouncementPeriod>
$(timing)
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
XML
}

tmp=$(mktemp "${OUT}.XXXXXX")
{
  cat <<XML
<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated by deploy/multi-host/render-profiles.sh: primary $PRIMARY, backup $BACKUP,
     lease ${LEASE} s. Do not edit; change deploy/rdesignd.env and render again. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
XML
  server rdesign_ds_primary "$P_PREFIX" "$P_ADDR" "$P_PORT" "$B_PREFIX" "$B_ADDR" "$B_PORT"
  server rdesign_ds_backup "$B_PREFIX" "$B_ADDR" "$B_PORT" "$P_PREFIX" "$P_ADDR" "$P_PORT"
  client rdesign_ds_client CLIENT
  client rdesign_ds_super_client SUPER_CLIENT
  cat <<XML
  </profiles>
</dds>
XML
} >"$tmp"
mv "$tmp" "$OUT"
chmod 0644 "$OUT"
echo "render-profiles: wrote $OUT (primary $PRIMARY, backup $BACKUP)"
