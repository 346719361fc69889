<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for the contact_state_estimator node (rmw_fastrtps_cpp, Fast DDS 2.14 on Jazzy).

  Use it by pointing Fast DDS at it before the node starts:
    export FASTRTPS_DEFAULT_PROFILES_FILE=<this file>

  What it changes: every data writer of the process (the node's outputs among them) waits
  10 ms, instead of 0, before it treats a sample it sent as one a reader may ask for again
  (nackSupressionDuration).  With 0, each sample sent to a reliable reader wakes Fast DDS's event
  thread once more, to make that bookkeeping change: at 1 kHz with both outputs subscribed that
  is about 4 wake-ups, and 30-40 us of CPU, per input (measured: docs/performance.md).  With
  10 ms the event thread wakes at most every 10 ms per reader.

  And the process's participant announces itself every 0.5 s instead of every 3 s
  (leaseAnnouncement).  With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a process that starts
  after the node (contact_state_ctl, a recorder, a controller) only finds the node at the node's
  next announcement: measured here, between 0 and 2.8 s with Fast DDS's 3 s, and at most 0.7 s
  with this 0.5 s (docs/node.md).  The cost is one small discovery message every 0.5 s per peer.

  What it does not change: reliability, history, durability and depth (the node's QoS still
  sets them).  A lost sample is still repaired: a reader asks for it again in answer to a
  heartbeat, and the writers' heartbeat period (Fast DDS's default, 3 s) is far longer than 10 ms.
  ROS parameters cannot set this: Fast DDS reads the file when the process creates its first
  participant.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="contact_state_estimator participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="contact_state_estimator writers" is_default_profile="true">
      <times>
        <nackSupressionDuration>
          <sec>0</sec>
          <nanosec>10000000</nanosec>
        </nackSupressionDuration>
      </times>
    </data_writer>
  </profiles>
</dds>
