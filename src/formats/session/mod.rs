//! Sessions: a folder with `session.toml` and its cloud file(s).
//!
//! ```toml
//! name = "fig8a-drag"
//! description = "..."
//! roi_frame = "base_link"     # a bag with TF: the frame the RoI is fixed to (REP 103)
//! gripper_frame = "tool0"     # a bag with TF: the gripper's frame, whose path is shown
//! [tags]                      # free keys: site, cultivar, setting, ...
//! cultivar = "Malling Centenary"
//! [cloud]
//! path = "cloud.pcd"          # relative to the session folder
//! topic = "/camera/points"    # MCAP only
//! frame = 0                   # MCAP only
//! [roi_from_camera]           # optional; none means the cloud is in the RoI frame
//! translation = [0.0, -0.3, 0.1]
//! rpy = [-1.5708, 0.0, 0.0]   # roll, pitch, yaw in radians
//! [roi_from_frame]            # optional, with TF: instead of reading roi_frame as REP 103
//! [params]                    # overrides of the defaults (the keys of `pushdrag params`)
//! t_h = 4
//! [[hsi_filter.rule]]         # optional; none means the default filter
//! [[targets]]
//! id = "1"
//! center = [0.0, 0.0, 0.0]
//! size = [0.03, 0.03, 0.04]
//! source = "manual"           # manual, detector, mcap, synthetic
//! [targets.outcome]           # optional, per stage and whole: success, failure, unknown
//! horizontal = "success"
//! [targets.occupied]          # optional: the occupied blocks per layer, instead of a cloud
//! 1 = ["L_F", "C_F"]
//! [[attempts]]                # a bag's pick attempts: a target at a frame, with the
//! frame = 42                  # frame's header stamp, each with its own [attempts.outcome]
//! stamp = 1718000000123456789
//! target = "1"
//! ```
//!
//! `[cloud]` may be left out when every target has `occupied` (labelled picks kept without
//! their clouds, as in a season's summary).
//!
//! Loading checks everything and names the file and the key at fault; saving edits the
//! document in place (unknown keys and comments survive) and replaces the file atomically.

mod attempts;
mod outcome;
mod reopen;

pub use attempts::{Attempt, Pick};
pub use outcome::{FieldChange, Outcome, OutcomeField, OutcomePatch, StageOutcome};

use super::{FileError, FileErrorKind};
use crate::model::{BlockName, Layer, ParamKey, ParamKind, ParamValue, Params, TargetBox};
use crate::perception::hsi::HsiFilter;
use crate::perception::pipeline::TargetSource;
use nalgebra::Isometry3;
use std::path::{Path, PathBuf};

pub const SESSION_FILE: &str = "session.toml";

/// A target of a session.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionTarget {
    pub id: String,
    pub target: TargetBox,
    pub source: String,
    pub outcome: Option<Outcome>,
    /// The occupied blocks, for a target recorded without a cloud (`[targets.occupied]`,
    /// layer numbers to block names, as in an occupancy file).
    pub occupied: Option<Vec<(Layer, BlockName)>>,
}

/// Where the session's cloud is.
#[derive(Clone, Debug, PartialEq)]
pub struct CloudSource {
    /// Absolute (resolved against the session folder).
    pub path: PathBuf,
    pub topic: Option<String>,
    pub frame: usize,
}

/// A loaded session.
#[derive(Clone, Debug)]
pub struct Session {
    pub folder: PathBuf,
    pub name: String,
    pub description: String,
    pub tags: Vec<(String, String)>,
    /// None for a session whose targets all carry their occupied blocks.
    pub cloud: Option<CloudSource>,
    pub roi_from_camera: Option<Isometry3<f64>>,
    /// The TF frame the RoI frame is fixed to (a bag with TF; default `base_link`).
    pub roi_frame: Option<String>,
    /// The RoI frame's transform from `roi_frame`, instead of reading it as REP 103.
    pub roi_from_frame: Option<Isometry3<f64>>,
    /// The gripper's TF frame in the session's bag: its path on `/tf` is the arm's executed
    /// path, shown beside the plan.
    pub gripper_frame: Option<String>,
    /// The defaults with the session's overrides applied.
    pub params: Params,
    pub hsi_filter: HsiFilter,
    pub targets: Vec<SessionTarget>,
    /// Pick attempts marked in the session's bag (`[[attempts]]`), each with its outcome.
    pub attempts: Vec<Attempt>,
    /// The document as read, for saving edits without losing anything.
    document: toml_edit::DocumentMut,
}

