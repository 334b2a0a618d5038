<?xml version="1.0" encoding="UTF-8"?>
<!-- cpt's default Fast DDS participant profile (cpt_ros.discovery sets FASTRTPS_DEFAULT_PROFILES_FILE to
     this file for every process it starts, unless the user names a profiles file of their own).

     User data on UDPv4 only, not shared memory: a cpt node process ends with os._exit without
     destroying its participant (cpt_ros.node.keep_participant says why), so its Fast DDS threads stop
     wherever they are. Shared-memory ports are state shared between processes, with non-robust
     mutexes and "processing" flags that a process ended mid-message leaves set; Fast DDS 2.14 then
     loops in SharedMemManager::Port::recover_blocked_processing holding the participant's send mutex,
     and a peer's next send, an endpoint destroy included, never returns (Fast-DDS issues 6484/6485,
     rmw_fastrtps 908). Over UDP a process that ends abruptly leaves nothing behind. Discovery is UDP
     already (rmw_fastrtps, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST); a locator without an address is
     every interface's, as Fast DDS's default, so nothing is reachable that was not before. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="cpt_default_participant" is_default_profile="true">
    <rtps>
      <defaultUnicastLocatorList>
        <locator>
          <udpv4/>
        </locator>
      </defaultUnicastLocatorList>
    </rtps>
  </participant>
</profiles>
