<?xml version="1.0" encoding="UTF-8"?>
<!--
  kudaku's secure Cyclone DDS configuration: config/cyclonedds.xml (loopback only) with DDS
  Security (docs/safety.md, "Locking a deployment down"). Every process of the deployment uses it,
  each with its own identity, chosen by two environment variables:

    KUDAKU_SECURITY_DIR   what scripts/security/make-identities.sh wrote (default build/security)
    KUDAKU_IDENTITY       server, device, operator or viewer

  e.g.  KUDAKU_SECURITY_DIR=$PWD/build/security KUDAKU_IDENTITY=device \
          build/client_examples/tool/kudaku-tool --dds-config config/cyclonedds-secure.xml ...

  Debian's Cyclone 0.10.2 ships the three built-in plugins outside the library search path, in
  /usr/lib/<multiarch>/libddsc0debian/; KUDAKU_DDS_SECURITY_LIBS names that directory when it is
  elsewhere (scripts/demo.sh sets it from dpkg).

  The governance (signed) lets only authenticated participants of this CA join, signs
  discovery, and applies each identity's permissions (signed) to every kudaku topic; ToolCommand,
  ToolFeedback and the control topics are signed on the wire.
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
    <Security>
      <Authentication>
        <Library initFunction="init_authentication" finalizeFunction="finalize_authentication"
                 path="${KUDAKU_DDS_SECURITY_LIBS:-/usr/lib/x86_64-linux-gnu/libddsc0debian}/libdds_security_auth.so"/>
        <IdentityCA>file:${KUDAKU_SECURITY_DIR}/identity_ca.pem</IdentityCA>
        <IdentityCertificate>file:${KUDAKU_SECURITY_DIR}/${KUDAKU_IDENTITY}.pem</IdentityCertificate>
        <PrivateKey>file:${KUDAKU_SECURITY_DIR}/${KUDAKU_IDENTITY}_key.pem</PrivateKey>
      </Authentication>
      <Cryptographic>
        <Library initFunction="init_crypto" finalizeFunction="finalize_crypto"
                 path="${KUDAKU_DDS_SECURITY_LIBS:-/usr/lib/x86_64-linux-gnu/libddsc0debian}/libdds_security_crypto.so"/>
      </Cryptographic>
      <AccessControl>
        <Library initFunction="init_access_control" finalizeFunction="finalize_access_control"
                 path="${KUDAKU_DDS_SECURITY_LIBS:-/usr/lib/x86_64-linux-gnu/libddsc0debian}/libdds_security_ac.so"/>
        <PermissionsCA>file:${KUDAKU_SECURITY_DIR}/permissions_ca.pem</PermissionsCA>
        <Governance>file:${KUDAKU_SECURITY_DIR}/governance.p7s</Governance>
        <Permissions>file:${KUDAKU_SECURITY_DIR}/permissions_${KUDAKU_IDENTITY}.p7s</Permissions>
      </AccessControl>
    </Security>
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
