<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of a ROS graph on this machine only (lib/graph.sh sets it for sim.sh, hil.sh,
  record.sh and replay.sh, with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT so that rmw_fastrtps
  applies it as written; the test suite and the benchmarks use it too).

  - UDPv4 on 127.0.0.1 alone: no other interface, no multicast, no shared memory. Jazzy's
    LOCALHOST range adds the shared-memory transport, whose port health check stalls publishing
    loops when a participant joins (docs/live_graph.md, "Start-up stalls").
  - Discovery by unicast to 127.0.0.1: the first 32 participants' ports of the domain are
    announced to (Fast DDS's default is 4, too few for a graph of ten processes).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_localhost</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="raptor_localhost" is_default_profile="true">
    <rtps>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <userTransports>
        <transport_id>udp_localhost</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
