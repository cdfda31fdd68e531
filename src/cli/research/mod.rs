//! `pushdrag report`, `whatif` and `sweep`: success tables, what-if replays and parameter
//! sweeps over folders of sessions (searched recursively), with a progress bar on a terminal
//! and a clean stop on Ctrl-C (the partial result is marked as such).

mod orphans;
mod sweep;

pub use sweep::sweep_command;

use super::CliError;
use clap::Args;
use pushdrag::formats::FileError;
use pushdrag::formats::session::StageOutcome;
use pushdrag::model::{ParamKey, Params};
use pushdrag::planner::{Stage, Strategy};
use pushdrag::research::season::{find_sessions, read_season};
use pushdrag::research::{
    self, Change, Column, GroupBy, GroupRow, StudyTarget, SweepRow, Tally, stage_outcome,
};
use std::fmt::Write;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Where the sessions are.
#[derive(Debug, Clone, Args)]
pub struct SessionFolders {
    /// Folders to search for sessions (recursively), or session folders.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
}

/// Chart files a research command may also write.
#[derive(Debug, Clone, Default, Args)]
pub struct ChartFiles {
    /// Also write the result as Rerun charts (a bar chart for report, line plots for sweep).
    #[cfg(feature = "record")]
    #[arg(long, value_name = "OUT.rrd")]
    pub rrd: Option<PathBuf>,
    /// Also draw the result as a PNG chart (bars for report, lines for sweep).
    #[arg(long, value_name = "OUT.png")]
    pub png: Option<PathBuf>,
    /// Draw the chart as an SVG file too (vector, text as text: for a paper).
    #[arg(long, value_name = "OUT.svg")]
    pub svg: Option<PathBuf>,
}

impl ChartFiles {
    /// The PNG and SVG files asked for, each with its format.
    fn files(&self) -> Vec<(&PathBuf, pushdrag::research::charts::ChartFormat)> {
        use pushdrag::research::charts::ChartFormat;
        [(&self.png, ChartFormat::Png), (&self.svg, ChartFormat::Svg)]
            .into_iter()
            .filter_map(|(path, format)| path.as_ref().map(|path| (path, format)))
            .collect()
    }
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    #[command(flatten)]
    pub folders: SessionFolders,
    /// Group by these session tags' values (e.g. cultivar, setting), `cause` being the
    /// outcome's failure-cause tag; several keys, comma-separated or repeated, group by
    /// their combinations.
    #[arg(long, value_name = "KEY[,KEY]", value_delimiter = ',')]
    pub by: Vec<String>,
    /// Print JSON (docs/method.md section 11).
    #[arg(long, conflicts_with = "csv")]
    pub json: bool,
    /// Print CSV: one line per group and stage.
    #[arg(long)]
    pub csv: bool,
    #[command(flatten)]
    pub charts: ChartFiles,
}

#[derive(Debug, Args)]
pub struct WhatIfArgs {
    #[command(flatten)]
    pub folders: SessionFolders,
    /// The change, on top of each session's parameters (repeatable), e.g. --set t_h=3.
    #[arg(long = "set", value_name = "KEY=VALUE", required = true)]
    pub overrides: Vec<String>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub folders: SessionFolders,
    /// The parameter and its values: KEY=FROM..TO[:STEP], e.g. t_h=0..8.
    #[arg(long, value_name = "KEY=FROM..TO[:STEP]")]
    pub param: String,
    /// Print CSV.
    #[arg(long)]
    pub csv: bool,
    #[command(flatten)]
    pub charts: ChartFiles,
}

/// A long run's progress: a bar on a terminal, nothing otherwise; and whether Ctrl-C asked
/// to stop.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    stop: Arc<AtomicBool>,
}

