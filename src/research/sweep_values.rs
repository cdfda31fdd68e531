//! A sweep's values: `KEY=FROM..TO[:STEP]` read into the parameter and its values.

use crate::model::ParamKey;

/// Why a sweep's `KEY=FROM..TO[:STEP]` cannot be used.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SweepSpecError {
    #[error("`{spec}` is not KEY=FROM..TO[:STEP]")]
    NotASpec { spec: String },
    #[error("unknown parameter `{key}`")]
    UnknownParameter { key: String },
    #[error("`{text}` in `{spec}` is not a number")]
    NotANumber { text: String, spec: String },
    #[error("`{spec}`: FROM must not exceed TO, and STEP must be > 0")]
    EmptyRange { spec: String },
    #[error("`{spec}` gives {count} values (at most 1000)")]
    TooManyValues { spec: String, count: u64 },
}

/// The values of `KEY=FROM..TO[:STEP]` (whole numbers, or reals for lengths in metres).
pub fn sweep_values(spec: &str) -> Result<(ParamKey, Vec<String>), SweepSpecError> {
    let not_a_spec = || SweepSpecError::NotASpec {
        spec: spec.to_owned(),
    };
    let (key, range) = spec.split_once('=').ok_or_else(not_a_spec)?;
    let key = key.trim();
    let param =
        crate::model::ParamSpec::find(key).ok_or_else(|| SweepSpecError::UnknownParameter {
            key: key.to_owned(),
        })?;
    let key = param.key;
    let (range, step) = match range.split_once(':') {
        Some((range, step)) => (range, Some(step)),
        None => (range, None),
    };
    let (from, to) = range.split_once("..").ok_or_else(not_a_spec)?;
    let number = |text: &str| -> Result<f64, SweepSpecError> {
        text.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| SweepSpecError::NotANumber {
                text: text.to_owned(),
                spec: spec.to_owned(),
            })
    };
    let (from, to) = (number(from)?, number(to)?);
    let is_count = matches!(param.kind, crate::model::ParamKind::Count { .. });
    let step = match step {
        Some(step) => number(step)?,
        None if is_count => 1.0,
        None => (to - from) / 8.0,
    };
    if step <= 0.0 || to < from {
        return Err(SweepSpecError::EmptyRange {
            spec: spec.to_owned(),
        });
    }
    let count = ((to - from) / step + 1e-9).floor() as u64 + 1;
    if count > 1000 {
        return Err(SweepSpecError::TooManyValues {
            spec: spec.to_owned(),
            count,
        });
    }
    let values = (0..count)
        .map(|i| {
            let value = from + step * i as f64;
            if is_count {
                format!("{}", value.round() as i64)
            } else {
                format!("{}", (value * 1e9).round() / 1e9)
            }
        })
        .collect();
    Ok((key, values))
}
