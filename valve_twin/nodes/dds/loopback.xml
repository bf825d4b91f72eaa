<?xml version="1.0" encoding="UTF-8"?>
<!-- valve_twin's default Fast DDS profile (3.x syntax): every socket on 127.0.0.1.
     One UDPv4 transport restricted to the loopback interface, no built-in transports,
     unicast discovery to the local participants' ports only (no multicast socket, which
     Linux binds to 0.0.0.0). Shared memory carries the data between the graph's processes
     (no socket). Loaded through FASTDDS_DEFAULT_PROFILES_FILE (valve_twin.nodes._dds). -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>valve_twin_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <non_blocking_send>true</non_blocking_send>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>valve_twin_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="valve_twin_loopback" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>valve_twin_shm</transport_id>
          <transport_id>valve_twin_udp_loopback</transport_id>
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
