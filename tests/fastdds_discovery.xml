<?xml version="1.0" encoding="UTF-8" ?>
<!-- The tests' Fast DDS profile: Fast DDS's defaults but for two periods.
     - Participant announcements every 0.25 s instead of 3 s: a participant whose first
       announcements another one missed (on this machine one process start in several) is
       found within 0.25 s instead of 3 s.
     - Reliable writers' heartbeats every 0.1 s instead of 3 s: a reader acknowledges what it
       has on a heartbeat, so a stopping node, which waits until its reliable readers have
       acknowledged everything, stops within 0.1 s of its last message instead of up to 3 s.
     Nothing else changes: QoS, transports, leases, the discovery range (tests/conftest.py). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="mm_smc_tests" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="mm_smc_tests_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
