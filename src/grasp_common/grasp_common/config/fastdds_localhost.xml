<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS participant profile of the grasping graph's processes when
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (grasp_common.dds_profile).

  rmw_fastrtps implements LOCALHOST by adding its own shared-memory and UDP transports to
  whatever a profile says, so a profile cannot remove the shared-memory transport there.
  grasp_common.dds_profile therefore runs the process with ROS_AUTOMATIC_DISCOVERY_RANGE=
  SYSTEM_DEFAULT and this profile, which does what LOCALHOST does with UDP alone: data and
  discovery on 127.0.0.1 only, no multicast, announcements sent to the first 32
  participants' ports of 127.0.0.1 (rmw_fastrtps' LOCALHOST value), so it talks to every
  LOCALHOST participant of the domain on this machine and to nothing else.
  Why UDP only and why these announcements: see fastdds_profile.xml (the same settings).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>grasp_udp_localhost</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="grasp_localhost_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>grasp_udp_localhost</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </initialPeersList>
        <discovery_config>
          <leaseAnnouncement>
            <sec>1</sec>
          </leaseAnnouncement>
          <initialAnnouncements>
            <count>10</count>
            <period>
              <nanosec>200000000</nanosec>
            </period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
