//! Foxglove's protobuf messages, decoded with `prost-reflect`'s dynamic messages from the
//! `FileDescriptorSet` the MCAP schema record holds (no hand-written decoder, no generated
//! code: the field names and numbers are the file's). Bounds: a descriptor set of at most
//! [`DESCRIPTOR_SET_LIMIT`] bytes; a message is decoded from the bytes present (prost checks
//! each length against what is left before it takes it, and refuses nesting past 100 levels).

use super::super::serialization::MessageError;
use super::node::Node;
use prost_reflect::prost::Message as _;
use prost_reflect::prost_types::FileDescriptorSet;
use prost_reflect::{DescriptorPool, DynamicMessage, MessageDescriptor, Value};

/// The most bytes a schema's `FileDescriptorSet` may have (Foxglove's are a few KiB).
pub(super) const DESCRIPTOR_SET_LIMIT: usize = 1024 * 1024;

/// The descriptor of message `name` in the `FileDescriptorSet` `data`.
pub(super) fn message_descriptor(data: &[u8], name: &str) -> Result<MessageDescriptor, String> {
    if data.is_empty() {
        return Err(format!(
            "{name}: the protobuf schema has no FileDescriptorSet"
        ));
    }
    if data.len() > DESCRIPTOR_SET_LIMIT {
        return Err(format!(
            "{name}: the FileDescriptorSet is {} bytes, more than the {DESCRIPTOR_SET_LIMIT} a \
             schema may have",
            data.len()
        ));
    }
    let invalid = |error: &dyn std::fmt::Display| {
        format!("{name}: the FileDescriptorSet is not valid: {error}")
    };
    let set = FileDescriptorSet::decode(data).map_err(|error| invalid(&error))?;
    // prost-reflect 0.16.5 panics (an index past its file list) on a file whose syntax it does
    // not know, where it means to name it in an error: refused here first.
    if let Some(file) = set.file.iter().find(|file| {
        !matches!(
            file.syntax.as_deref(),
            None | Some("proto2") | Some("proto3")
        )
    }) {
        return Err(invalid(&format!(
            "file {} has syntax `{}`, not proto2 or proto3",
            file.name(),
            file.syntax()
        )));
    }
    let pool = DescriptorPool::from_file_descriptor_set(set).map_err(|error| invalid(&error))?;
    pool.get_message_by_name(name)
        .ok_or_else(|| format!("{name}: the FileDescriptorSet does not define it"))
}

/// A message of type `descriptor` decoded from `data`, as a tree.
pub(super) fn decode(descriptor: &MessageDescriptor, data: &[u8]) -> Result<Node, MessageError> {
    let message = DynamicMessage::decode(descriptor.clone(), data).map_err(|error| {
        MessageError::Invalid(format!(
            "not a valid {} message: {error}",
            descriptor.full_name()
        ))
    })?;
    Ok(node_of_message(message))
}

fn node_of_message(mut message: DynamicMessage) -> Node {
    Node::Object(
        message
            .take_fields()
            .map(|(field, value)| (field.name().to_owned(), node_of_value(value)))
            .collect(),
    )
}

fn node_of_value(value: Value) -> Node {
    match value {
        Value::Bool(value) => Node::Bool(value),
        Value::I32(value) => Node::Signed(i64::from(value)),
        Value::I64(value) => Node::Signed(value),
        Value::U32(value) => Node::Unsigned(u64::from(value)),
        Value::U64(value) => Node::Unsigned(value),
        Value::F32(value) => Node::Float(f64::from(value)),
        Value::F64(value) => Node::Float(value),
        Value::String(value) => Node::Text(value),
        Value::Bytes(value) => Node::Bytes(value.into()),
        Value::EnumNumber(value) => Node::Signed(i64::from(value)),
        Value::Message(message) => node_of_message(message),
        Value::List(items) => Node::List(items.into_iter().map(node_of_value).collect()),
        // No Foxglove schema pushdrag reads has a map.
        Value::Map(_) => Node::Null,
    }
}