fn error(path: &Path, message: impl Into<String>) -> FileError {
    FileError::malformed(path, message)
}

/// A TF frame's name under `key` (a leading `/` dropped), when given.
fn tf_frame_of(
    root: &toml_edit::Table,
    key: &str,
    path: &Path,
) -> Result<Option<String>, FileError> {
    match root.get(key) {
        None => Ok(None),
        Some(item) => item
            .as_str()
            .filter(|frame| !frame.trim().is_empty())
            .map(|frame| Some(frame.trim_start_matches('/').to_owned()))
            .ok_or_else(|| error(path, format!("`{key}` must be a TF frame's name"))),
    }
}

fn string_of(item: Option<&toml_edit::Item>, key: &str, path: &Path) -> Result<String, FileError> {
    match item {
        None => Ok(String::new()),
        Some(item) => item
            .as_str()
            .map(str::to_owned)
            .ok_or_else(|| error(path, format!("`{key}` must be a string"))),
    }
}

fn numbers_of<const N: usize>(
    item: Option<&toml_edit::Item>,
    key: &str,
    path: &Path,
) -> Result<[f64; N], FileError> {
    let array = item
        .and_then(toml_edit::Item::as_array)
        .ok_or_else(|| error(path, format!("`{key}` must be an array of {N} numbers")))?;
    let values: Vec<f64> = array
        .iter()
        .map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
        .collect::<Option<_>>()
        .ok_or_else(|| error(path, format!("`{key}` must hold numbers only")))?;
    if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
        return Err(error(
            path,
            format!("`{key}` holds {bad}: every number must be finite"),
        ));
    }
    values
        .try_into()
        .map_err(|v: Vec<f64>| error(path, format!("`{key}` has {} numbers, not {N}", v.len())))
}

/// A `[key]` table of `translation` and `rpy` (roll, pitch, yaw in radians) as a transform.
fn pose_of(
    root: &toml_edit::Table,
    key: &str,
    file: &Path,
) -> Result<Option<Isometry3<f64>>, FileError> {
    let Some(item) = root.get(key) else {
        return Ok(None);
    };
    let table = item
        .as_table_like()
        .ok_or_else(|| error(file, format!("`{key}` must be a table")))?;
    let translation = numbers_of::<3>(
        table.get("translation"),
        &format!("{key}.translation"),
        file,
    )?;
    let [roll, pitch, yaw] = numbers_of::<3>(table.get("rpy"), &format!("{key}.rpy"), file)?;
    Ok(Some(crate::perception::extrinsics::roi_from_camera_pose(
        translation,
        roll,
        pitch,
        yaw,
    )))
}

impl Session {
    /// Loads `folder/session.toml` (or a `session.toml` path) and checks it.
    pub fn load(folder_or_file: &Path) -> Result<Session, FileError> {
        let file = if folder_or_file.is_dir() {
            folder_or_file.join(SESSION_FILE)
        } else {
            folder_or_file.to_owned()
        };
        let folder = file.parent().map(Path::to_owned).unwrap_or_default();
        let text = super::read_text(&file, 16 * 1024 * 1024)?;
        Session::parse(&file, &folder, &text)
    }

