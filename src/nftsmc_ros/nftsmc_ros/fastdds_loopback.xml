<?xml version="1.0" encoding="UTF-8"?>
<!-- The loop's Fast DDS participants: UDPv4 on the loopback interface only, no shared memory.
     Discovery and data stay on this host (as ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST keeps them),
     but without that range's shared-memory transport, whose port health check sleeps a third of
     a second under Fast DDS's locks each time a new participant's port is opened: the whole
     loop stopped for it (docs/reliability.md, "Transport").  nftsmc_ros.discovery loads it. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>nftsmc_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="nftsmc_loopback" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>nftsmc_loopback_udp</transport_id>
        </userTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
