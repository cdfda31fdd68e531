//! A decoded Foxglove message as one tree, whichever its encoding: protobuf's fields and
//! JSON's members both become [`Node`]s, and the typed readers take fields from it by name. A
//! field that is absent reads as its default (protobuf leaves defaults out); one of the wrong
//! type is an error naming it.

use super::super::serialization::MessageError;
use base64::Engine as _;

/// One value of a decoded message.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Node {
    Null,
    Bool(bool),
    Unsigned(u64),
    Signed(i64),
    Float(f64),
    /// A string (in JSON also the base64 of a `bytes` field).
    Text(String),
    Bytes(Vec<u8>),
    List(Vec<Node>),
    /// A message or JSON object: its fields in order.
    Object(Vec<(String, Node)>),
}

fn wrong(name: &str, wanted: &str, found: &Node) -> MessageError {
    let found = match found {
        Node::Null => "null",
        Node::Bool(_) => "a boolean",
        Node::Unsigned(_) | Node::Signed(_) => "an integer",
        Node::Float(_) => "a number",
        Node::Text(_) => "a string",
        Node::Bytes(_) => "bytes",
        Node::List(_) => "a list",
        Node::Object(_) => "an object",
    };
    MessageError::Invalid(format!("field {name}: {found} where {wanted} belongs"))
}

impl Node {
    /// Takes field `name` out of an object (`Null` when it is absent).
    pub(super) fn take(&mut self, name: &str) -> Result<Node, MessageError> {
        match self {
            Node::Object(fields) => Ok(fields
                .iter_mut()
                .find(|(field, _)| field == name)
                .map_or(Node::Null, |(_, value)| {
                    std::mem::replace(value, Node::Null)
                })),
            Node::Null => Ok(Node::Null),
            other => Err(wrong(name, "a message", other)),
        }
    }

    /// Field `name` as an object (`Null` when absent).
    pub(super) fn message(&mut self, name: &str) -> Result<Node, MessageError> {
        match self.take(name)? {
            object @ (Node::Object(_) | Node::Null) => Ok(object),
            other => Err(wrong(name, "a message", &other)),
        }
    }

    /// Field `name` as a string (empty when absent).
    pub(super) fn text(&mut self, name: &str) -> Result<String, MessageError> {
        match self.take(name)? {
            Node::Null => Ok(String::new()),
            Node::Text(text) => Ok(text),
            other => Err(wrong(name, "a string", &other)),
        }
    }

    /// Field `name` as a non-negative integer no larger than `most` (0 when absent).
    pub(super) fn unsigned(&mut self, name: &str, most: u64) -> Result<u64, MessageError> {
        let value = match self.take(name)? {
            Node::Null => 0,
            Node::Unsigned(value) => value,
            Node::Signed(value) if value >= 0 => value.unsigned_abs(),
            Node::Float(value)
                if value.fract() == 0.0 && (0.0..=u64::MAX as f64).contains(&value) =>
            {
                value as u64
            }
            other => return Err(wrong(name, "a non-negative integer", &other)),
        };
        if value > most {
            return Err(MessageError::Invalid(format!(
                "field {name}: {value} is more than {most}"
            )));
        }
        Ok(value)
    }

    /// Field `name` as a number (0 when absent).
    pub(super) fn float(&mut self, name: &str) -> Result<f64, MessageError> {
        match self.take(name)? {
            Node::Null => Ok(0.0),
            node => node.into_float(name),
        }
    }

    fn into_float(self, name: &str) -> Result<f64, MessageError> {
        match self {
            Node::Float(value) => Ok(value),
            Node::Unsigned(value) => Ok(value as f64),
            Node::Signed(value) => Ok(value as f64),
            other => Err(wrong(name, "a number", &other)),
        }
    }

    /// Field `name` as a list of numbers (empty when absent).
    pub(super) fn floats(&mut self, name: &str) -> Result<Vec<f64>, MessageError> {
        self.list(name)?
            .into_iter()
            .map(|node| node.into_float(name))
            .collect()
    }

    /// Field `name` as a list (empty when absent).
    pub(super) fn list(&mut self, name: &str) -> Result<Vec<Node>, MessageError> {
        match self.take(name)? {
            Node::Null => Ok(Vec::new()),
            Node::List(items) => Ok(items),
            other => Err(wrong(name, "a list", &other)),
        }
    }

    /// Field `name` as bytes: protobuf's `bytes`, or JSON's base64 string (empty when absent).
    pub(super) fn bytes(&mut self, name: &str) -> Result<Vec<u8>, MessageError> {
        match self.take(name)? {
            Node::Null => Ok(Vec::new()),
            Node::Bytes(bytes) => Ok(bytes),
            Node::Text(text) => base64::engine::general_purpose::STANDARD
                .decode(text.as_bytes())
                .map_err(|error| {
                    MessageError::Invalid(format!("field {name}: not base64: {error}"))
                }),
            other => Err(wrong(name, "bytes (base64 in JSON)", &other)),
        }
    }

    /// Field `name` as an enum's number, or its name among `names` (index = number).
    pub(super) fn enumeration(&mut self, name: &str, names: &[&str]) -> Result<u64, MessageError> {
        match self.take(name)? {
            Node::Text(text) => names
                .iter()
                .position(|known| *known == text)
                .map(|at| at as u64)
                .ok_or_else(|| {
                    MessageError::Invalid(format!("field {name}: `{text}` is not one of {names:?}"))
                }),
            node => {
                let mut holder = Node::Object(vec![(name.to_owned(), node)]);
                holder.unsigned(name, u64::from(u32::MAX))
            }
        }
    }
}
