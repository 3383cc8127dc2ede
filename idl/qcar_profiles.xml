<?xml version="1.0" encoding="UTF-8"?>
<!--
  qcar QoS profiles (Fast DDS 2.9 XML). Every qcar process loads this file
  (found by: -profiles FILE, then $QCAR_PROFILES, then ../share/qcar/ next to
  the executable) and creates each entity from a profile named here; no QoS
  is set in C++ except the two values that are per process and so cannot
  live in a shared file: the command writer's ownership strength (-strength;
  informative since the command topic is SHARED: the plant arbitrates by the
  strength each answer carries, see docs/dds.md)
  and, when -rate is not the default 1 kHz, the deadline period (scaled to
  the control period). See docs/dds.md for the why of each value.

  Participant profiles (select with -transport):
    qcar.participant.shm          shared memory only (default, same host)
    qcar.participant.udp          UDPv4 only (processes on different hosts)
    qcar.participant.datasharing  shared memory transport + data-sharing endpoints
  Endpoint profiles: <set>.<topic>.<w|r>[.ds]
    set    lockstep | realtime | realtime_reliable | bench_best_effort | bench_reliable
    topic  road | measurement | command | state   (status: qcar.status.w/r, progress: qcar.progress.w/r, any set)
    qcar-live   qcar.live.r (one best-effort reader profile for every topic, any set; docs/live.md)
    .ds    the same QoS with data-sharing delivery (transport "datasharing")
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <!-- No intra-process delivery: two participants of one process (qcar-controller's measurement and
       command participants, see docs/dds.md) talk through the transport like two processes. With
       intra-process delivery on, Fast DDS 2.9 delivers one participant's liveliness (WLP) messages
       inside the other's locks, and the two can deadlock (a controller in
       lockstep). No qcar process talks to itself, so nothing is slower for it. -->
  <library_settings>
    <intraprocess_delivery>OFF</intraprocess_delivery>
  </library_settings>
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>qcar_shm</transport_id>
        <type>SHM</type>
        <segment_size>2097152</segment_size>
        <!-- 8192 messages queued per listening port (default 512 = ~50 ms at 10 kHz): a recorder whose
             receive thread the scheduler holds off for ~100 ms on a loaded machine loses nothing. -->
        <port_queue_capacity>8192</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>qcar_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="qcar.participant.shm" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>qcar_shm</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>0</sec><nanosec>250000000</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>50000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <participant profile_name="qcar.participant.udp">
      <rtps>
        <userTransports><transport_id>qcar_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>0</sec><nanosec>250000000</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>50000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <participant profile_name="qcar.participant.datasharing">
      <rtps>
        <userTransports><transport_id>qcar_shm</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>0</sec><nanosec>250000000</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>50000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- Lockstep: reliable. Writers KEEP_ALL (at most 1024 samples of their one instance: a process writes
         only its own rig's key) and TRANSIENT_LOCAL, so that
         - a reader that matches after the first samples (discovery order: the plant may match its
           controller before the recorder, and run ~100 periods meanwhile on a loaded machine) still gets
           them from the writer's history;
         - a slow reader (the recorder) back-pressures the loop instead of losing samples: write() waits up
           to max_blocking_time (2 s) for the oldest sample to be acknowledged; a dead reader stops counting
           when its participant's 250 ms lease expires, long before;
         - a reader that refused samples (its history full) is asked for them again within the 20 ms
           heartbeat period once it has room.
         What a writer still holds unacknowledged when its process ends is lost (Fast DDS does not wait on
         delete): a reader must not lag more than it can catch up while the plant's last status goes out.
         Readers KEEP_ALL (at most 256 samples per rig): a consumer slower than its writer (a controller fed by
         qcar-replay) refuses what it has no room for and gets it again, in order, instead of having it
         overwritten; VOLATILE (a controller joining late answers only new measurements) except the plant's
         road reader, which takes the road window published before it matched.
         Cheap per sample: on a virtual machine every thread wake-up can be a hypervisor round trip, and
         Fast DDS 2.9 wakes its event thread for timer restarts it could skip. So
         - readers request an infinite liveliness lease (DURATION_INFINITY): a finite one makes every received
           sample assert its writer's liveliness and restart the lease timer. A dead writer still goes when
           its participant's 250 ms lease expires (lockstep has no failover of its own: the plant re-sends);
         - writers have a 10 ms nackSupressionDuration: with the default 0 each sample restarted the
           suppression timer of each reliable reader. A NACK within 10 ms of a sample's sending is ignored,
           so a sample lost on UDP is repaired one heartbeat (20 ms) later;
         - writers disable_heartbeat_piggyback: a KEEP_ALL TRANSIENT_LOCAL history stays full (acknowledged
           samples stay for late joiners), and a full history sent a heartbeat with every sample, which each
           reader answered. The 20 ms periodic heartbeat alone carries the acknowledgements: a 1024-sample
           history is 100 ms of a 10 kHz loop.
         Measured side by side (default `qcar run`, medians of 4-5): 4 600-4 700 -> 6 100 (leases) -> 6 500
         (all three) steps/s. -->
    <data_writer profile_name="lockstep.road.w">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>1</max_instances><max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>2</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>200000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
    </data_writer>
    <data_reader profile_name="lockstep.road.r">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>4</max_instances><max_samples_per_instance>256</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="lockstep.road.w.ds">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>1</max_instances><max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>2</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>200000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="lockstep.road.r.ds">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>4</max_instances><max_samples_per_instance>256</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="lockstep.measurement.w">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>1</max_instances><max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>2</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
    </data_writer>
    <data_reader profile_name="lockstep.measurement.r">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>4</max_instances><max_samples_per_instance>256</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="lockstep.measurement.w.ds">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>1</max_instances><max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>2</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="lockstep.measurement.r.ds">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>4</max_instances><max_samples_per_instance>256</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="lockstep.command.w">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>1</max_instances><max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>2</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>OFF</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
    </data_writer>
    <data_reader profile_name="lockstep.command.r">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>4</max_instances><max_samples_per_instance>256</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="lockstep.command.w.ds">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>1</max_instances><max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>2</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="lockstep.command.r.ds">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>4</max_instances><max_samples_per_instance>256</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="lockstep.state.w">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>1</max_instances><max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>2</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
    </data_writer>
    <data_reader profile_name="lockstep.state.r">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>4</max_instances><max_samples_per_instance>256</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="lockstep.state.w.ds">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>1</max_instances><max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>2</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="lockstep.state.r.ds">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos><max_samples>1024</max_samples><max_instances>4</max_instances><max_samples_per_instance>256</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- The real-time road topic is TRANSIENT_LOCAL (writer and reader) like lockstep's: qcar-road writes
         its first window (61 samples) as soon as any reader matches (the recorder, started first, usually),
         and a VOLATILE writer gave nothing to the plant's road reader when it matched a moment later: the
         plant waited for road sample 0 until it timed out. The
         writer's keep-last 64 history holds the whole window (60 ahead of the plant's progress), so a plant
         that matches late gets every sample it needs, in order.
         Real time: best effort, keep-last 1 (only the newest value matters), deadline = control period on the measurement, commands live 2 periods. No deadline on the command: in Fast DDS 2.9 a missed deadline releases the instance's ownership, so one late command would hand the rig to a weaker controller; the plant counts late commands itself. -->
    <data_writer profile_name="realtime.road.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><max_instances>4</max_instances><max_samples_per_instance>64</max_samples_per_instance><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>200000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="realtime.road.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><max_instances>4</max_instances><max_samples_per_instance>64</max_samples_per_instance><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime.road.w.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><max_instances>4</max_instances><max_samples_per_instance>64</max_samples_per_instance><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>200000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="realtime.road.r.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><max_instances>4</max_instances><max_samples_per_instance>64</max_samples_per_instance><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime.measurement.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>1000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="realtime.measurement.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>1000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime.measurement.w.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>1000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="realtime.measurement.r.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>1000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime.command.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <lifespan><duration><sec>0</sec><nanosec>2000000</nanosec></duration></lifespan>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <!-- The plant's command reader keeps 4 samples, not 1: the command topic is SHARED, so every
         controller's answer arrives and the plant's arbiter (qcar::loop) applies the strongest answer to
         the current period; with two or three controllers a keep-last-1 reader would evict an answer
         before it is taken. The plant takes every sample each period. -->
    <data_reader profile_name="realtime.command.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
        <resourceLimitsQos><max_samples>16</max_samples><max_instances>4</max_instances><max_samples_per_instance>4</max_samples_per_instance><allocated_samples>16</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime.command.w.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <lifespan><duration><sec>0</sec><nanosec>2000000</nanosec></duration></lifespan>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="realtime.command.r.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
        <resourceLimitsQos><max_samples>16</max_samples><max_instances>4</max_instances><max_samples_per_instance>4</max_samples_per_instance><allocated_samples>16</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime.state.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="realtime.state.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime.state.w.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="realtime.state.r.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- Real time with reliable measurement/command (qcar latency -reliability reliable). -->
    <data_writer profile_name="realtime_reliable.road.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><max_instances>4</max_instances><max_samples_per_instance>64</max_samples_per_instance><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>200000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="realtime_reliable.road.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><max_instances>4</max_instances><max_samples_per_instance>64</max_samples_per_instance><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime_reliable.road.w.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><max_instances>4</max_instances><max_samples_per_instance>64</max_samples_per_instance><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>200000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="realtime_reliable.road.r.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos><max_samples>256</max_samples><max_instances>4</max_instances><max_samples_per_instance>64</max_samples_per_instance><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime_reliable.measurement.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>1000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
    </data_writer>
    <data_reader profile_name="realtime_reliable.measurement.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>1000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime_reliable.measurement.w.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>1000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="realtime_reliable.measurement.r.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>1000000</nanosec></period></deadline>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime_reliable.command.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <lifespan><duration><sec>0</sec><nanosec>2000000</nanosec></duration></lifespan>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>OFF</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
    </data_writer>
    <data_reader profile_name="realtime_reliable.command.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
        <resourceLimitsQos><max_samples>16</max_samples><max_instances>4</max_instances><max_samples_per_instance>4</max_samples_per_instance><allocated_samples>16</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime_reliable.command.w.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <lifespan><duration><sec>0</sec><nanosec>2000000</nanosec></duration></lifespan>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="realtime_reliable.command.r.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
        <resourceLimitsQos><max_samples>16</max_samples><max_instances>4</max_instances><max_samples_per_instance>4</max_samples_per_instance><allocated_samples>16</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime_reliable.state.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="realtime_reliable.state.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="realtime_reliable.state.w.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="realtime_reliable.state.r.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- Bare ping-pong of qcar latency: the same QoS as the measurement/command topics, no deadline. -->
    <data_writer profile_name="bench_best_effort.ping.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>1</max_samples><max_instances>1</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>1</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="bench_best_effort.ping.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>1</max_samples><max_instances>1</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>1</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="bench_best_effort.ping.w.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>1</max_samples><max_instances>1</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>1</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="bench_best_effort.ping.r.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>1</max_samples><max_instances>1</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>1</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="bench_reliable.ping.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>1</max_samples><max_instances>1</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>1</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
    </data_writer>
    <data_reader profile_name="bench_reliable.ping.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>1</max_samples><max_instances>1</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>1</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="bench_reliable.ping.w.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>1</max_samples><max_instances>1</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>1</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="bench_reliable.ping.r.ds">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>1</max_samples><max_instances>1</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>1</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- Status/heartbeat: reliable, keep-last 1 per process, transient-local so a late joiner sees every process's state. -->
    <!-- The plant's progress, which qcar-road follows (flow control): reliable, keep-last 1 per rig (only
         the newest counts), TRANSIENT_LOCAL (a road that matches late learns at once where the plant is),
         no liveliness tracking. Written every few periods in both modes, so it never waits. -->
    <data_writer profile_name="qcar.progress.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod><nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration></times>
    </data_writer>
    <data_reader profile_name="qcar.progress.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>4</max_samples><max_instances>4</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>4</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <data_writer profile_name="qcar.status.w">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>32</max_samples><max_instances>32</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>32</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration><announcement_period><sec>0</sec><nanosec>200000000</nanosec></announcement_period></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="qcar.status.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>32</max_samples><max_instances>32</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>32</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration></liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <!-- qcar-live (docs/live.md): one reader profile for every topic it shows. BEST_EFFORT: a reliable
         writer (every lockstep writer) neither waits for its acknowledgements nor keeps history for it, so
         qcar-live is never part of lockstep's acknowledgement set and cannot hold a writer back, however
         slow it or its clients are. VOLATILE (a best-effort reader gets no history anyway), SHARED ownership
         (as every writer), no deadline, an infinite liveliness lease (no timer restart per sample).
         KEEP_LAST 1024 per instance: 1 s of a 1 kHz topic rides out the 5 ms poll being held off; what is
         overwritten shows as a gap in the writer's sequence numbers ("lost before qcar-live"). -->
    <data_reader profile_name="qcar.live.r">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1024</depth></historyQos>
        <resourceLimitsQos><max_samples>32768</max_samples><max_instances>32</max_instances><max_samples_per_instance>1024</max_samples_per_instance><allocated_samples>256</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>DURATION_INFINITY</sec><nanosec>DURATION_INFINITY</nanosec></lease_duration></liveliness>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
  </profiles>
</dds>
