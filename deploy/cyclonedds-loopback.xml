<?xml version="1.0" encoding="UTF-8"?>
<!-- The project's default Cyclone DDS configuration (docs/design.md, "DDS configuration"): loopback
     only, multicast off, unicast discovery to 127.0.0.1, participant indices
     up to 60 (the default 9 is too few for five processes plus tools).
     components/runtime/participant.cc embeds the same settings (a test checks
     they agree); use this file for ddsperf, tshark and your own tools:
       CYCLONEDDS_URI=file://$PWD/deploy/cyclonedds-loopback.xml ddsperf -D 5 -i 0 ping -->
<CycloneDDS>
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