    fn parse(file: &Path, folder: &Path, text: &str) -> Result<Session, FileError> {
        let document: toml_edit::DocumentMut =
            text.parse().map_err(|e: toml_edit::TomlError| {
                let line = e
                    .span()
                    .map(|span| 1 + text[..span.start.min(text.len())].matches('\n').count());
                let message = e.message().trim().to_owned();
                error(
                    file,
                    match line {
                        Some(line) => format!("line {line}: {message}"),
                        None => message,
                    },
                )
            })?;
        let root = document.as_table();
        let name = string_of(root.get("name"), "name", file)?;
        if name.is_empty() {
            return Err(error(file, "`name` is missing"));
        }
        let description = string_of(root.get("description"), "description", file)?;
        let tags = match root.get("tags") {
            None => Vec::new(),
            Some(item) => item
                .as_table_like()
                .ok_or_else(|| error(file, "`tags` must be a table"))?
                .iter()
                .map(|(key, value)| {
                    value
                        .as_str()
                        .map(|v| (key.to_owned(), v.to_owned()))
                        .ok_or_else(|| error(file, format!("tags.{key} must be a string")))
                })
                .collect::<Result<_, _>>()?,
        };
        let cloud = match root.get("cloud") {
            None => None,
            Some(item) => Some(parse_cloud(item, folder, file)?),
        };
        let roi_from_camera = pose_of(root, "roi_from_camera", file)?;
        let roi_from_frame = pose_of(root, "roi_from_frame", file)?;
        let roi_frame = tf_frame_of(root, "roi_frame", file)?;
        let gripper_frame = tf_frame_of(root, "gripper_frame", file)?;
        let mut params = Params::default();
        if let Some(item) = root.get("params") {
            let table = item
                .as_table_like()
                .ok_or_else(|| error(file, "`params` must be a table"))?;
            for (name, item) in table.iter() {
                let key: ParamKey = name
                    .parse()
                    .map_err(|e| error(file, format!("params: {e}")))?;
                let value = item
                    .as_value()
                    .and_then(|value| param_value_of(value, key))
                    .ok_or_else(|| {
                        let text = item.as_value().map_or_else(
                            || "a table".to_owned(),
                            |v| v.clone().decorated("", "").to_string(),
                        );
                        error(file, format!("params: {}", key.spec().not_a_number(&text)))
                    })?;
                params
                    .set_value(key, value)
                    .map_err(|e| error(file, format!("params: {e}")))?;
            }
        }
        let hsi_filter = match root.get("hsi_filter") {
            None => HsiFilter::default(),
            Some(item) => {
                let text = item.to_string();
                let text = match item.as_table() {
                    Some(table) => {
                        let mut document = toml_edit::DocumentMut::new();
                        for (key, value) in table.iter() {
                            document.insert(key, value.clone());
                        }
                        document.to_string()
                    }
                    None => text,
                };
                HsiFilter::from_toml_str(&text).map_err(|e| {
                    FileError::caused_by(file, FileErrorKind::Malformed, "hsi_filter", e)
                })?
            }
        };
        let mut targets = Vec::new();
        if let Some(item) = root.get("targets") {
            let array = item
                .as_array_of_tables()
                .ok_or_else(|| error(file, "`targets` must be [[targets]] tables"))?;
            for (index, table) in array.iter().enumerate() {
                let key = |name: &str| format!("targets[{index}].{name}");
                let id = string_of(table.get("id"), &key("id"), file)?;
                if id.is_empty() {
                    return Err(error(file, format!("{} is missing", key("id"))));
                }
                if targets.iter().any(|t: &SessionTarget| t.id == id) {
                    return Err(error(file, format!("target id `{id}` is used twice")));
                }
                let center = numbers_of::<3>(table.get("center"), &key("center"), file)?;
                let size = numbers_of::<3>(table.get("size"), &key("size"), file)?;
                let target = TargetBox::new(center, size)
                    .map_err(|e| error(file, format!("target {id}: {e}")))?;
                let source = string_of(table.get("source"), &key("source"), file)?;
                let outcome = match table.get("outcome") {
                    None => None,
                    Some(item) => Some(outcome::parse_outcome(item, &id, file)?),
                };
                let occupied = match table.get("occupied") {
                    None => None,
                    Some(item) => Some(parse_occupied(item, &id, file)?),
                };
                targets.push(SessionTarget {
                    id,
                    target,
                    source,
                    outcome,
                    occupied,
                });
            }
        }
        let attempts = attempts::parse_attempts(root, file)?;
        let occupancy_only =
            !targets.is_empty() && targets.iter().all(|t: &SessionTarget| t.occupied.is_some());
        if cloud.is_none() && !occupancy_only {
            return Err(error(
                file,
                "`[cloud]` with a `path` is missing (only a session whose every target has \
                 `occupied` blocks may go without a cloud)",
            ));
        }
        Ok(Session {
            folder: folder.to_owned(),
            name,
            description,
            tags,
            cloud,
            roi_from_camera,
            roi_frame,
            roi_from_frame,
            gripper_frame,
            params,
            hsi_filter,
            targets,
            attempts,
            document,
        })
    }

