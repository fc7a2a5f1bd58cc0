<?xml version="1.0" encoding="UTF-8"?>
<!-- One host, nothing on the network: rdesignd and its clients talk over shared memory and UDP on
     the loopback interface only (the whitelist keeps every DDS socket off the real interfaces,
     which is also the safe answer to the unpatched Fast DDS 2.9.1 advisories, docs/security.md).
     Discovery is simple discovery with the loopback as initial peer (no multicast). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>rdesign_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>rdesign_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="rdesign_single_host">
      <rtps>
        <userTransports>
          <transport_id>rdesign_shm</transport_id>
          <transport_id>rdesign_loopback_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>3</sec></leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
