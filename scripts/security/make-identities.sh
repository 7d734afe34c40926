#!/usr/bin/env bash
# Makes the identities of a secure kudaku deployment with openssl (docs/safety.md, "Locking a
# deployment down"): an identity CA and a permissions CA; an identity (EC P-256 key and
# certificate) for each role: server, device, operator, viewer (viewers and recorders); each
# role's permissions, and the governance (scripts/security/governance.xml), signed by the
# permissions CA (S/MIME). config/cyclonedds-secure.xml uses them:
#
#   bash scripts/security/make-identities.sh [--sign-feedback] [DIR]   # default DIR: build/security
#   (installed as <prefix>/share/kudaku/security/make-identities.sh, DIR must be given)
#   KUDAKU_SECURITY_DIR=DIR KUDAKU_IDENTITY=device build/client_examples/tool/kudaku-tool \
#       --dds-config config/cyclonedds-secure.xml ...
#
# What each role may do (its permissions_ROLE.xml):
#   server    publishes what the server writes, subscribes to ToolCommand and SimControlRequest
#   device    publishes ToolCommand; subscribes to the server's outputs
#   operator  publishes SimControlRequest; subscribes to the server's outputs
#   viewer    publishes nothing; subscribes to every kudaku topic (viewers, recorders)
# --sign-feedback signs ToolFeedback too (the governance's default leaves it under access control
# only: signing costs the tick heap calls in Cyclone's crypto plugin, docs/safety.md).
# The private keys are written mode 600; keep DIR out of version control (build/ is).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
sign_feedback=0
if [ "${1:-}" = "--sign-feedback" ]; then
  sign_feedback=1
  shift
fi
if [ $# -ge 1 ]; then
  out=$1
elif [ -f "$root/CMakeLists.txt" ]; then
  out=$root/build/security  # in a source tree
else
  # Installed (<prefix>/share/kudaku/security): there is no build/ to write into.
  echo "usage: make-identities.sh [--sign-feedback] DIR   (e.g. /etc/kudaku/security)" >&2
  exit 1
fi
days="${KUDAKU_SECURITY_DAYS:-3650}"
command -v openssl >/dev/null || { echo "make-identities.sh: openssl is missing (apt-get install openssl)" >&2; exit 1; }
mkdir -p "$out"
cd "$out"
umask 077

new_key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }
new_ca() {  # name subject
  new_key "$1_key.pem"
  openssl req -x509 -new -key "$1_key.pem" -out "$1.pem" -days "$days" -subj "$2" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature"
}
new_ca identity_ca "/O=kudaku/CN=kudaku-identity-ca"
new_ca permissions_ca "/O=kudaku/CN=kudaku-permissions-ca"

sign() { openssl smime -sign -in "$1" -text -out "$2" -signer permissions_ca.pem -inkey permissions_ca_key.pem; }

server_out="kudaku/ToolFeedback kudaku/BodyTopology kudaku/BodyState kudaku/SimStatus kudaku/SimProfile kudaku/SimControlReply kudaku/SceneInfo kudaku/ToolInput kudaku/LoopStats kudaku/WorldSnapshot kudaku/BodySurface"
topics_xml() { for t in $1; do printf '            <topic>%s</topic>\n' "$t"; done; }
rule() {  # publish|subscribe "topics"
  [ -n "$2" ] || return 0
  printf '        <%s>\n          <topics>\n%s\n          </topics>\n          <partitions><partition></partition><partition>*</partition></partitions>\n        </%s>\n' \
    "$1" "$(topics_xml "$2")" "$1"
}
not_before="$(date -u -d '1 day ago' +%Y-%m-%dT%H:%M:%S)"
not_after="$(date -u -d "$days days" +%Y-%m-%dT%H:%M:%S)"

for role in server device operator viewer; do
  new_key "${role}_key.pem"
  openssl req -new -key "${role}_key.pem" -out "${role}.csr" -subj "/O=kudaku/CN=kudaku-${role}"
  openssl x509 -req -in "${role}.csr" -CA identity_ca.pem -CAkey identity_ca_key.pem \
    -CAcreateserial -out "${role}.pem" -days "$days" 2>/dev/null
  rm -f "${role}.csr"
  subject="$(openssl x509 -in "${role}.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')"
  case "$role" in
    server)   pub="$server_out"; sub="kudaku/ToolCommand kudaku/SimControlRequest" ;;
    device)   pub="kudaku/ToolCommand"; sub="$server_out" ;;
    operator) pub="kudaku/SimControlRequest"; sub="$server_out" ;;
    viewer)   pub=""; sub="kudaku/*" ;;
  esac
  {
    cat <<XML
<?xml version="1.0" encoding="utf-8"?>
<!-- kudaku's permissions of the role "$role" (scripts/security/make-identities.sh). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="https://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="kudaku_${role}">
      <subject_name>${subject}</subject_name>
      <validity><not_before>${not_before}</not_before><not_after>${not_after}</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
XML
    rule publish "$pub"
    rule subscribe "$sub"
    cat <<XML
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  } > "permissions_${role}.xml"
  sign "permissions_${role}.xml" "permissions_${role}.p7s"
done
cp "$here/governance.xml" governance.xml
if [ "$sign_feedback" -eq 1 ]; then  # the ToolFeedback rule's protection: NONE -> SIGN
  awk '/kudaku\/ToolFeedback/ { fb = 1 } fb && /protection_kind>NONE/ { sub(/NONE/, "SIGN") }
       /<\/topic_rule>/ { fb = 0 } { print }' "$here/governance.xml" > governance.xml
fi
sign governance.xml governance.p7s
chmod 600 ./*_key.pem
chmod 644 ./*.pem ./*.p7s ./*.xml
echo "make-identities.sh: identities of server, device, operator, viewer in $out"
