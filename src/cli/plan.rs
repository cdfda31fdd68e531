//! `pushdrag plan`: dispatch to the input's plan ([`pushdrag::input::plan_frame`] for a
//! session, cloud or bag; the occupied blocks for an occupancy file or a session kept without a
//! cloud), then its report as text or JSON.

use super::input_args::{InputChoice, InputSettings};
use super::{CliError, PlanArgs, effective_params, report, session_params};
use pushdrag::formats::FileError;
use pushdrag::formats::occupancy::read_occupancy;
use pushdrag::formats::session::Session;
use pushdrag::input::{
    InputKind, PlanRequest, PlannedFrame, RobustnessRequest, TargetChoice, keep_targets,
    occupancy_file_targets, occupancy_targets, open_detected, plan_frame,
};
use pushdrag::model::Params;
use pushdrag::perception::pipeline::PlannedTarget;
use pushdrag::perception::robustness::Robustness;
use std::path::Path;

/// Planned targets with their ids, and each one's robustness when asked.
pub(super) struct Planned {
    pub targets: Vec<(String, PlannedTarget)>,
    pub robustness: Vec<Option<Robustness>>,
}

impl From<PlannedFrame> for Planned {
    fn from(planned: PlannedFrame) -> Planned {
        Planned {
            targets: planned.analysis.targets,
            robustness: planned.robustness,
        }
    }
}

impl Planned {
    fn without_robustness(targets: Vec<(String, PlannedTarget)>) -> Planned {
        let robustness = vec![None; targets.len()];
        Planned {
            targets,
            robustness,
        }
    }

    /// Each target's JSON report, with what `more` adds, then its robustness when asked.
    pub fn reports(
        &self,
        params: &Params,
        more: &dyn Fn(&mut serde_json::Value, &PlannedTarget),
    ) -> Vec<serde_json::Value> {
        self.targets
            .iter()
            .zip(&self.robustness)
            .map(|((id, planned), robustness)| {
                let mut value = report(planned, params).to_json_value_with_id(id);
                more(&mut value, planned);
                if let Some(found) = robustness {
                    value["robustness"] = super::robustness::robustness_json(found);
                }
                value
            })
            .collect()
    }
}

pub fn plan_command(args: &PlanArgs) -> Result<String, CliError> {
    let settings = args.input.settings()?;
    match &settings.input {
        InputChoice::Session { path, kind } => plan_session(args, &settings, path, kind),
        InputChoice::Occupancy(path) => {
            let params = effective_params(&args.params)?;
            if args.frame_out.is_some() {
                return Err(frame_out_needs_bag());
            }
            if args.robustness.is_some() {
                return Err(CliError::Text(
                    "--robustness needs a cloud: an occupancy file has its blocks only".to_owned(),
                ));
            }
            let occupancy = read_occupancy(path)?;
            let planned = occupancy_file_targets(&occupancy, &params);
            Ok(cloud_output(
                args,
                &Planned::without_robustness(planned),
                &params,
            ))
        }
        InputChoice::Cloud { path, kind } => {
            let params = effective_params(&args.params)?;
            let is_bag = matches!(kind, InputKind::Bag(_));
            if !is_bag && args.frame_out.is_some() {
                return Err(frame_out_needs_bag());
            }
            if !is_bag && settings.boxes.is_empty() {
                return Err(CliError::Target {
                    text: String::new(),
                    message: "--cloud needs at least one --target CX,CY,CZ,SX,SY,SZ".to_owned(),
                });
            }
            let input = open_detected(path, kind.clone(), &settings.options)?;
            // A cloud file has one frame; `--frame` counts a bag's.
            let frame = if is_bag { args.frame } else { 0 };
            if frame >= input.frames.len() {
                return Err(FileError::new(
                    path,
                    format!("no frame {frame} (the bag has {})", input.frames.len()),
                )
                .into());
            }
            let planned = plan_frame(&PlanRequest {
                input: &input,
                frame,
                targets: TargetChoice::Given(settings.boxes.clone()),
                hsi_filter: None,
                params: &params,
                keep: &[],
                // A bag's boxes are checked as a session's are; a cloud file's planned as typed.
                check_targets: is_bag,
                require_kept: false,
                robustness: robustness_request(args),
            })?;
            if is_bag {
                super::plan_bag::plan_bag(args, &input, planned, &params, false, None)
            } else {
                Ok(cloud_output(args, &planned.into(), &params))
            }
        }
    }
}

