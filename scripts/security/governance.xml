<?xml version="1.0" encoding="utf-8"?>
<!--
  kudaku's DDS Security governance (docs/safety.md, "Locking a deployment down"). Signed by the
  permissions CA into governance.p7s by scripts/security/make-identities.sh.

  - Only authenticated participants join (join access control on, unauthenticated refused), so a
    participant without an identity of this deployment's CA is never matched.
  - Discovery and liveliness are signed: nobody can forge or alter another's endpoints.
  - Read and write access control on every kudaku topic: each identity's permissions say what it
    may publish and subscribe (only the device writes ToolCommand, only the operator
    SimControlRequest, viewers and recorders only read).
  - The device's commands and the control requests and replies are signed (SIGN: authenticated
    and integrity-checked, not encrypted). Their cost falls on the device and on the server's
    receive and control threads, never on the tick. ENCRYPT instead of SIGN would also hide them
    from an eavesdropper on the network.
  - ToolFeedback is under access control (only the server identity may write it, only
    authenticated participants match) but not signed by default: signing it costs the tick about
    12 heap calls a tick inside Cyclone's crypto plugin (measured, docs/safety.md). With
    make-identities.sh --sign-feedback it is signed too, which also protects it against forged
    RTPS packets sent from outside DDS.
-->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="https://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>0</min><max>230</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>SIGN</discovery_protection_kind>
      <liveliness_protection_kind>SIGN</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>kudaku/ToolCommand</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>SIGN</data_protection_kind>
        </topic_rule>
        <topic_rule>
          <topic_expression>kudaku/ToolFeedback</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
        <topic_rule>
          <topic_expression>kudaku/SimControl*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>SIGN</data_protection_kind>
        </topic_rule>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