    /// Where the frame's targets come from: the session's own (applied to every frame of a
    /// bag: the camera stands still during a pick), else the built-in detector.
    pub fn target_source(&self) -> TargetSource {
        if self.targets.is_empty() {
            TargetSource::Detector
        } else {
            TargetSource::Given(
                self.targets
                    .iter()
                    .map(|t| (t.id.clone(), t.target))
                    .collect(),
            )
        }
    }

    /// The session file's path.
    pub fn file(&self) -> PathBuf {
        self.folder.join(SESSION_FILE)
    }

    /// Records the parameters in the document's `[params]` table (saved by
    /// [`Session::save`]): the keys that differ from the defaults, comments kept; keys back at
    /// their default are removed.
    pub fn set_params(&mut self, params: &Params) -> Result<(), FileError> {
        let file = self.file();
        params
            .validate()
            .map_err(|e| error(&file, format!("params: {e}")))?;
        let defaults = Params::default();
        let entry = self
            .document
            .entry("params")
            .or_insert(toml_edit::Item::Table(toml_edit::Table::new()));
        let table = entry
            .as_table_like_mut()
            .ok_or_else(|| error(&file, "`params` must be a table"))?;
        for spec in crate::model::PARAM_SPECS {
            let (value, default) = (params.value(spec.key), defaults.value(spec.key));
            if value == default {
                table.remove(spec.name());
                continue;
            }
            let new_value = match value {
                crate::model::ParamValue::Count(count) => toml_edit::Value::from(i64::from(count)),
                crate::model::ParamValue::Positive(real) => toml_edit::Value::from(real),
            };
            set_keeping_decor(table, spec.name(), new_value);
        }
        self.params = params.clone();
        Ok(())
    }

    /// Records the HSI filter as the document's `[[hsi_filter.rule]]` tables (saved by
    /// [`Session::save`]).
    pub fn set_hsi_filter(&mut self, filter: &HsiFilter) -> Result<(), FileError> {
        let file = self.file();
        filter
            .validate()
            .map_err(|e| FileError::caused_by(&file, FileErrorKind::Malformed, "hsi_filter", e))?;
        let text = toml::to_string(filter)
            .map_err(|e| error(&file, format!("hsi_filter: cannot write: {e}")))?;
        let rules: toml_edit::DocumentMut = text
            .parse()
            .map_err(|e| error(&file, format!("hsi_filter: cannot write: {e}")))?;
        let mut table = toml_edit::Table::new();
        for (key, item) in rules.iter() {
            table.insert(key, item.clone());
        }
        self.document
            .insert("hsi_filter", toml_edit::Item::Table(table));
        self.hsi_filter = filter.clone();
        Ok(())
    }

    /// The document as it would be saved.
    pub fn to_toml_string(&self) -> String {
        self.document.to_string()
    }

    /// Writes the session file atomically: a temporary file beside it, synced, then renamed
    /// over it. A failure at any step leaves the old file as it was.
    pub fn save(&self) -> Result<(), FileError> {
        super::atomic::write_atomically(&self.file(), self.to_toml_string().as_bytes())
    }
}

