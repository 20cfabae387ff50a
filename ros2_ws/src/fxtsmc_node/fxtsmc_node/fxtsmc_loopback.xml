<?xml version="1.0" encoding="UTF-8" ?>
<!-- fxtsmc's Fast DDS profile: every socket on 127.0.0.1, discovery by unicast to 127.0.0.1
     (no multicast), data over shared memory where both ends are on this host, UDP on the
     loopback otherwise. Applied by fxtsmc_msgs_py.dds_transport; FXTSMC_DDS=system turns it off. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>fxtsmc_shm</transport_id>
        <type>SHM</type>
        <!-- room for ~1 s of the graph's messages while a receiving thread waits for a core
             (defaults: 512 KiB, 512 messages) -->
        <segment_size>4194304</segment_size>
        <port_queue_capacity>4096</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>fxtsmc_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="fxtsmc_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <!-- a participant repeats its announcement every second (default 3 s): one that
               joined between two still finds it soon; and every 0.1 s for its first 3 s
               (default 5 times): the nodes a bring-up starts right after its own participant
               find it at once, not at its next 1 s announcement (issue 16: the start-up's
               1 s steps) -->
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
            <initialAnnouncements><count>30</count><period><nanosec>100000000</nanosec></period></initialAnnouncements>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>fxtsmc_shm</transport_id>
          <transport_id>fxtsmc_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <!-- A sample a reader missed is sent again at the writer's next heartbeat: every 0.1 s
         instead of 3 s, well inside the 1000-message history of the streams -->
    <data_writer profile_name="fxtsmc_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
