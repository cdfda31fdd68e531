//! The occupancy JSON of the `plan --occupancy` contract: a target box and, per layer, the
//! names of the occupied blocks.

use super::{FileError, FileErrorKind, read_text};
use crate::model::{BlockName, Layer, TargetBox, TargetError, UnknownBlock};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Occupancy files are small; anything larger is not one.
const OCCUPANCY_FILE_LIMIT: u64 = 16 * 1024 * 1024;

/// A target and its occupied blocks, as read from an occupancy file.
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyInput {
    pub target: TargetBox,
    pub occupied: Vec<(Layer, BlockName)>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OccupancyJson {
    target: TargetJson,
    occupied: BTreeMap<String, Vec<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetJson {
    center: [f64; 3],
    size: [f64; 3],
}

/// Why an occupancy file's text cannot be used (one line, without the file's name).
#[derive(Debug, thiserror::Error)]
pub enum OccupancyError {
    /// Not JSON of the contract's shape.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A target box that cannot be planned for.
    #[error(transparent)]
    Target(#[from] TargetError),
    /// A layer key that is not 1, 2, 3 or 4.
    #[error("occupied: layer \"{0}\" is not one of 1, 2, 3, 4")]
    UnknownLayer(String),
    /// A block name that is not one of the 9 of a layer.
    #[error("occupied: layer {layer}: {source}")]
    UnknownBlock { layer: String, source: UnknownBlock },
}

/// Parses an occupancy file's text; the error is one line without the file's name.
pub fn parse_occupancy(text: &str) -> Result<OccupancyInput, OccupancyError> {
    let json: OccupancyJson = serde_json::from_str(text)?;
    let target = TargetBox::new(json.target.center, json.target.size)?;
    let mut occupied = Vec::new();
    for (layer_key, names) in &json.occupied {
        let layer = layer_key
            .parse::<u8>()
            .ok()
            .and_then(Layer::from_number)
            .ok_or_else(|| OccupancyError::UnknownLayer(layer_key.clone()))?;
        for name in names {
            let block =
                name.parse::<BlockName>()
                    .map_err(|source| OccupancyError::UnknownBlock {
                        layer: layer_key.clone(),
                        source,
                    })?;
            if !occupied.contains(&(layer, block)) {
                occupied.push((layer, block));
            }
        }
    }
    Ok(OccupancyInput { target, occupied })
}

/// Reads and parses an occupancy file.
pub fn read_occupancy(path: &Path) -> Result<OccupancyInput, FileError> {
    let text = read_text(path, OCCUPANCY_FILE_LIMIT)?;
    parse_occupancy(&text)
        .map_err(|error| FileError::of_error(path, FileErrorKind::Malformed, error))
}

#[cfg(test)]
mod tests {
    use super::*;

    const CONTRACT_EXAMPLE: &str = r#"{ "target": { "center": [0.0, 0.0, 0.0], "size": [0.03, 0.03, 0.04] },
  "occupied": { "1": ["C_C", "L_C"], "2": [], "3": [], "4": ["L_F", "C_F"] } }"#;

    #[test]
    fn reads_the_design_example() {
        let input = parse_occupancy(CONTRACT_EXAMPLE).expect("valid");
        assert_eq!(input.target.size.z, 0.04);
        assert_eq!(
            input.occupied,
            [
                (Layer::Above, BlockName::C_C),
                (Layer::Above, BlockName::L_C),
                (Layer::Below, BlockName::L_F),
                (Layer::Below, BlockName::C_F),
            ]
        );
    }

    #[test]
    fn rejects_bad_input_with_one_line() {
        let target = r#""target": { "center": [0, 0, 0], "size": [0.03, 0.03, 0.04] }"#;
        let cases = [
            ("not json".to_owned(), "expected"),
            (
                format!("{{ {target}, \"occupied\": {{ \"5\": [] }} }}"),
                "layer \"5\"",
            ),
            (
                format!("{{ {target}, \"occupied\": {{ \"1\": [\"X_Y\"] }} }}"),
                "X_Y",
            ),
            (
                format!("{{ {target}, \"occupied\": {{ \"1\": \"C_C\" }} }}"),
                "invalid type",
            ),
            (format!("{{ {target} }}"), "missing field `occupied`"),
            (
                format!("{{ {target}, \"occupied\": {{}}, \"extra\": 1 }}"),
                "unknown field",
            ),
            (
                r#"{ "target": { "center": [0, 0], "size": [1, 1, 1] }, "occupied": {} }"#.into(),
                "length 2",
            ),
            (
                r#"{ "target": { "center": [0, 0, 0], "size": [1, 0, 1] }, "occupied": {} }"#
                    .into(),
                "size",
            ),
        ];
        for (text, expected) in cases {
            let message = parse_occupancy(&text).expect_err(&text).to_string();
            assert!(message.contains(expected), "{text}: {message}");
            assert!(!message.contains('\n'), "{message}");
        }
    }
}
