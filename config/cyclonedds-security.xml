<?xml version="1.0" encoding="UTF-8"?>
<!--
  DDS Security alone, to add to another configuration (Cyclone merges a comma-separated list of
  configurations in order), e.g. on a lab network (docs/deploy.md, "Several hosts"):

    CYCLONEDDS_URI=file:///etc/kudaku/cyclonedds-lan.xml,file:///etc/kudaku/cyclonedds-security.xml

  The same Security section as cyclonedds-secure.xml (which is the loopback configuration with
  it): identities and permissions from scripts/security/make-identities.sh in
  KUDAKU_SECURITY_DIR, each process's role in KUDAKU_IDENTITY (docs/safety.md, "Locking a
  deployment down"). Keep the two in step.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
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
  </Domain>
</CycloneDDS>
