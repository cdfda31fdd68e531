//! The node's own status messages: `diagnostic_msgs/DiagnosticArray` (one status, its
//! counters as key/value pairs) and `rcl_interfaces/msg/Log` for `/rosout`.

use crate::formats::bag::serialization::CdrWriter;

/// `diagnostic_msgs/DiagnosticStatus` levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiagnosticLevel {
    Ok = 0,
    Warn = 1,
    Error = 2,
}

/// One `DiagnosticStatus`.
pub struct Diagnostic<'a> {
    pub level: DiagnosticLevel,
    pub name: &'a str,
    pub message: &'a str,
    pub hardware_id: &'a str,
    pub values: &'a [(String, String)],
}

/// A `DiagnosticArray` holding `status` at `stamp_ns` (a payload with its header).
pub fn encode_diagnostics(stamp_ns: u64, status: &Diagnostic<'_>) -> Vec<u8> {
    let mut out = CdrWriter::new();
    out.header(stamp_ns, "");
    out.length(1);
    out.u8(status.level as u8);
    out.string(status.name);
    out.string(status.message);
    out.string(status.hardware_id);
    out.length(status.values.len());
    for (key, value) in status.values {
        out.string(key);
        out.string(value);
    }
    out.bytes
}

/// `rcl_interfaces/msg/Log` levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogLevel {
    Info = 20,
    Warn = 30,
    Error = 40,
}

/// A `/rosout` line of node `name` (its logger name) at `stamp_ns`.
pub fn encode_log(stamp_ns: u64, level: LogLevel, name: &str, text: &str) -> Vec<u8> {
    let mut out = CdrWriter::new();
    out.u32((stamp_ns / 1_000_000_000) as u32);
    out.u32((stamp_ns % 1_000_000_000) as u32);
    out.u8(level as u8);
    out.string(name);
    out.string(text);
    out.string("");
    out.string("");
    out.u32(0);
    out.bytes
}
