<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS for the convoi DDS tests: loopback only, no multicast, unicast
     discovery of the participants on this host (participant indices 0..50 on
     127.0.0.1). Point CYCLONEDDS_URI at file://<abs path>/cyclone-lo.xml. -->
<CycloneDDS xmlns="https://cdds.io/config" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:schemaLocation="https://cdds.io/config https://raw.githubusercontent.com/eclipse-cyclonedds/cyclonedds/master/etc/cyclonedds.xsd">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>
    </Discovery>
    <Internal>
      <!-- A 1280x720 rgb8 image is a 2.7 MB burst of fragments: with the default
           2 MB socket buffer a best-effort reader loses most of them. 8 MB is
           tried (and granted to root); without privilege the kernel caps it. -->
      <SocketReceiveBufferSize max="8MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