/// The `[cloud]` table.
/// A TOML value as a parameter's value: an integer for a count (or a real), a float for a
/// real; whatever the source text's spelling (`1_000`, `5e-2`).
fn param_value_of(value: &toml_edit::Value, key: ParamKey) -> Option<ParamValue> {
    match (key.spec().kind, value) {
        (ParamKind::Count { .. }, toml_edit::Value::Integer(whole)) => {
            u32::try_from(*whole.value()).ok().map(ParamValue::Count)
        }
        (ParamKind::Positive { .. }, toml_edit::Value::Integer(whole)) => {
            Some(ParamValue::Positive(*whole.value() as f64))
        }
        (ParamKind::Positive { .. }, toml_edit::Value::Float(real)) => {
            Some(ParamValue::Positive(*real.value()))
        }
        _ => None,
    }
}

/// Sets `key` in a table, keeping the comments around a value that is already there.
pub(super) fn set_keeping_decor(
    table: &mut dyn toml_edit::TableLike,
    key: &str,
    value: toml_edit::Value,
) {
    match table.get_mut(key).and_then(toml_edit::Item::as_value_mut) {
        Some(existing) => {
            let decor = existing.decor().clone();
            *existing = value;
            *existing.decor_mut() = decor;
        }
        None => {
            table.insert(key, toml_edit::Item::Value(value));
        }
    }
}

fn parse_cloud(
    item: &toml_edit::Item,
    folder: &Path,
    file: &Path,
) -> Result<CloudSource, FileError> {
    let cloud_table = item
        .as_table_like()
        .ok_or_else(|| error(file, "`cloud` must be a table with a `path`"))?;
    let cloud_path = string_of(cloud_table.get("path"), "cloud.path", file)?;
    if cloud_path.is_empty() {
        return Err(error(file, "`cloud.path` is missing"));
    }
    let cloud_path = folder.join(cloud_path);
    super::refuse_special_file(&cloud_path)?;
    if !cloud_path.is_file() && !cloud_path.join("metadata.yaml").is_file() {
        return Err(error(
            file,
            format!("cloud.path: {} does not exist", cloud_path.display()),
        ));
    }
    let topic = match cloud_table.get("topic") {
        None => None,
        Some(item) => Some(string_of(Some(item), "cloud.topic", file)?),
    };
    let frame = match cloud_table.get("frame") {
        None => 0,
        Some(item) => item
            .as_integer()
            .filter(|&f| f >= 0)
            .ok_or_else(|| error(file, "`cloud.frame` must be a whole number >= 0"))?
            as usize,
    };
    Ok(CloudSource {
        path: cloud_path,
        topic,
        frame,
    })
}

/// A target's `occupied` table: layer numbers to block names, as in an occupancy file.
fn parse_occupied(
    item: &toml_edit::Item,
    id: &str,
    file: &Path,
) -> Result<Vec<(Layer, BlockName)>, FileError> {
    let table = item
        .as_table_like()
        .ok_or_else(|| error(file, format!("target {id}: `occupied` must be a table")))?;
    let mut occupied = Vec::new();
    for (key, value) in table.iter() {
        let layer = key
            .parse::<u8>()
            .ok()
            .and_then(Layer::from_number)
            .ok_or_else(|| {
                error(
                    file,
                    format!("target {id}: occupied: layer `{key}` is not one of 1, 2, 3, 4"),
                )
            })?;
        let names = value.as_array().ok_or_else(|| {
            error(
                file,
                format!("target {id}: occupied.{key} must be an array of block names"),
            )
        })?;
        for name in names.iter() {
            let block = name
                .as_str()
                .ok_or_else(|| error(file, format!("target {id}: occupied.{key}: not a name")))?
                .parse::<BlockName>()
                .map_err(|e| error(file, format!("target {id}: occupied.{key}: {e}")))?;
            if !occupied.contains(&(layer, block)) {
                occupied.push((layer, block));
            }
        }
    }
    Ok(occupied)
}

#[cfg(test)]
mod tests;
