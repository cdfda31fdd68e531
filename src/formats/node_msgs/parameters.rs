//! `rcl_interfaces`' parameter messages: the six parameter services' requests (decoded) and
//! responses (encoded), and `ParameterEvent`. A service message starts with the request
//! header `rmw_cyclonedds` puts before it (the client's id and the request's number), which
//! the reply repeats.

use crate::formats::bag::serialization::{CdrWriter, Message, MessageError};

/// `rcl_interfaces/msg/ParameterType`'s values.
pub mod parameter_type {
    pub const NOT_SET: u8 = 0;
    pub const BOOL: u8 = 1;
    pub const INTEGER: u8 = 2;
    pub const DOUBLE: u8 = 3;
    pub const STRING: u8 = 4;
    pub const BYTE_ARRAY: u8 = 5;
    pub const BOOL_ARRAY: u8 = 6;
    pub const INTEGER_ARRAY: u8 = 7;
    pub const DOUBLE_ARRAY: u8 = 8;
    pub const STRING_ARRAY: u8 = 9;

    /// The type's name, as `ros2 param describe` prints it.
    pub fn name(kind: u8) -> &'static str {
        match kind {
            NOT_SET => "not set",
            BOOL => "boolean",
            INTEGER => "integer",
            DOUBLE => "double",
            STRING => "string",
            BYTE_ARRAY => "byte array",
            BOOL_ARRAY => "boolean array",
            INTEGER_ARRAY => "integer array",
            DOUBLE_ARRAY => "double array",
            STRING_ARRAY => "string array",
            _ => "unknown type",
        }
    }
}

/// A parameter's value; the array types are named by their type only (no parameter of
/// pushdrag is an array).
#[derive(Clone, Debug, PartialEq)]
pub enum ParameterValue {
    NotSet,
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    /// An array value, by its `ParameterType`.
    Array(u8),
}

impl ParameterValue {
    /// Its `ParameterType`.
    pub fn kind(&self) -> u8 {
        match self {
            ParameterValue::NotSet => parameter_type::NOT_SET,
            ParameterValue::Bool(_) => parameter_type::BOOL,
            ParameterValue::Integer(_) => parameter_type::INTEGER,
            ParameterValue::Double(_) => parameter_type::DOUBLE,
            ParameterValue::String(_) => parameter_type::STRING,
            ParameterValue::Array(kind) => *kind,
        }
    }
}

/// A named value (`rcl_interfaces/msg/Parameter`).
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub value: ParameterValue,
}

/// `rcl_interfaces/msg/SetParametersResult`.
#[derive(Clone, Debug, PartialEq)]
pub struct SetResult {
    pub successful: bool,
    pub reason: String,
}

/// `rcl_interfaces/msg/ParameterDescriptor`.
#[derive(Clone, Debug, PartialEq)]
pub struct Descriptor {
    pub name: String,
    pub kind: u8,
    pub description: String,
    pub additional_constraints: String,
    pub read_only: bool,
    /// `FloatingPointRange`: from, to, step.
    pub floating_point_range: Option<(f64, f64, f64)>,
    /// `IntegerRange`: from, to, step.
    pub integer_range: Option<(i64, i64, u64)>,
}

/// The six parameter services of a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ParameterService {
    Get,
    Set,
    SetAtomically,
    List,
    Describe,
    GetTypes,
}

impl ParameterService {
    pub const ALL: [ParameterService; 6] = [
        ParameterService::Get,
        ParameterService::Set,
        ParameterService::SetAtomically,
        ParameterService::List,
        ParameterService::Describe,
        ParameterService::GetTypes,
    ];

    /// The service's name under the node (`~/get_parameters`).
    pub fn name(self) -> &'static str {
        match self {
            ParameterService::Get => "get_parameters",
            ParameterService::Set => "set_parameters",
            ParameterService::SetAtomically => "set_parameters_atomically",
            ParameterService::List => "list_parameters",
            ParameterService::Describe => "describe_parameters",
            ParameterService::GetTypes => "get_parameter_types",
        }
    }

    /// The service's type (`rcl_interfaces/srv/GetParameters`).
    pub fn ros_type(self) -> &'static str {
        match self {
            ParameterService::Get => "rcl_interfaces/srv/GetParameters",
            ParameterService::Set => "rcl_interfaces/srv/SetParameters",
            ParameterService::SetAtomically => "rcl_interfaces/srv/SetParametersAtomically",
            ParameterService::List => "rcl_interfaces/srv/ListParameters",
            ParameterService::Describe => "rcl_interfaces/srv/DescribeParameters",
            ParameterService::GetTypes => "rcl_interfaces/srv/GetParameterTypes",
        }
    }

    /// The DDS types of its request and reply (`rcl_interfaces::srv::dds_::GetParameters_Request_`).
    pub fn dds_types(self) -> (String, String) {
        let base = self.ros_type().rsplit('/').next().unwrap_or_default();
        (
            format!("rcl_interfaces::srv::dds_::{base}_Request_"),
            format!("rcl_interfaces::srv::dds_::{base}_Response_"),
        )
    }
}

