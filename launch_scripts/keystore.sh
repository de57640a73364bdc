#!/usr/bin/env bash
# Creates an SROS2-layout keystore for the suite with openssl alone (no ROS install):
#   launch_scripts/keystore.sh DIR [DAYS]
# DIR/public/ca.cert.pem           one CA as identity CA and permissions CA (as `ros2 security
#                                  create_keystore` makes it); its key in DIR/private/
# DIR/enclaves/governance.p7s      the domain's rules, signed by the permissions CA
# DIR/enclaves/<enclave>/          cert.pem, key.pem, identity_ca.cert.pem,
#                                  permissions_ca.cert.pem, governance.p7s, permissions.xml and
#                                  its signed permissions.p7s: the six files DDS Security reads
# Enclaves: /joint_servo, /kinematic_controller, /trajectory_generator, /manipulability_monitor
# (each node's default enclave is its fully qualified name) and /operator (send_goal and a
# user's tools: `--ros-args --enclave /operator`). Permissions are least privilege, DENY by
# default; see docs/security.md for the table. Certificates are valid for DAYS
# (default 3650). Rerunning on an existing DIR refuses rather than replacing keys.
set -euo pipefail
dir="${1:?usage: keystore.sh DIR [DAYS]}"
days="${2:-3650}"
[[ "$days" =~ ^[0-9]+$ ]] || { echo "keystore.sh: DAYS must be a whole number, got '$days'" >&2; exit 2; }
command -v openssl >/dev/null || { echo "keystore.sh: openssl is not installed" >&2; exit 2; }
[ -e "$dir/public/ca.cert.pem" ] && { echo "keystore.sh: '$dir' already holds a keystore" >&2; exit 2; }
mkdir -p "$dir/public" "$dir/private" "$dir/enclaves"
dir="$(cd "$dir" && pwd)"
umask 077
ca_key="$dir/private/ca.key.pem"
ca_cert="$dir/public/ca.cert.pem"

# The CA: an ECDSA P-256 key (what sros2 uses; PKCS#8, which DDS Security reads) and a
# self-signed certificate.
openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$ca_key"
openssl req -x509 -new -key "$ca_key" -sha256 -days "$days" -subj "/CN=manipulator_suite CA" -out "$ca_cert"
cp "$ca_cert" "$dir/public/identity_ca.cert.pem"
cp "$ca_cert" "$dir/public/permissions_ca.cert.pem"

not_before="$(date -u +%Y-%m-%dT%H:%M:%S)"
not_after="$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)"

sign() { # FILE.xml -> FILE.p7s, S/MIME signed by the permissions CA (as sros2 signs)
  openssl smime -sign -text -in "$1" -out "${1%.xml}.p7s" -signer "$ca_cert" -inkey "$ca_key"
}

# Governance: authenticated participants only, discovery and liveliness encrypted, every topic
# access-controlled and encrypted (sros2's default governance).
cat > "$dir/enclaves/governance.xml" <<'EOF'
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign "$dir/enclaves/governance.xml"

topics() { # the <topic> lines of a list of DDS topic names
  for t in "$@"; do printf '            <topic>%s</topic>\n' "$t"; done
}

# What every node does in the ROS graph: the discovery info, rosout, parameter events, /clock and
# its own parameter services (DDS names: rq/<node>/<service>Request in, rr/...Reply out).
graph_pub() { topics ros_discovery_info rt/rosout rt/parameter_events "rr/$1/*"; }
graph_sub() { topics ros_discovery_info rt/parameter_events rt/clock "rq/$1/*"; }

enclave() { # NAME "PUBLISHED TOPICS" "SUBSCRIBED TOPICS"
  local name="$1" pub="$2" sub="$3" e="$dir/enclaves/$1"
  mkdir -p "$e"
  cat > "$e/openssl.cnf" <<EOF
[req]
prompt = no
distinguished_name = dn
[dn]
CN = /$name
EOF
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$e/key.pem"
  openssl req -new -key "$e/key.pem" -config "$e/openssl.cnf" -out "$e/req.csr"
  openssl x509 -req -in "$e/req.csr" -CA "$ca_cert" -CAkey "$ca_key" -CAcreateserial -sha256 -days "$days" \
    -out "$e/cert.pem" 2>/dev/null
  rm -f "$e/req.csr" "$e/openssl.cnf"
  cp "$ca_cert" "$e/identity_ca.cert.pem"
  cp "$ca_cert" "$e/permissions_ca.cert.pem"
  cp "$dir/enclaves/governance.p7s" "$e/governance.p7s"
  # shellcheck disable=SC2086 # the topic lists are word lists
  cat > "$e/permissions.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="/$name">
      <subject_name>CN=/$name</subject_name>
      <validity>
        <not_before>$not_before</not_before>
        <not_after>$not_after</not_after>
      </validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>232</max></id_range></domains>
        <publish>
          <topics>
$(graph_pub "$name")
$(topics $pub)
          </topics>
        </publish>
        <subscribe>
          <topics>
$(graph_sub "$name")
$(topics $sub)
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  sign "$e/permissions.xml"
  chmod 600 "$e/key.pem"
}

# Least privilege: only the servo (or the real driver's enclave, which takes its place) writes the
# measured state, only the controller the joint reference, only the generator the references and
# goal answers, goals only from /operator. Topic names as in docs/interfaces.md's topic table.
enclave joint_servo \
  "rt/joint_states rt/motor/voltage rt/motor/current rt/wrench rt/servo_status" \
  "rt/joint_command rt/external_wrench"
enclave kinematic_controller \
  "rt/joint_command rt/controller_status rt/time_scale rt/force_status" \
  "rt/joint_states rt/reference/cartesian rt/reference/joint rt/cmd_vel rt/cmd_vel_stamped rt/wrench rt/force_goal rt/goal_wrench"
enclave trajectory_generator \
  "rt/reference/cartesian rt/reference/joint rt/goal_status rt/generator_status rr/move_to/* rt/move_to/*" \
  "rt/joint_states rt/goal rt/goal_pose rt/goal_joints rt/time_scale rt/controller_status rt/servo_status rt/force_status rq/move_to/*"
enclave manipulability_monitor \
  "rt/manipulability rt/manipulability/* rt/robot_description rt/monitor_status" \
  "rt/joint_states"
# The operator: sends goals, jogs, pushes and force goals, calls every service (parameters, the
# MoveTo action) and reads everything; its own tools' services too.
enclave operator \
  "rt/goal rt/goal_pose rt/goal_joints rt/cmd_vel rt/cmd_vel_stamped rt/external_wrench rt/force_goal rt/goal_wrench rq/* rr/*" \
  "rt/* rr/* rq/*"
# A simulator that drives the suite's time (use_sim_time): writes /clock, and reads the loop's
# streams to step in lockstep with them (tests/harness.rs LockstepClock).
enclave simulator \
  "rt/clock" \
  "rt/joint_states rt/joint_command rt/reference/cartesian rt/reference/joint"
echo "keystore.sh: keystore in $dir (enclaves: $(cd "$dir/enclaves" && ls -d */ | tr -d / | tr '\n' ' '))"
