//! The ROS 2 messages `pushdrag node` speaks besides the bag types: `rcl_interfaces`'
//! parameter services and events, `visualization_msgs/MarkerArray`, `diagnostic_msgs`,
//! `rcl_interfaces/Log` for `/rosout` and `rmw_dds_common`'s graph entries. Encoded and decoded as CDR little endian (Humble's
//! layouts); what a request claims is checked against the bytes it has.

pub mod graph;
pub mod markers;
pub mod parameters;
pub mod status;
