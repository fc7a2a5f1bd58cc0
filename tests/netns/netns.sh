#!/usr/bin/env bash
# Test "hosts" on one machine: network namespaces joined by veth links to a private bridge that
# lives in its own namespace. Source this file from a test script:
#
#   source tests/netns/netns.sh
#   netns_require                 # exit 77 (ctest SKIP) when namespaces cannot be made
#   netns_make_hosts ds svc1 svc2 client
#   netns_exec svc1 build/bin/rdesignd ...
#   netns_addr svc1               # -> 10.250.0.3
#
# Only addresses of the project's own test hosts are used: 10.250.0.0/24 inside the private
# topology (and each namespace's own loopback). Nothing is routed to or from the machine's real
# interfaces. Each topology is isolated (its own bridge namespace), so tests that run in parallel
# may use the same addresses without seeing each other. Everything is removed on exit (trap).

NETNS_SUBNET=${NETNS_SUBNET:-10.250.0}
NETNS_TAG=${NETNS_TAG:-r6$(printf '%04x' $(($$ % 65536)))}
NETNS_HOSTS=()
NETNS_SWITCH=""
declare -A NETNS_ADDR
declare -A NETNS_IF

netns_log() { echo "netns: $*" >&2; }

# Exits 77 (SKIP) with a clear message unless this process may create network namespaces.
netns_require() {
  if [[ $(id -u) -ne 0 ]]; then
    echo "SKIP: network-namespace tests need root (ip netns add); run as root or in CI as root"
    exit 77
  fi
  if ! command -v ip >/dev/null; then
    echo "SKIP: the ip tool (iproute2) is missing"
    exit 77
  fi
  local probe="${NETNS_TAG}probe"
  if ! ip netns add "$probe" 2>/dev/null; then
    echo "SKIP: this machine cannot create network namespaces (ip netns add failed)"
    exit 77
  fi
  if ! ip netns exec "$probe" ip link add vprobe type veth peer name vprobe2 2>/dev/null; then
    ip netns del "$probe" 2>/dev/null
    echo "SKIP: this machine cannot create veth links inside a namespace"
    exit 77
  fi
  ip netns del "$probe"
}

# Kills every process inside the topology's namespaces, then deletes the namespaces.
netns_cleanup() {
  local ns pids
  for ns in "${NETNS_HOSTS[@]}" "$NETNS_SWITCH"; do
    [[ -n "$ns" ]] || continue
    pids=$(ip netns pids "$ns" 2>/dev/null || true)
    if [[ -n "$pids" ]]; then
      # shellcheck disable=SC2086
      kill -TERM $pids 2>/dev/null || true
    fi
  done
  sleep 0.3
  for ns in "${NETNS_HOSTS[@]}" "$NETNS_SWITCH"; do
    [[ -n "$ns" ]] || continue
    pids=$(ip netns pids "$ns" 2>/dev/null || true)
    if [[ -n "$pids" ]]; then
      # shellcheck disable=SC2086
      kill -KILL $pids 2>/dev/null || true
    fi
    ip netns del "$ns" 2>/dev/null || true
  done
  NETNS_HOSTS=()
  NETNS_SWITCH=""
}

# The namespace name of a logical host.
netns_name() { echo "${NETNS_TAG}-$1"; }

# netns_make_hosts NAME... : one namespace per name, each with lo up and a veth link to the
# private bridge; addresses ${NETNS_SUBNET}.2, .3, ... in the order given.
netns_make_hosts() {
  trap netns_cleanup EXIT
  trap 'exit 130' INT TERM
  NETNS_SWITCH="${NETNS_TAG}-sw"
  ip netns add "$NETNS_SWITCH"
  ip -n "$NETNS_SWITCH" link set lo up
  ip -n "$NETNS_SWITCH" link add br0 type bridge
  ip -n "$NETNS_SWITCH" link set br0 up
  local i=2 host ns ifname
  for host in "$@"; do
    ns=$(netns_name "$host")
    ifname="eth0"
    ip netns add "$ns"
    NETNS_HOSTS+=("$ns")
    ip -n "$ns" link set lo up
    # Create the pair inside the switch namespace, then move one end into the host.
    ip -n "$NETNS_SWITCH" link add "p$i" type veth peer name "h$i"
    ip -n "$NETNS_SWITCH" link set "h$i" netns "$ns"
    ip -n "$ns" link set "h$i" name "$ifname"
    ip -n "$NETNS_SWITCH" link set "p$i" master br0
    ip -n "$NETNS_SWITCH" link set "p$i" up
    ip -n "$ns" addr add "${NETNS_SUBNET}.$i/24" dev "$ifname"
    ip -n "$ns" link set "$ifname" up
    # DDS simple discovery uses multicast (239.255.0.1): route it over the test link, unless the
    # test wants to prove that discovery goes through the discovery servers (NETNS_MULTICAST=0).
    if [[ ${NETNS_MULTICAST:-1} == 1 ]]; then
      ip -n "$ns" route add 224.0.0.0/4 dev "$ifname"
    else
      ip -n "$ns" link set "$ifname" multicast off
    fi
    NETNS_ADDR[$host]="${NETNS_SUBNET}.$i"
    NETNS_IF[$host]="$ifname"
    i=$((i + 1))
  done
  netns_log "made hosts: $(for h in "$@"; do printf '%s=%s ' "$h" "${NETNS_ADDR[$h]}"; done)"
}

