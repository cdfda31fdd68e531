//! `rmw_dds_common/msg/ParticipantEntitiesInfo` (Humble's layout, 24-byte GIDs), the message
//! on DDS topic `ros_discovery_info` that tells ROS 2's tools which nodes a participant holds
//! and which readers and writers are each node's (`ros2 node list`, `ros2 node info`).

use crate::formats::bag::serialization::CdrWriter;

/// The bytes of a ROS 2 GID in Humble (an RTPS GUID's 16, then zeros).
pub const GID_BYTES: usize = 24;

/// One node of a participant: its namespace (`/` at the root), name, and its endpoints'
/// GUIDs.
pub struct NodeEntities<'a> {
    pub namespace: &'a str,
    pub name: &'a str,
    pub readers: &'a [[u8; 16]],
    pub writers: &'a [[u8; 16]],
}

fn put_gid(out: &mut CdrWriter, guid: &[u8; 16]) {
    for byte in guid.iter().copied().chain([0; GID_BYTES - 16]) {
        out.u8(byte);
    }
}

/// The `ParticipantEntitiesInfo` of participant `participant` (a payload with its header).
pub fn encode_participant_entities(participant: &[u8; 16], nodes: &[NodeEntities<'_>]) -> Vec<u8> {
    let mut out = CdrWriter::new();
    put_gid(&mut out, participant);
    out.length(nodes.len());
    for node in nodes {
        out.string(node.namespace);
        out.string(node.name);
        for guids in [node.readers, node.writers] {
            out.length(guids.len());
            for guid in guids {
                put_gid(&mut out, guid);
            }
        }
    }
    out.bytes
}
