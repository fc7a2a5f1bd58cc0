<?xml version="1.0" encoding="UTF-8" ?>
<!--
  rdesign DDS profiles, loaded by rdesignd, rdesign and rdesign-load (the file is chosen by
  env RDESIGN_DDS_PROFILES_FILE or the build's default, the participant profile by
  -\-profile / env RDESIGN_DDS_PROFILE, the domain by -\-domain / env RDESIGN_DOMAIN).

  Participant profiles select the transport; the endpoint profiles are shared by all of them.
  Fast DDS 2.9 readers default to BEST_EFFORT: every reader below states its reliability.
  See docs/service.md for the protocol these QoS serve.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- Loopback only: nothing leaves the host. -->
      <transport_descriptor>
        <transport_id>rdesign_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- Participant ids probed through the initial peer 127.0.0.1. -->
        <maxInitialPeersRange>40</maxInitialPeersRange>
      </transport_descriptor>
      <!-- Shared memory; segments large enough for a result with big frequency grids. -->
      <transport_descriptor>
        <transport_id>rdesign_shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
      </transport_descriptor>
    </transport_descriptors>

    <!-- The embedded default: Fast DDS builtin transports (SHM between local processes, UDP to
         others), simple multicast discovery on this machine's networks. -->
    <participant profile_name="rdesign_default">
      <rtps>
        <name>rdesign</name>
      </rtps>
    </participant>

    <!-- UDPv4 over loopback only, unicast discovery through 127.0.0.1 (tests, one host). -->
    <participant profile_name="rdesign_udp">
      <rtps>
        <name>rdesign_udp</name>
        <builtin>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
        </builtin>
        <userTransports>
          <transport_id>rdesign_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!-- Shared memory only (discovery too): one host, no network. -->
    <participant profile_name="rdesign_shm">
      <rtps>
        <name>rdesign_shm</name>
        <userTransports>
          <transport_id>rdesign_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!--
      Requests: reliable, VOLATILE. A client sends only after its writer has matched the
      addressed instance's reader, and a
      request that a dying instance never answered is re-sent, with the same request id, to
      the next instance; a durable request would instead be replayed to *every* instance that
      joins later, and be computed twice. The depth covers a client's outstanding requests.
    -->
    <data_writer profile_name="rdesign_request_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>256</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
        <publishMode>
          <kind>SYNCHRONOUS</kind>
        </publishMode>
      </qos>
    </data_writer>
    <!-- The service takes requests off this history at once into its own bounded queue (which
         answers RESOURCE_EXHAUSTED); the depth only absorbs bursts between two takes. -->
    <data_reader profile_name="rdesign_request_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1024</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
    </data_reader>

    <!--
      Replies: reliable, VOLATILE, in a partition per client. The service writes each client's
      replies (and progress) with writers of its own in a Publisher of the partition
      "rdesign.client.<client_id>", where that client's reply readers are (service/dds/
      client_routes.h), so a reply goes on the wire only to its requester, not to every client.
      The known lost-reply race (a reply written before the writer has matched the requester's
      reply reader; likelier here, as a client's writer is made on its first request) is closed
      two ways, and no worker waits for discovery: a reply whose writer has not matched a
      reader of the requesting participant (the GUID prefix of the request's sample identity)
      is held by the service and written the moment the writer matches (the writer's match
      event wakes the routes' flusher; up to held_reply_ttl_s and max_held_replies); and the
      client retries with the same request id (answered from the service's result cache, not
      recomputed).
      Why not TRANSIENT_LOCAL, the other guard for late joiners: a reader that loses and
      regains its match (lease expiry, discovery servers restarted) would be sent the writer's
      last N replies again (duplicates), and the writer would keep N replies per client and
      kind in memory after they were acknowledged, where VOLATILE frees each once every matched
      reader has acknowledged it (that is also what lets an idle client's writers be deleted
      without losing a reply). allocated_samples keeps a writer per client small until used.
    -->
    <data_writer profile_name="rdesign_reply_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>256</depth>
        </historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples>
          <allocated_samples>4</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
        <publishMode>
          <kind>SYNCHRONOUS</kind>
        </publishMode>
      </qos>
    </data_writer>
    <data_reader profile_name="rdesign_reply_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>256</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
    </data_reader>

    <!-- Cancel: reliable, volatile (a cancel for a request nobody holds is moot). -->
    <data_writer profile_name="rdesign_cancel_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>64</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
    </data_writer>
    <data_reader profile_name="rdesign_cancel_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>256</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
    </data_reader>

    <!-- Progress: best effort, keep the latest few; a lost progress sample costs nothing. In the
         client's reply partition, like the replies (one writer per client route). -->
    <data_writer profile_name="rdesign_progress_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>4</depth>
        </historyQos>
        <resourceLimitsQos>
          <max_samples>4</max_samples>
          <allocated_samples>4</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>BEST_EFFORT</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
    </data_writer>
    <data_reader profile_name="rdesign_progress_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>8</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>BEST_EFFORT</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
    </data_reader>

    <!--
      Status: one keyed instance per rdesignd, TRANSIENT_LOCAL depth 1, so a client that
      starts later sees every live instance at once (that is what durability is for here).
      MANUAL_BY_TOPIC liveliness with a 2 s lease, asserted by the service's status loop (it
      writes every 0.5 s): a hung or killed instance is noticed within the lease, not after
      the participant's 20 s lease.
    -->
    <data_writer profile_name="rdesign_status_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>TRANSIENT_LOCAL</kind>
        </durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration>
            <sec>2</sec>
          </lease_duration>
          <announcement_period>
            <sec>1</sec>
          </announcement_period>
        </liveliness>
      </qos>
    </data_writer>
    <data_reader profile_name="rdesign_status_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>TRANSIENT_LOCAL</kind>
        </durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration>
            <sec>2</sec>
          </lease_duration>
        </liveliness>
      </qos>
    </data_reader>
  </profiles>
</dds>