netns_addr() { echo "${NETNS_ADDR[$1]}"; }
netns_if() { echo "${NETNS_IF[$1]}"; }

# netns_exec HOST CMD... : runs CMD on HOST.
netns_exec() {
  local host=$1
  shift
  ip netns exec "$(netns_name "$host")" "$@"
}

# netns_kill_host HOST : SIGKILL every process on HOST (a host that dies; its link stays).
netns_kill_host() {
  local pids
  pids=$(ip netns pids "$(netns_name "$1")" 2>/dev/null || true)
  if [[ -n "$pids" ]]; then
    # shellcheck disable=SC2086
    kill -KILL $pids 2>/dev/null || true
  fi
}

# netns_link HOST up|down : cuts or restores HOST's network link (a partition, not a crash).
netns_link() {
  ip -n "$(netns_name "$1")" link set "${NETNS_IF[$1]}" "$2"
}

# netns_udp_peers_profile PROFILE HOST... : prints a Fast DDS profiles document whose participant
# PROFILE uses UDP only and discovers the HOSTs by initial peers. UDP only, because the namespaces
# share /dev/shm: with the builtin shared-memory transport an exchange between two "hosts" could
# bypass their link (and a capture of it).
netns_udp_peers_profile() {
  local profile=$1 host
  shift
  cat <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <transport_descriptors><transport_descriptor>
    <transport_id>netns_udp</transport_id><type>UDPv4</type>
  </transport_descriptor></transport_descriptors>
  <participant profile_name="$profile"><rtps>
    <userTransports><transport_id>netns_udp</transport_id></userTransports>
    <useBuiltinTransports>false</useBuiltinTransports>
    <builtin><initialPeersList>
$(for host in "$@"; do echo "      <locator><udpv4><address>$(netns_addr "$host")</address></udpv4></locator>"; done)
    </initialPeersList></builtin>
  </rtps></participant>
</profiles></dds>
XML
}

# Packet captures of a host's link (tcpdump). In libpcap's immediate mode: without it, packets
# wait in the kernel's ring buffer until a block fills or times out, and those still there when
# tcpdump stops are never written (seen: "0 packets captured, 94 packets received by filter"
# for a short exchange, so a secured capture held 0 packets in a CI run).
# Use: netns_capture_start HOST PCAP; run the exchange; netns_capture_stop PCAP.
#
# netns_capture_start HOST PCAP : starts capturing HOST's link into PCAP and returns once tcpdump
# says it is listening (non-zero, with tcpdump's message on stderr, if it does not within 10 s).
netns_capture_start() {
  local host=$1 pcap=$2 tries
  # Not through netns_exec in a subshell: $! must be tcpdump itself (ip netns exec execs it),
  # so that netns_capture_stop's signal reaches it and its wait returns.
  ip netns exec "$(netns_name "$host")" tcpdump -i "$(netns_if "$host")" --immediate-mode -U -s 0 \
    -w "$pcap" 2>"$pcap.err" &
  NETNS_CAPTURE_PID=$!
  for ((tries = 0; tries < 200; tries++)); do
    grep -q "listening on" "$pcap.err" 2>/dev/null && return 0
    kill -0 "$NETNS_CAPTURE_PID" 2>/dev/null || break
    sleep 0.05
  done
  netns_log "tcpdump did not start listening on $host: $(tr '\n' ' ' <"$pcap.err")"
  return 1
}

# netns_capture_stop PCAP : ends a capture whose exchange has just finished. tcpdump writes
# packets in the order they arrive, so once the file holds a packet that arrived after this call
# (the hosts keep some traffic going: status, heartbeats, discovery), every packet of the
# exchange before it is in the file. Waits up to 10 s for one, stops tcpdump, prints its
# summary, and returns non-zero when none came: the capture may then be incomplete. (tcpdump's
# own "received by the filter" count is no such proof: it also counts packets that arrive while
# tcpdump stops, which are never written.)
netns_capture_stop() {
  local pcap=$1 since tries last="" after=0 captured received
  since=$(date +%s.%N)
  for ((tries = 0; tries < 200; tries++)); do
    last=$(tcpdump -tt -n -r "$pcap" 2>/dev/null | tail -1 | cut -d' ' -f1)
    if [[ -n $last ]] && awk -v a="$last" -v b="$since" 'BEGIN { exit !(a > b) }'; then
      after=1
      break
    fi
    sleep 0.05
  done
  kill -TERM "$NETNS_CAPTURE_PID" 2>/dev/null
  wait "$NETNS_CAPTURE_PID" 2>/dev/null
  captured=$(sed -n 's/^\([0-9]*\) packets\? captured.*/\1/p' "$pcap.err")
  received=$(sed -n 's/^\([0-9]*\) packets\? received by filter.*/\1/p' "$pcap.err")
  echo "capture $(basename "$pcap"): ${captured:-?} packets written (${received:-?} received by" \
    "the filter), the last at ${last:-none}, the exchange ended at $since"
  ((after == 1))
}

# netns_capture_udp_packets PCAP HOST HOST : the UDP datagrams between the two hosts in PCAP (ARP
# and IPv6 chatter are not the exchange).
netns_capture_udp_packets() {
  tcpdump -n -r "$1" "udp and host $(netns_addr "$2") and host $(netns_addr "$3")" 2>/dev/null | wc -l
}
