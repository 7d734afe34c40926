<?xml version="1.0" encoding="UTF-8"?>
<!--
  kudaku's Cyclone DDS configuration: loopback only (docs/protocol.md, "Domain and configuration").

  Use it with  CYCLONEDDS_URI=file://$PWD/config/cyclonedds.xml  for every process (server and
  clients) on one host; the domain id is chosen by each program (the same id for all of them), not
  here: Domain id="any" makes this file apply to whichever id a program asks for.

  - Only the loopback interface, and no multicast (lo does not carry it): discovery is unicast to
    the peer 127.0.0.1, where Cyclone probes the port of every participant index up to
    MaxAutoParticipantIndex.
  - ParticipantIndex auto: every process takes the first free index; 100 leaves room for the server,
    clients and parallel test processes on one machine (the ports of a domain id span
    7400 + 250 * id + 10 .. + 211, so ids 0..231 never overlap).
  - MaxMessageSize 65500B: lo has a 64 KiB MTU, so a large BodyState goes out in a few datagrams
    instead of fifty 1.3 KiB fragments.
  - SocketReceiveBufferSize up to 8 MiB (Cyclone's default asks for 1 MiB): a recorder taking
    every topic at 1 kHz receives about 3.5 MB/s, and when the machine starves it for a moment the
    kernel drops what no longer fits in its socket buffer; best-effort samples (SimStatus,
    BodyState, ToolFeedback) are then lost without any DDS status saying so (kudaku-record counts
    them as tick gaps). The kernel caps the request at net.core.rmem_max (Debian's default is
    208 KiB: raise it on a recording host, docs/deploy.md); whatever it grants is accepted.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
    </Discovery>
    <Internal>
      <SocketReceiveBufferSize max="8MiB"/>
    </Internal>
    <Tracing>
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>
