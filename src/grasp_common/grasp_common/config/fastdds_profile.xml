<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS participant profile of the grasping graph's processes (grasp_common.dds_profile),
  for a discovery range other than LOCALHOST (fastdds_localhost.xml is the LOCALHOST one).

  1. Announcements. Fast DDS' defaults (5 initial announcements 100 ms apart, then one every
     3 s) let a node that starts while another one is starting miss it for up to 3 s: the
     first exchange of participant announcements is sometimes lost, and only the next
     periodic announcement repairs it (measured with the graph runner: 2-8 of 12 runs, the
     talker found 3.1-3.6 s after it started). Here a participant announces itself 10 times
     200 ms apart at start and then every second, so such a miss lasts at most about 1 s.
  2. UDP only, no shared-memory transport. A writer to Fast DDS' shared-memory port of a
     process that was SIGKILLed or SIGSTOPped while it held the port's interprocess mutex
     waits for that mutex 1 s per message (a timed lock) in the publishing thread: the
     composed graph stopped for 1-3 s (3 of 12 runs of the SIGKILL test beside a busy loop;
     0 of 12 with UDP). Over UDP a dead reader's datagrams are dropped by the kernel. On the
     2-core machine UDP cost the same CPU as shared memory (split graph 84 % against 86-88 %,
     one process per node 143 % against 149-154 %).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>grasp_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="grasp_default_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>grasp_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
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
