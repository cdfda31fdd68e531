//! Planning one frame of an opened input, the use case `plan`, `record` and the app share:
//! the frame's targets (the input's own, or boxes given for it), their check against the
//! cloud, the filter, the counts, the plans and contacts, the ids asked for, and each
//! decision's robustness when asked.

use super::{Input, InputFrame, check_filter_kept, check_targets};
use crate::formats::FileError;
use crate::model::{Params, TargetBox};
use crate::perception::hsi::HsiFilter;
use crate::perception::pipeline::{FrameAnalysis, PlannedTarget, TargetSource};
use crate::perception::robustness::{ErrorModel, Robustness, robustness};
use std::path::Path;
use std::sync::Arc;

/// Which targets a frame is planned for.
#[derive(Clone, Debug, PartialEq)]
pub enum TargetChoice {
    /// The input's own (see [`super::TargetRule`]): a session's, else the frame's
    /// detections, else the built-in detector.
    OfInput,
    /// Boxes given for the frame (`--target` on a cloud or bag), else, when there are none,
    /// the frame's detections; never the detector.
    Given(Vec<(String, TargetBox)>),
}

/// The perturbed samples each decision's robustness is worked out over, and their seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RobustnessRequest {
    pub samples: usize,
    pub seed: u64,
}

/// What to plan: a frame of an input, for which targets, with which filter and parameters.
pub struct PlanRequest<'a> {
    pub input: &'a Input,
    pub frame: usize,
    pub targets: TargetChoice,
    /// The HSI filter; `None`: every point counts (a cloud or bag opened alone).
    pub hsi_filter: Option<&'a HsiFilter>,
    pub params: &'a Params,
    /// The target ids to keep, in the input's order (empty: all); an id not planned is
    /// refused.
    pub keep: &'a [String],
    /// Refuse given targets outside the frame's cloud (a box typed in the wrong frame). A
    /// cloud file's boxes are planned as typed, even where the cloud has no point.
    pub check_targets: bool,
    /// Refuse a frame the filter keeps no finite point of (the command line does; the app
    /// shows the empty frame while its filter is tuned).
    pub require_kept: bool,
    pub robustness: Option<RobustnessRequest>,
}

/// A planned frame: the frame, its analysis (only the targets asked for), and each kept
/// target's robustness when asked.
pub struct PlannedFrame {
    pub frame: Arc<InputFrame>,
    pub analysis: FrameAnalysis,
    /// Per target of `analysis.targets`, its robustness (all `None` unless asked).
    pub robustness: Vec<Option<Robustness>>,
}

/// Plans frame `request.frame` of `request.input`: its targets checked to lie within its
/// cloud, filtered, counted and planned with their contacts; the targets not asked for left
/// out. The error names the file at fault: the session's (a recording's own path), else the
/// cloud's or bag's.
pub fn plan_frame(request: &PlanRequest<'_>) -> Result<PlannedFrame, FileError> {
    let input = request.input;
    let frame = input.frame(request.frame)?;
    let detections_only =
        matches!(&request.targets, TargetChoice::Given(boxes) if boxes.is_empty());
    let source = match &request.targets {
        TargetChoice::OfInput => input.target_source(&frame),
        TargetChoice::Given(boxes) if boxes.is_empty() => {
            TargetSource::Given(frame.detections.clone())
        }
        TargetChoice::Given(boxes) => TargetSource::Given(boxes.clone()),
    };
    let every_point = HsiFilter { rules: Vec::new() };
    let hsi_filter = request.hsi_filter.unwrap_or(&every_point);
    let targets_file = input.targets_file();
    let mut analysis = analyse_frame(&FrameRequest {
        frame: &frame,
        source,
        // Boxes typed for the frame and an input's own targets are checked; the frame's
        // detections are planned wherever the detector put them.
        targets_file: (request.check_targets && !detections_only).then_some(targets_file.as_path()),
        hsi_filter,
        params: request.params,
    })?;
    if request.require_kept {
        check_filter_kept(&input.source_file(), &analysis)?;
    }
    analysis.targets = keep_targets(
        std::mem::take(&mut analysis.targets),
        request.keep,
        &input.source_file(),
    )?;
    let robustness = match request.robustness {
        Some(asked) => analysis
            .targets
            .iter()
            .map(|(_, planned)| {
                Some(robustness_of(
                    analysis.kept_positions(),
                    planned,
                    request.params,
                    asked,
                ))
            })
            .collect(),
        None => vec![None; analysis.targets.len()],
    };
    Ok(PlannedFrame {
        frame,
        analysis,
        robustness,
    })
}

/// One frame already decoded, to be planned for `source`'s targets: what the app's
/// frame-by-frame jobs (another frame of a bag, every frame of a bag) hand to
/// [`analyse_frame`], the part of [`plan_frame`] they share.
pub struct FrameRequest<'a> {
    pub frame: &'a InputFrame,
    pub source: TargetSource,
    /// Given targets are checked to lie within the frame's cloud, refused against this file
    /// (the session's, else the cloud's or bag's); `None`: planned as given.
    pub targets_file: Option<&'a Path>,
    pub hsi_filter: &'a HsiFilter,
    pub params: &'a Params,
}

/// The frame's targets checked (when asked), its cloud filtered, counted and planned with
/// contacts.
pub fn analyse_frame(request: &FrameRequest<'_>) -> Result<FrameAnalysis, FileError> {
    if let Some(file) = request.targets_file {
        check_targets(file, &request.frame.cloud_in_roi, &request.source)?;
    }
    Ok(FrameAnalysis::new(
        request.frame.cloud_in_roi.clone(),
        request.hsi_filter,
        request.source.clone(),
        request.params,
    ))
}

/// The planned targets whose ids `keep` names, in their order (all when it is empty); an id
/// no target has is refused, against `file`.
pub fn keep_targets(
    planned: Vec<(String, PlannedTarget)>,
    keep: &[String],
    file: &Path,
) -> Result<Vec<(String, PlannedTarget)>, FileError> {
    if let Some(missing) = keep
        .iter()
        .find(|wanted| !planned.iter().any(|(id, _)| id == *wanted))
    {
        return Err(FileError::new(file, format!("no target `{missing}`")));
    }
    Ok(planned
        .into_iter()
        .filter(|(id, _)| keep.is_empty() || keep.contains(id))
        .collect())
}

/// One target's decisions over perturbed copies of its box, counted on `points_in_roi` (what
/// its blocks count), under the default error model.
pub fn robustness_of(
    points_in_roi: &[[f32; 3]],
    planned: &PlannedTarget,
    params: &Params,
    asked: RobustnessRequest,
) -> Robustness {
    robustness(
        points_in_roi,
        &planned.roi.target,
        &planned.counts,
        params,
        &ErrorModel::default(),
        asked.samples,
        asked.seed,
    )
}
