<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant profile that keeps all DDS traffic on the loopback interface.

  - one UDPv4 user transport whose interface whitelist is 127.0.0.1;
  - the builtin transports (UDPv4 on every interface, shared memory) are disabled;
  - discovery (metatraffic) is unicast on 127.0.0.1, with 127.0.0.1 as the only initial peer,
    so no multicast discovery is sent.

  Loaded through FASTRTPS_DEFAULT_PROFILES_FILE (see grasp_state_monitor.ros.loopback).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udpv4_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="grasp_state_monitor_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>udpv4_loopback</transport_id>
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
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