fn frame_out_needs_bag() -> CliError {
    CliError::Text("--frame-out needs a robot's bag with TF given with --cloud".to_owned())
}

fn robustness_request(args: &PlanArgs) -> Option<RobustnessRequest> {
    args.robustness.map(|samples| RobustnessRequest {
        samples,
        seed: args.seed,
    })
}

/// The plan of a cloud file's or an occupancy file's targets: one target's report alone, else
/// each numbered.
fn cloud_output(args: &PlanArgs, planned: &Planned, params: &Params) -> String {
    if let [(_, only)] = &planned.targets[..] {
        if args.json {
            let mut text = match args.robustness {
                // `--robustness` needs `--json`.
                Some(_) => planned
                    .reports(params, &|_, _| {})
                    .first()
                    .map(|value| serde_json::to_string_pretty(value).unwrap_or_default())
                    .unwrap_or_default(),
                None => return report(only, params).to_json(),
            };
            text.push('\n');
            return text;
        }
        return report(only, params).to_text();
    }
    if args.json {
        let targets = planned.reports(params, &|_, _| {});
        let mut text = serde_json::to_string_pretty(&serde_json::json!({ "targets": targets }))
            .unwrap_or_default();
        text.push('\n');
        return text;
    }
    planned
        .targets
        .iter()
        .map(|(id, entry)| format!("== target {id}\n{}", report(entry, params).to_text()))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Plans a session: its cloud (frame and topic for a bag), in the RoI frame through its
/// extrinsics, filtered by its HSI filter, then its targets (or those named by --target).
fn plan_session(
    args: &PlanArgs,
    settings: &InputSettings,
    session_path: &Path,
    kind: &InputKind,
) -> Result<String, CliError> {
    // A recording reopens as the session it was made from, its one frame already placed.
    let recorded = match kind {
        InputKind::Recording => Some(pushdrag::input::recording::open_recorded_session(
            session_path,
        )?),
        _ => None,
    };
    let session = match recorded.as_ref().and_then(|input| input.session.clone()) {
        Some(session) => session,
        None => Session::load(session_path)?,
    };
    let session_file = match &recorded {
        Some(_) => session_path.to_owned(),
        None => session.file(),
    };
    let params = session_params(&session, &args.params)?;
    // The session's cloud or bag, opened once: for its plan and its notes.
    let opened = match (&recorded, &session.cloud) {
        (None, Some(_)) => Some(pushdrag::input::session_input(session.clone())?),
        _ => None,
    };
    let notes = match opened.as_ref() {
        Some(input) => pushdrag::input::attempts::session_plan_notes(input)?,
        None => Vec::new(),
    };
    let planned = match recorded.as_ref().or(opened.as_ref()) {
        Some(input) => Planned::from(plan_frame(&PlanRequest {
            input,
            frame: input.default_frame,
            targets: TargetChoice::OfInput,
            hsi_filter: Some(&session.hsi_filter),
            params: &params,
            keep: &settings.keep,
            check_targets: true,
            require_kept: true,
            robustness: robustness_request(args),
        })?),
        None if args.robustness.is_some() => {
            return Err(FileError::new(
                &session_file,
                "--robustness needs a cloud: the session's targets carry their blocks only",
            )
            .into());
        }
        None => Planned::without_robustness(keep_targets(
            occupancy_targets(&session, &params),
            &settings.keep,
            &session_file,
        )?),
    };
    if args.json {
        let targets = planned.reports(&params, &|_, _| {});
        let mut text = serde_json::to_string_pretty(
            &serde_json::json!({ "session": session.name, "notes": notes, "targets": targets }),
        )
        .unwrap_or_default();
        text.push('\n');
        return Ok(text);
    }
    let mut text = format!("session {}: {}\n", session.name, session.description);
    for note in &notes {
        text.push_str(&format!("note: {note}\n"));
    }
    for (id, target) in &planned.targets {
        text.push_str(&format!(
            "\n== target {id}\n{}",
            report(target, &params).to_text()
        ));
    }
    Ok(text)
}