/// The header `rmw_cyclonedds` puts before a request and its reply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RequestHeader {
    pub client: u64,
    pub sequence: i64,
}

/// A parameter service's request.
#[derive(Clone, Debug, PartialEq)]
pub enum ParameterRequest {
    Get { names: Vec<String> },
    Set { parameters: Vec<Parameter> },
    SetAtomically { parameters: Vec<Parameter> },
    List { prefixes: Vec<String>, depth: u64 },
    Describe { names: Vec<String> },
    GetTypes { names: Vec<String> },
}

/// A parameter service's response.
#[derive(Clone, Debug, PartialEq)]
pub enum ParameterResponse {
    Get(Vec<ParameterValue>),
    Set(Vec<SetResult>),
    SetAtomically(SetResult),
    List {
        names: Vec<String>,
        prefixes: Vec<String>,
    },
    Describe(Vec<Descriptor>),
    GetTypes(Vec<u8>),
}

/// The smallest CDR string (its length and the NUL).
const MIN_STRING: usize = 5;

/// The most names or parameters one request may hold (a node has 16; `ros2 param` sends a
/// few): a request of millions would make as many answers and notes.
pub const MOST_PER_REQUEST: usize = 256;

/// A request's count of `what`, within [`MOST_PER_REQUEST`].
fn request_count(count: usize, what: &str) -> Result<usize, MessageError> {
    if count > MOST_PER_REQUEST {
        return Err(MessageError::Invalid(format!(
            "{what}: {count} in one request (at most {MOST_PER_REQUEST} are answered)"
        )));
    }
    Ok(count)
}

fn strings(message: &mut Message<'_>, what: &str) -> Result<Vec<String>, MessageError> {
    let count = message.sequence(MIN_STRING, what)?;
    (0..count).map(|_| message.string(what)).collect()
}

/// A request's strings, at most [`MOST_PER_REQUEST`].
fn request_strings(message: &mut Message<'_>, what: &str) -> Result<Vec<String>, MessageError> {
    let count = request_count(message.sequence(MIN_STRING, what)?, what)?;
    (0..count).map(|_| message.string(what)).collect()
}

/// Reads a `ParameterValue`; an array's elements are read past.
fn value(message: &mut Message<'_>) -> Result<ParameterValue, MessageError> {
    let kind = message.u8("value.type")?;
    let bool_value = message.bool("value.bool_value")?;
    let integer_value = message.i64("value.integer_value")?;
    let double_value = message.f64("value.double_value")?;
    let string_value = message.string("value.string_value")?;
    let bytes = message.sequence(1, "value.byte_array_value")?;
    message.bytes(bytes, "value.byte_array_value")?;
    let bools = message.sequence(1, "value.bool_array_value")?;
    message.bytes(bools, "value.bool_array_value")?;
    for what in ["value.integer_array_value", "value.double_array_value"] {
        let count = message.sequence(8, what)?;
        for _ in 0..count {
            message.u64(what)?;
        }
    }
    strings(message, "value.string_array_value")?;
    Ok(match kind {
        parameter_type::NOT_SET => ParameterValue::NotSet,
        parameter_type::BOOL => ParameterValue::Bool(bool_value),
        parameter_type::INTEGER => ParameterValue::Integer(integer_value),
        parameter_type::DOUBLE => ParameterValue::Double(double_value),
        parameter_type::STRING => ParameterValue::String(string_value),
        parameter_type::BYTE_ARRAY..=parameter_type::STRING_ARRAY => ParameterValue::Array(kind),
        other => {
            return Err(MessageError::Invalid(format!(
                "parameter type {other} is not a ParameterType"
            )));
        }
    })
}

fn parameters(message: &mut Message<'_>) -> Result<Vec<Parameter>, MessageError> {
    // A parameter is at least a name, a type, three scalars, a string and five sequences.
    let count = request_count(
        message.sequence(MIN_STRING + 1 + 1 + 8 + 8 + MIN_STRING + 20, "parameters")?,
        "parameters",
    )?;
    (0..count)
        .map(|_| {
            Ok(Parameter {
                name: message.string("parameter.name")?,
                value: value(message)?,
            })
        })
        .collect()
}

