//! `pushdrag label`: outcome labels from a script or a CSV, saved safely beside other writers.

use super::CliError;
use clap::Args;
use pushdrag::formats::session::{OutcomeField, OutcomePatch};
use pushdrag::store::labels::{LabelRequest, Labelled, label_session, parse_label_csv};
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("which").required(true).args(["target", "csv"])))]
pub struct LabelArgs {
    /// The session folder (or its session.toml).
    #[arg(value_name = "SESSION")]
    pub session: PathBuf,
    /// The target to label; only the fields given change.
    #[arg(long, value_name = "ID")]
    pub target: Option<String>,
    /// Stage 1 (horizontal push): success, failure or unknown.
    #[arg(long, value_name = "S", requires = "target")]
    pub horizontal: Option<String>,
    /// Stage 2 (vertical rise).
    #[arg(long, value_name = "S", requires = "target")]
    pub vertical: Option<String>,
    /// Stage 3 (drag and push back).
    #[arg(long, value_name = "S", requires = "target")]
    pub drag: Option<String>,
    /// The whole pick.
    #[arg(long, value_name = "S", requires = "target")]
    pub whole: Option<String>,
    /// A short failure-cause tag for grouping (stem, leaf-captured, ...).
    #[arg(long, value_name = "T", requires = "target")]
    pub cause_tag: Option<String>,
    /// What went wrong, in words.
    #[arg(long, value_name = "TEXT", requires = "target")]
    pub cause: Option<String>,
    #[arg(long, value_name = "TEXT", requires = "target")]
    pub note: Option<String>,
    /// A CSV of labels: header `target,horizontal,vertical,drag,whole,cause_tag,cause,note`
    /// (any order, any subset but target; an empty cell leaves a field as it is).
    #[arg(long, value_name = "FILE", conflicts_with = "target")]
    pub csv: Option<PathBuf>,
    /// Who labels (default: the user).
    #[arg(long, value_name = "NAME")]
    pub by: Option<String>,
}

/// Labels the session and says what changed, a line a target.
pub fn label_command(args: &LabelArgs) -> Result<String, CliError> {
    let requests = match (&args.target, &args.csv) {
        (_, Some(csv)) => {
            let text = pushdrag::formats::read_text(csv, 64 * 1024 * 1024)?;
            parse_label_csv(csv, &text)?
        }
        (Some(target), None) => vec![request_from_flags(target, args)?],
        // clap requires one of the two.
        (None, None) => Vec::new(),
    };
    let by = args
        .by
        .clone()
        .unwrap_or_else(pushdrag::store::current_user);
    let at = pushdrag::store::now_rfc3339();
    let (session, labelled) = label_session(&args.session, &requests, &by, &at)?;
    Ok(describe(&session.name, &labelled, &by, &at))
}

fn request_from_flags(target: &str, args: &LabelArgs) -> Result<LabelRequest, CliError> {
    let mut patch = OutcomePatch::default();
    let fields = [
        (OutcomeField::Horizontal, &args.horizontal),
        (OutcomeField::Vertical, &args.vertical),
        (OutcomeField::Drag, &args.drag),
        (OutcomeField::Whole, &args.whole),
        (OutcomeField::CauseTag, &args.cause_tag),
        (OutcomeField::Cause, &args.cause),
        (OutcomeField::Note, &args.note),
    ];
    for (field, value) in fields {
        if let Some(value) = value {
            patch.set(field, value).map_err(|message| {
                CliError::Text(format!("--{}: {message}", field.key().replace('_', "-")))
            })?;
        }
    }
    Ok(LabelRequest {
        target: target.to_owned(),
        patch,
        origin: None,
    })
}

fn describe(session: &str, labelled: &[Labelled], by: &str, at: &str) -> String {
    let mut text = String::new();
    let changed = labelled.iter().filter(|l| !l.changes.is_empty()).count();
    for entry in labelled {
        if entry.changes.is_empty() {
            let _ = writeln!(text, "target {}: unchanged", entry.target);
            continue;
        }
        let changes: Vec<String> = entry
            .changes
            .iter()
            .map(|c| format!("{} {:?} -> {:?}", c.field, c.before, c.after))
            .collect();
        let _ = writeln!(text, "target {}: {}", entry.target, changes.join(", "));
    }
    let _ = writeln!(
        text,
        "session {session}: {changed} of {} target{} labelled by {by} at {at}",
        labelled.len(),
        if labelled.len() == 1 { "" } else { "s" }
    );
    text
}
