//! The budget a bag or a recording is opened under, one per file whatever the file says:
//! the most its index (entries, kept bytes, decompressed chunks) may hold, and, from it and
//! the file's size, the most its compressed parts may inflate to in all. It is set by the
//! environment variable [`BUDGET_VARIABLE`] (bytes, or like `2GiB`), for the CLI and the app.

use super::{FileErrorKind, FormatError};

/// The environment variable that sets the budget.
pub const BUDGET_VARIABLE: &str = "PUSHDRAG_BAG_BUDGET";

/// The budget when [`BUDGET_VARIABLE`] is not set: room for an hour of frames at 30 fps and
/// their companions (see `index::tests`), and under the 1 GiB a crafted file is tested in.
pub const DEFAULT_BUDGET: u64 = 640 * MIB;

/// How many times its own size a file's compressed parts may inflate to, beyond a quarter of
/// the budget.
pub const INFLATION_RATIO: u64 = 32;

const KIB: u64 = 1024;
const MIB: u64 = 1024 * KIB;
const GIB: u64 = 1024 * MIB;

/// The most one file may make us hold, in bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget {
    pub bytes: u64,
}

impl Default for Budget {
    fn default() -> Budget {
        Budget {
            bytes: DEFAULT_BUDGET,
        }
    }
}

impl Budget {
    /// The budget [`BUDGET_VARIABLE`] sets, else the default.
    pub fn from_env() -> Result<Budget, FormatError> {
        match std::env::var(BUDGET_VARIABLE) {
            Ok(text) => parse_size(&text)
                .map(|bytes| Budget { bytes })
                .ok_or_else(|| {
                    FormatError::new(format!(
                        "{BUDGET_VARIABLE}={text:?} is not a size (bytes, or like 2GiB)"
                    ))
                }),
            Err(std::env::VarError::NotPresent) => Ok(Budget::default()),
            Err(std::env::VarError::NotUnicode(_)) => Err(FormatError::new(format!(
                "{BUDGET_VARIABLE} is not a size (bytes, or like 2GiB)"
            ))),
        }
    }

    /// The most the compressed parts of files of `file_bytes` bytes may inflate to, in all:
    /// [`INFLATION_RATIO`] times their size and a quarter of the budget (the bags here inflate
    /// 1 to 7 times). It bounds the time a decompression bomb is walked for.
    pub fn inflation_limit(&self, file_bytes: u64) -> u64 {
        (self.bytes / 4).saturating_add(file_bytes.saturating_mul(INFLATION_RATIO))
    }

    /// The refusal of a file that needs more than the budget: `needs` says what for.
    pub fn exceeded(&self, needs: &str) -> FormatError {
        FormatError::new(format!(
            "{needs}: more than its budget of {} allows; raise it with {BUDGET_VARIABLE} (bytes, \
             or like {BUDGET_VARIABLE}={}MiB)",
            size_text(self.bytes),
            self.bytes.saturating_mul(2).max(GIB).div_ceil(MIB),
        ))
        .of_kind(FileErrorKind::OverBudget)
    }
}

/// A size as bytes (`123`) or with a unit: `KiB`, `MiB`, `GiB`, `TiB` (or `K`, `M`, `G`,
/// `T`), `KB`, `MB`, `GB`, `TB` (powers of 1000), `B`; a decimal number before a unit.
pub fn parse_size(text: &str) -> Option<u64> {
    let text = text.trim();
    let split = text
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(text.len());
    let (number, unit) = text.split_at(split);
    let scale: u64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1,
        "k" | "kib" => KIB,
        "m" | "mib" => MIB,
        "g" | "gib" => GIB,
        "t" | "tib" => 1024 * GIB,
        "kb" => 1000,
        "mb" => 1_000_000,
        "gb" => 1_000_000_000,
        "tb" => 1_000_000_000_000,
        _ => return None,
    };
    if let Ok(whole) = number.parse::<u64>() {
        return whole.checked_mul(scale);
    }
    let fraction: f64 = number.parse().ok()?;
    let bytes = fraction * scale as f64;
    (bytes.is_finite() && bytes >= 0.0 && bytes < u64::MAX as f64).then_some(bytes as u64)
}

/// A size as a reader writes it: `640 MiB`, `1.5 GiB`, `1000 bytes`.
pub fn size_text(bytes: u64) -> String {
    for (unit, scale) in [("TiB", 1024 * GIB), ("GiB", GIB), ("MiB", MIB)] {
        if bytes >= scale {
            return match bytes % scale {
                0 => format!("{} {unit}", bytes / scale),
                _ => format!("{:.1} {unit}", bytes as f64 / scale as f64),
            };
        }
    }
    format!("{bytes} bytes")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_read_in_bytes_or_with_a_unit() {
        assert_eq!(parse_size("1234"), Some(1234));
        assert_eq!(parse_size("2GiB"), Some(2 * GIB));
        assert_eq!(parse_size(" 512 MiB "), Some(512 * MIB));
        assert_eq!(parse_size("1.5g"), Some(3 * GIB / 2));
        assert_eq!(parse_size("3MB"), Some(3_000_000));
        assert_eq!(parse_size("64k"), Some(64 * KIB));
        assert_eq!(parse_size("lots"), None);
        assert_eq!(parse_size("2 GiBs"), None);
        assert_eq!(parse_size("99999999999999TiB"), None);
        assert_eq!(parse_size(""), None);
    }

    #[test]
    fn a_refusal_names_the_budget_and_how_to_raise_it() {
        let refusal = Budget { bytes: 640 * MIB }.exceeded("indexing 3000000 messages");
        assert_eq!(
            refusal.message,
            "indexing 3000000 messages: more than its budget of 640 MiB allows; raise it with \
             PUSHDRAG_BAG_BUDGET (bytes, or like PUSHDRAG_BAG_BUDGET=1280MiB)"
        );
        assert_eq!(size_text(1000), "1000 bytes");
        assert_eq!(size_text(3 * GIB), "3 GiB");
        assert_eq!(size_text(1_075_200_000), "1.0 GiB");
        assert_eq!(size_text(161 * MIB + MIB / 10), "161.1 MiB");
        assert_eq!(size_text(3 * GIB / 2), "1.5 GiB");
    }
}