/// Decodes a request of `service` (a payload with its encapsulation header).
pub fn decode_request(
    service: ParameterService,
    payload: &[u8],
) -> Result<(RequestHeader, ParameterRequest), MessageError> {
    let mut message = Message::cdr(payload)?;
    let header = RequestHeader {
        client: message.u64("the request header")?,
        sequence: message.i64("the request header")?,
    };
    let request = match service {
        ParameterService::Get => ParameterRequest::Get {
            names: request_strings(&mut message, "names")?,
        },
        ParameterService::Set => ParameterRequest::Set {
            parameters: parameters(&mut message)?,
        },
        ParameterService::SetAtomically => ParameterRequest::SetAtomically {
            parameters: parameters(&mut message)?,
        },
        ParameterService::List => ParameterRequest::List {
            prefixes: request_strings(&mut message, "prefixes")?,
            depth: message.u64("depth")?,
        },
        ParameterService::Describe => ParameterRequest::Describe {
            names: request_strings(&mut message, "names")?,
        },
        ParameterService::GetTypes => ParameterRequest::GetTypes {
            names: request_strings(&mut message, "names")?,
        },
    };
    Ok((header, request))
}

fn put_strings(out: &mut CdrWriter, texts: &[String]) {
    out.length(texts.len());
    for text in texts {
        out.string(text);
    }
}

fn put_value(out: &mut CdrWriter, value: &ParameterValue) {
    out.u8(value.kind());
    out.bool(matches!(value, ParameterValue::Bool(true)));
    out.i64(match value {
        ParameterValue::Integer(integer) => *integer,
        _ => 0,
    });
    out.f64(match value {
        ParameterValue::Double(double) => *double,
        _ => 0.0,
    });
    out.string(match value {
        ParameterValue::String(text) => text,
        _ => "",
    });
    for _ in 0..5 {
        out.length(0);
    }
}

fn put_parameters(out: &mut CdrWriter, parameters: &[Parameter]) {
    out.length(parameters.len());
    for parameter in parameters {
        out.string(&parameter.name);
        put_value(out, &parameter.value);
    }
}

fn put_result(out: &mut CdrWriter, result: &SetResult) {
    out.bool(result.successful);
    out.string(&result.reason);
}

fn put_descriptor(out: &mut CdrWriter, descriptor: &Descriptor) {
    out.string(&descriptor.name);
    out.u8(descriptor.kind);
    out.string(&descriptor.description);
    out.string(&descriptor.additional_constraints);
    out.bool(descriptor.read_only);
    // dynamic_typing
    out.bool(false);
    out.length(usize::from(descriptor.floating_point_range.is_some()));
    if let Some((from, to, step)) = descriptor.floating_point_range {
        out.f64(from);
        out.f64(to);
        out.f64(step);
    }
    out.length(usize::from(descriptor.integer_range.is_some()));
    if let Some((from, to, step)) = descriptor.integer_range {
        out.i64(from);
        out.i64(to);
        out.u64(step);
    }
}

/// Encodes the reply to request `header` (a payload with its encapsulation header).
pub fn encode_response(header: RequestHeader, response: &ParameterResponse) -> Vec<u8> {
    let mut out = CdrWriter::new();
    out.u64(header.client);
    out.i64(header.sequence);
    match response {
        ParameterResponse::Get(values) => {
            out.length(values.len());
            for value in values {
                put_value(&mut out, value);
            }
        }
        ParameterResponse::Set(results) => {
            out.length(results.len());
            for result in results {
                put_result(&mut out, result);
            }
        }
        ParameterResponse::SetAtomically(result) => put_result(&mut out, result),
        ParameterResponse::List { names, prefixes } => {
            put_strings(&mut out, names);
            put_strings(&mut out, prefixes);
        }
        ParameterResponse::Describe(descriptors) => {
            out.length(descriptors.len());
            for descriptor in descriptors {
                put_descriptor(&mut out, descriptor);
            }
        }
        ParameterResponse::GetTypes(types) => out.byte_sequence(types),
    }
    out.bytes
}

/// `rcl_interfaces/msg/ParameterEvent` of node `node` (its full name) at `stamp_ns`.
pub fn encode_parameter_event(
    stamp_ns: u64,
    node: &str,
    new: &[Parameter],
    changed: &[Parameter],
) -> Vec<u8> {
    let mut out = CdrWriter::new();
    out.u32((stamp_ns / 1_000_000_000) as u32);
    out.u32((stamp_ns % 1_000_000_000) as u32);
    out.string(node);
    put_parameters(&mut out, new);
    put_parameters(&mut out, changed);
    put_parameters(&mut out, &[]);
    out.bytes
}

/// Encodes a request (what a client sends; for tests and the app's client).
pub fn encode_request(header: RequestHeader, request: &ParameterRequest) -> Vec<u8> {
    let mut out = CdrWriter::new();
    out.u64(header.client);
    out.i64(header.sequence);
    match request {
        ParameterRequest::Get { names }
        | ParameterRequest::Describe { names }
        | ParameterRequest::GetTypes { names } => put_strings(&mut out, names),
        ParameterRequest::Set { parameters } | ParameterRequest::SetAtomically { parameters } => {
            put_parameters(&mut out, parameters)
        }
        ParameterRequest::List { prefixes, depth } => {
            put_strings(&mut out, prefixes);
            out.u64(*depth);
        }
    }
    out.bytes
}

