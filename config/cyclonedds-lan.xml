<?xml version="1.0" encoding="UTF-8"?>
<!--
  kudaku's Cyclone DDS configuration for a lab network: the server on one host, devices,
  viewers and recorders on others (docs/deploy.md, "Several hosts").

  - One interface, named by KUDAKU_DDS_INTERFACE (e.g. enp3s0; default eth0): the one on the
    lab network. Naming it keeps DDS off the other interfaces (a second NIC, docker0, Wi-Fi).
  - Discovery by multicast (SPDP only); the data itself goes unicast to each reader, so a
    BodyState for one viewer is not flooded to every host. On a network that drops multicast
    (many Wi-Fi access points, some managed switches), add the hosts as unicast peers with a
    second configuration, e.g. CYCLONEDDS_URI="file:///etc/kudaku/cyclonedds-lan.xml,<Discovery><Peers><Peer address="192.168.10.20"/><Peer address="192.168.10.21"/></Peers></Discovery>"
    (Cyclone merges a comma-separated list in order), or list them here and set
    AllowMulticast to false.
  - ParticipantIndex auto, up to 100 processes per host and domain (unicast peers are probed on
    the ports of every index).
  - MaxMessageSize stays at Cyclone's default (14720 B): on a 1500 B MTU a 64 KiB datagram would
    be 45 IP fragments, and losing any one of them loses the whole message.
  - The domain id is each program's choice (Domain id="any"); several servers on one network
    use one domain id each (docs/deploy.md, "Several servers on one network").
  - DDS Security on a LAN: add cyclonedds-security.xml to the list (docs/deploy.md).
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${KUDAKU_DDS_INTERFACE:-eth0}"/>
      </Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
    </Discovery>
    <Internal>
      <!-- up to 8 MiB, capped by net.core.rmem_max (docs/deploy.md, the real-time checklist) -->
      <SocketReceiveBufferSize max="8MiB"/>
    </Internal>
    <Tracing>
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>
