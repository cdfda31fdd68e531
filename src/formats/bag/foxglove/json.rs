//! Foxglove's JSON messages (message encoding `json`, schema encoding `jsonschema`): one JSON
//! object a message, `bytes` fields in base64, times as `{"sec", "nsec"}`. Parsed by
//! `serde_json`, which refuses nesting past 128 levels rather than recursing without end.

use super::super::serialization::MessageError;
use super::node::Node;

/// A JSON message as a tree.
pub(super) fn decode(data: &[u8]) -> Result<Node, MessageError> {
    let value: serde_json::Value = serde_json::from_slice(data)
        .map_err(|error| MessageError::Invalid(format!("not a JSON message: {error}")))?;
    if !value.is_object() {
        return Err(MessageError::Invalid(
            "a JSON message is not an object".to_owned(),
        ));
    }
    Ok(node_of(value))
}

fn node_of(value: serde_json::Value) -> Node {
    use serde_json::Value;
    match value {
        Value::Null => Node::Null,
        Value::Bool(value) => Node::Bool(value),
        Value::Number(number) => number
            .as_u64()
            .map(Node::Unsigned)
            .or_else(|| number.as_i64().map(Node::Signed))
            .or_else(|| number.as_f64().map(Node::Float))
            .unwrap_or(Node::Null),
        Value::String(text) => Node::Text(text),
        Value::Array(items) => Node::List(items.into_iter().map(node_of).collect()),
        Value::Object(members) => Node::Object(
            members
                .into_iter()
                .map(|(name, value)| (name, node_of(value)))
                .collect(),
        ),
    }
}