/// Decodes a reply of `service` (a payload with its encapsulation header).
pub fn decode_response(
    service: ParameterService,
    payload: &[u8],
) -> Result<(RequestHeader, ParameterResponse), MessageError> {
    let mut message = Message::cdr(payload)?;
    let header = RequestHeader {
        client: message.u64("the reply header")?,
        sequence: message.i64("the reply header")?,
    };
    let result = |message: &mut Message<'_>| -> Result<SetResult, MessageError> {
        Ok(SetResult {
            successful: message.bool("result.successful")?,
            reason: message.string("result.reason")?,
        })
    };
    let response = match service {
        ParameterService::Get => {
            let count = message.sequence(40, "values")?;
            ParameterResponse::Get(
                (0..count)
                    .map(|_| value(&mut message))
                    .collect::<Result<_, _>>()?,
            )
        }
        ParameterService::Set => {
            let count = message.sequence(6, "results")?;
            ParameterResponse::Set(
                (0..count)
                    .map(|_| result(&mut message))
                    .collect::<Result<_, _>>()?,
            )
        }
        ParameterService::SetAtomically => ParameterResponse::SetAtomically(result(&mut message)?),
        ParameterService::List => ParameterResponse::List {
            names: strings(&mut message, "names")?,
            prefixes: strings(&mut message, "prefixes")?,
        },
        ParameterService::GetTypes => {
            let count = message.sequence(1, "types")?;
            ParameterResponse::GetTypes(message.bytes(count, "types")?.to_vec())
        }
        ParameterService::Describe => {
            return Err(MessageError::Invalid(
                "describe_parameters replies are not read here".to_owned(),
            ));
        }
    };
    Ok((header, response))
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: RequestHeader = RequestHeader {
        client: 0x0102_0304_0506_0708,
        sequence: 7,
    };

    #[test]
    fn a_set_request_reads_back_as_written() {
        let request = ParameterRequest::Set {
            parameters: vec![
                Parameter {
                    name: "t_h".to_owned(),
                    value: ParameterValue::Integer(2),
                },
                Parameter {
                    name: "a_h".to_owned(),
                    value: ParameterValue::Double(0.03),
                },
                Parameter {
                    name: "flag".to_owned(),
                    value: ParameterValue::Bool(true),
                },
            ],
        };
        let payload = encode_request(HEADER, &request);
        assert_eq!(
            decode_request(ParameterService::Set, &payload).expect("decodes"),
            (HEADER, request)
        );
    }

    #[test]
    fn a_list_request_and_replies_read_back() {
        let request = ParameterRequest::List {
            prefixes: vec!["a".to_owned()],
            depth: 0,
        };
        let payload = encode_request(HEADER, &request);
        assert_eq!(
            decode_request(ParameterService::List, &payload).expect("decodes"),
            (HEADER, request)
        );
        let reply = ParameterResponse::Set(vec![SetResult {
            successful: false,
            reason: "out of range".to_owned(),
        }]);
        let payload = encode_response(HEADER, &reply);
        assert_eq!(
            decode_response(ParameterService::Set, &payload).expect("decodes"),
            (HEADER, reply)
        );
    }

    #[test]
    fn a_request_claiming_more_than_it_holds_is_refused_before_reading() {
        let mut payload = encode_request(
            HEADER,
            &ParameterRequest::Get {
                names: vec!["t_h".to_owned()],
            },
        );
        // The names' count (right after the 16-byte header) now claims 4 G names.
        payload[20..24].copy_from_slice(&u32::MAX.to_le_bytes());
        let error = decode_request(ParameterService::Get, &payload).expect_err("refused");
        assert!(
            matches!(error, MessageError::TooManyElements { .. }),
            "{error}"
        );
        let many = encode_request(
            HEADER,
            &ParameterRequest::Get {
                names: vec!["t_h".to_owned(); MOST_PER_REQUEST + 1],
            },
        );
        let error = decode_request(ParameterService::Get, &many).expect_err("refused");
        assert!(error.to_string().contains("at most 256"), "{error}");
        let truncated = &payload[..10];
        assert!(decode_request(ParameterService::Get, truncated).is_err());
    }

    #[test]
    fn service_types_are_rmw_names() {
        assert_eq!(
            ParameterService::SetAtomically.dds_types(),
            (
                "rcl_interfaces::srv::dds_::SetParametersAtomically_Request_".to_owned(),
                "rcl_interfaces::srv::dds_::SetParametersAtomically_Response_".to_owned()
            )
        );
    }
}
