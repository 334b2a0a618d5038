<?xml version="1.0" encoding="UTF-8" ?>
<!-- cpt: every Fast DDS socket bound to loopback (shared memory, and UDPv4 on 127.0.0.1 only), for a
     host where even an idle receiver on 0.0.0.0 is unwanted. Opt-in, for every process of the graph:
       FASTRTPS_DEFAULT_PROFILES_FILE=$PWD/config/fastdds_loopback.xml ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET cpt launch ...
     (the whitelist, not the range, keeps it on this host; with the LOCALHOST range rmw_fastrtps adds
     sockets of its own on 0.0.0.0 and the external address). tests/test_hardening_discovery.py measures it. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>cpt_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>cpt_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="cpt_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>cpt_shm</transport_id>
        <transport_id>cpt_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