impl Progress {
    fn new(total: usize, what: &str) -> Progress {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        // A second handler cannot be installed (a second run in one process): then Ctrl-C
        // keeps its default meaning.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{msg} {bar:40} {pos}/{len} sessions, {eta} left",
            ) {
                bar.set_style(style);
            }
            bar.set_message(what.to_owned());
            bar
        });
        Progress { bar, stop }
    }

    fn tick(&self) {
        if let Some(bar) = &self.bar {
            bar.inc(1);
        }
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Sessions read of sessions found, when a run was stopped early.
type Partial = Option<(usize, usize)>;

/// The targets of every session under the folders; a session with a cloud is analysed with
/// its own parameters. Stops early on Ctrl-C: then the second value says how many sessions
/// of how many were read.
fn load_targets(dirs: &[PathBuf], what: &str) -> Result<(Vec<StudyTarget>, Partial), CliError> {
    let (targets, _, partial) = load_targets_recounted(dirs, what, None)?;
    Ok((targets, partial))
}

/// [`load_targets`] with the pick attempts no frame of their bag has.
fn load_report_targets(dirs: &[PathBuf]) -> Result<orphans::Loaded, CliError> {
    let season = read_found_season(dirs, "report", None)?;
    let partial = (season.read < season.total).then_some((season.read, season.total));
    Ok(orphans::Loaded {
        targets: season.targets,
        orphans: season.orphans,
        partial,
    })
}

/// [`load_targets`]; with `recount` (a geometry change), each cloud session's kept points
/// are also recounted under its parameters so changed, and the decisions that change are
/// collected in the same pass: every cloud is read once, and Ctrl-C stops the whole pass.
fn load_targets_recounted(
    dirs: &[PathBuf],
    what: &str,
    recount: Option<&dyn Fn(&mut Params)>,
) -> Result<(Vec<StudyTarget>, Vec<Change>, Partial), CliError> {
    let season = read_found_season(dirs, what, recount)?;
    let partial = (season.read < season.total).then_some((season.read, season.total));
    Ok((season.targets, season.changes, partial))
}

/// Every session under the folders read, with a progress bar that Ctrl-C stops.
fn read_found_season(
    dirs: &[PathBuf],
    what: &str,
    recount: Option<&dyn Fn(&mut Params)>,
) -> Result<pushdrag::research::season::Season, CliError> {
    let folders = find_sessions(dirs)?;
    if folders.is_empty() {
        return Err(FileError::new(
            dirs.first().map_or(Path::new("."), PathBuf::as_path),
            "no session.toml found",
        )
        .into());
    }
    let progress = Progress::new(folders.len(), what);
    let season = read_season(&folders, recount, &|| progress.stopped(), &|| {
        progress.tick()
    });
    progress.finish();
    Ok(season?)
}

fn partial_note(partial: Partial) -> String {
    match partial {
        Some((read, total)) => {
            format!("PARTIAL: interrupted (Ctrl-C) after {read} of {total} sessions\n")
        }
        None => String::new(),
    }
}

fn percent(value: Option<f64>) -> String {
    value.map_or_else(|| "-".to_owned(), |v| format!("{:.1}%", v * 100.0))
}

fn interval(tally: &Tally) -> String {
    tally.ci95().map_or_else(
        || "-".to_owned(),
        |[low, high]| format!("[{:.1}%, {:.1}%]", low * 100.0, high * 100.0),
    )
}

fn tally_json(tally: &Tally) -> serde_json::Value {
    serde_json::json!({
        "attempts": tally.attempts,
        "successes": tally.successes,
        "rate": tally.rate(),
        "ci95": tally.ci95(),
    })
}

/// `pushdrag report`.
pub fn report_command(args: &ReportArgs) -> Result<String, CliError> {
    let orphans::Loaded {
        targets,
        orphans,
        partial,
    } = load_report_targets(&args.folders.dirs)?;
    let by: Vec<GroupBy> = args.by.iter().map(|key| GroupBy::parse(key)).collect();
    let rows = research::success_table(&targets, &by);
    #[cfg(feature = "record")]
    if let Some(path) = &args.charts.rrd {
        pushdrag::record::charts::write_report_chart(path, &rows)?;
    }
    for (path, format) in args.charts.files() {
        pushdrag::research::charts::write_report_chart(path, format, &rows)?;
    }
    if args.json {
        let groups: Vec<serde_json::Value> = rows
            .iter()
            .map(|row| {
                let mut stages = serde_json::Map::new();
                for (name, tally) in Column::ALL.map(Column::key).iter().zip(&row.stages) {
                    stages.insert((*name).to_owned(), tally_json(tally));
                }
                serde_json::json!({
                    "tag": row.tag,
                    "stages": stages,
                    "without_obstacles": row.without_obstacles,
                })
            })
            .collect();
        let attempts = targets.iter().filter(|t| t.attempt_frame.is_some()).count();
        let mut document = serde_json::json!({
            "groups": groups,
            "targets": targets.len(),
            "bag_attempts": attempts,
            "orphaned_attempts": orphans::orphans_json(&orphans),
        });
        if !by.is_empty() {
            // A group's `tag` is its keys' values joined by ` / `, in this order.
            document["by"] = serde_json::json!(by.iter().map(GroupBy::name).collect::<Vec<_>>());
        }
        if let Some((read, total)) = partial {
            document["partial"] = serde_json::json!({ "sessions_read": read, "sessions": total });
        }
        let mut text = serde_json::to_string_pretty(&document).unwrap_or_default();
        text.push('\n');
        return Ok(text);
    }
    if args.csv {
        let mut text = String::from("tag,stage,attempts,successes,rate,ci95_low,ci95_high\n");
        for row in &rows {
            for (name, tally) in Column::ALL.map(Column::key).iter().zip(&row.stages) {
                let [low, high] = tally
                    .ci95()
                    .map_or([String::new(), String::new()], |[l, h]| {
                        [format!("{l:.4}"), format!("{h:.4}")]
                    });
                let rate = tally.rate().map_or(String::new(), |r| format!("{r:.4}"));
                let _ = writeln!(
                    text,
                    "{},{name},{},{},{rate},{low},{high}",
                    csv_field(&row.tag),
                    tally.attempts,
                    tally.successes
                );
            }
        }
        if partial.is_some() {
            text.push_str(&format!("# {}", partial_note(partial)));
        }
        for orphan in &orphans {
            text.push_str(&format!("# {}\n", orphans::orphan_line(orphan)));
        }
        return Ok(text);
    }
    let mut text = report_text(&rows, &by, &targets, partial);
    text.push_str(&orphans::orphans_text(&orphans));
    Ok(text)
}

/// The `--by` keys as written (`cultivar, setting`).
fn key_names(by: &[GroupBy]) -> String {
    by.iter().map(GroupBy::name).collect::<Vec<_>>().join(", ")
}

fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

fn report_text(
    rows: &[GroupRow],
    by: &[GroupBy],
    targets: &[StudyTarget],
    partial: Partial,
) -> String {
    let attempts = targets.iter().filter(|t| t.attempt_frame.is_some()).count();
    let targets = match attempts {
        0 => format!("{} targets", targets.len()),
        _ => format!(
            "{} targets, {attempts} of them pick attempts in bags",
            targets.len()
        ),
    };
    let labelled: u64 = rows
        .iter()
        .map(|r| r.stages[3].attempts + r.without_obstacles)
        .sum();
    let mut text = partial_note(partial);
    let _ = writeln!(
        text,
        "success rates over {targets} ({} group{}{}); attempts count labelled targets \
         with obstacles in the stage's layers; 95% Wilson intervals",
        rows.len(),
        if rows.len() == 1 { "" } else { "s" },
        if by.is_empty() {
            String::new()
        } else {
            format!(" by {}", key_names(by))
        }
    );
    if rows.is_empty()
        || labelled == 0
            && rows
                .iter()
                .all(|r| r.stages.iter().all(|t| t.attempts == 0))
    {
        text.push_str("no labelled target with obstacles\n");
    }
    for row in rows {
        let _ = writeln!(
            text,
            "\n{}{} ({} labelled without any obstacle, left out)",
            if by.is_empty() {
                String::new()
            } else {
                format!("{} = ", key_names(by))
            },
            row.tag,
            row.without_obstacles
        );
        let _ = writeln!(
            text,
            "  {:<30} {:>8} {:>9} {:>7}  95% interval",
            "stage", "attempts", "successes", "rate"
        );
        for (title, tally) in Column::ALL.map(Column::title).iter().zip(&row.stages) {
            let _ = writeln!(
                text,
                "  {title:<30} {:>8} {:>9} {:>7}  {}",
                tally.attempts,
                tally.successes,
                percent(tally.rate()),
                interval(tally)
            );
        }
    }
    text
}

/// `pushdrag whatif`.
pub fn whatif_command(args: &WhatIfArgs) -> Result<String, CliError> {
    // Check the change once against the defaults, for a clear error before any work.
    let mut check = Params::default();
    for assignment in &args.overrides {
        check
            .apply_override(assignment)
            .map_err(|error| CliError::Override {
                assignment: assignment.clone(),
                error,
            })?;
    }
    let apply = |params: &mut Params| {
        for assignment in &args.overrides {
            // Valid on the defaults, so valid on any valid parameters.
            params.apply_override(assignment).ok();
        }
    };
    // A change of the blocks' geometry needs the clouds recounted, in the loading pass.
    let moves_blocks = args.overrides.iter().any(|assignment| {
        assignment
            .split_once('=')
            .and_then(|(key, _)| ParamKey::from_name(key.trim()))
            .is_some_and(|key| key.spec().group == pushdrag::model::ParamGroup::Geometry)
    });
    let (targets, recounted, partial) = load_targets_recounted(
        &args.folders.dirs,
        "whatif",
        moves_blocks.then_some(&apply as &dyn Fn(&mut Params)),
    )?;
    let changes = if moves_blocks {
        recounted
    } else {
        research::what_if(&targets, apply)
    };
    let change_text = change_description(&targets, &args.overrides);
    if args.json {
        let list: Vec<serde_json::Value> = changes
            .iter()
            .map(|change| {
                let mut stages = serde_json::Map::new();
                for (stage, (old, new)) in Stage::ALL.iter().zip(&change.stages) {
                    stages.insert(
                        stage.as_str().to_owned(),
                        serde_json::json!({
                            "old": old.as_str(),
                            "new": new.as_str(),
                            "changed": old != new,
                        }),
                    );
                }
                serde_json::json!({
                    "session": change.session,
                    "target": change.id,
                    "stages": stages,
                    "outcome": change.outcome.as_ref().map(|o| serde_json::json!({
                        "horizontal": o.horizontal.as_str(),
                        "vertical": o.vertical.as_str(),
                        "drag": o.drag.as_str(),
                        "whole": o.whole.as_str(),
                    })),
                })
            })
            .collect();
        let mut document = serde_json::json!({
            "set": args.overrides,
            "targets": targets.len(),
            "changes": list,
        });
        if let Some((read, total)) = partial {
            document["partial"] = serde_json::json!({ "sessions_read": read, "sessions": total });
        }
        let mut text = serde_json::to_string_pretty(&document).unwrap_or_default();
        text.push('\n');
        return Ok(text);
    }
    let mut text = partial_note(partial);
    for stage in Stage::ALL {
        let title = stage.title();
        let on: Vec<&Change> = changes
            .iter()
            .filter(|c| c.changed_stages().any(|s| s == stage))
            .collect();
        if on.is_empty() {
            continue;
        }
        let labelled = on
            .iter()
            .filter(|c| {
                c.outcome
                    .as_ref()
                    .is_some_and(|o| stage_outcome(o, stage) != StageOutcome::Unknown)
            })
            .count();
        let failed = on
            .iter()
            .filter(|c| {
                c.outcome
                    .as_ref()
                    .is_some_and(|o| stage_outcome(o, stage) == StageOutcome::Failure)
            })
            .count();
        let _ = writeln!(
            text,
            "{change_text} changes {title} on {} target{}, {failed} of which failed in that \
             stage ({labelled} labelled)",
            on.len(),
            if on.len() == 1 { "" } else { "s" }
        );
    }
    if changes.is_empty() {
        let _ = writeln!(
            text,
            "{change_text} changes no decision of the {} targets",
            targets.len()
        );
    }
    for change in &changes {
        let stages: Vec<String> = change
            .changed_stages()
            .map(|s| {
                let outcome = change
                    .outcome
                    .as_ref()
                    .map_or("unlabelled", |o| stage_outcome(o, s).as_str());
                format!(
                    "stage {} {} -> {} (recorded: {outcome})",
                    s.number(),
                    change.stages[s.index()].0,
                    change.stages[s.index()].1
                )
            })
            .collect();
        let _ = writeln!(
            text,
            "  {} target {}: {}",
            change.session,
            change.id,
            stages.join("; ")
        );
    }
    Ok(text)
}

/// `t_h 4 -> 3` when every target's session had the same old value, else `t_h -> 3`.
fn change_description(targets: &[StudyTarget], overrides: &[String]) -> String {
    overrides
        .iter()
        .map(|assignment| {
            let (key, value) = assignment.split_once('=').unwrap_or((assignment, ""));
            let key = key.trim();
            let olds: Vec<String> = match ParamKey::from_name(key) {
                Some(param) => targets
                    .iter()
                    .map(|t| t.params.value(param).to_string())
                    .collect(),
                None => Vec::new(),
            };
            match olds.first() {
                Some(first) if olds.iter().all(|o| o == first) => {
                    format!("{key} {first} -> {}", value.trim())
                }
                _ => format!("{key} -> {}", value.trim()),
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stopped_run_is_marked_partial() {
        let sessions = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
        let folders = find_sessions(&[sessions]).expect("the shipped sessions");
        let season = read_season(&folders, None, &|| true, &|| {}).expect("stops cleanly");
        let (targets, partial) = (season.targets, Some((season.read, season.total)));
        assert!(targets.is_empty());
        assert_eq!(partial, Some((0, folders.len())));
        let rows = research::success_table(&targets, &[]);
        let text = report_text(&rows, &[], &[], partial);
        let expected = format!(
            "PARTIAL: interrupted (Ctrl-C) after 0 of {} sessions",
            folders.len()
        );
        assert!(text.starts_with(&expected), "{text}");
    }
}
