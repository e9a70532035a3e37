<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile the mission runner gives every node (FASTRTPS_DEFAULT_PROFILES_FILE, unless
  the environment names another): reliable delivery stays, its bookkeeping leaves the lockstep.

  By default a reliable writer piggybacks a HEARTBEAT on its data, every reader answers it with
  an ACKNACK after a timer, and each of these wakes a Fast DDS thread of writer and reader; at
  one fleet state and twelve heading commands per step that was half of a mission's context
  switches (202 per step, 99 with this profile) and cost a fifth of its steps per second
  (235 against 285, interleaved runs on 2 cores).
  Here readers acknowledge on a periodic HEARTBEAT every 100 ms instead, and a writer ignores
  NACKs for 20 ms after sending (one timer per burst, not per message). A lost sample (none is
  expected over shared memory) is still repaired, within about 0.15 s: far inside the
  simulator's step deadline.

  A participant is dropped 5 s after its last announcement (one a second) instead of Fast DDS's
  20 s (one every 3 s). While a killed planner's participant was still held for alive, its
  restarted process at times matched the others' writers but never received their data for the
  rest of the mission (100 s): the goal PDF (0 snapshots, 1 publisher matched) or any fleet
  state. Restarts, 4 per run, paced at 100x: without the lease lines 6 of 17 stuck (Fast DDS's
  defaults throughout: 1 of 13), the others rejoined 1.1-6.7 s after the deadline they missed;
  with them 20 of 20 rejoined, in 1.1-2.1 s (with a 3 s lease, 20 of 20 too). Announcements
  every second with the 20 s lease did not help (2 of 7 stuck).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="pdf_planner_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>5</sec></leaseDuration>
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="pdf_planner_lockstep_writer" is_default_profile="true">
    <qos>
      <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
    </qos>
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      <nackSupressionDuration><sec>0</sec><nanosec>20000000</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
