//! The research tables as Rerun recordings: the success table as bar charts (one per group:
//! the rates of stages 1-3 and the whole pick, and their 95 % interval bounds), a sweep as
//! line plots on a timeline named after the parameter.

use super::RecordError;
use crate::formats::atomic::write_atomically;
use crate::formats::{FileError, FileErrorKind};
use crate::planner::{Stage, Strategy};
use crate::research::{Column, GroupRow, SweepRow};
use rerun::RecordingStream;
use std::path::Path;

/// Stage colours as in the recordings (paths 1 blue, 2 green, 3 magenta), the whole pick grey.
const SERIES: [[u8; 3]; 4] = [[40, 120, 255], [40, 190, 90], [230, 60, 210], [90, 90, 90]];

fn write(
    path: &Path,
    log: impl FnOnce(&RecordingStream) -> Result<(), RecordError>,
) -> Result<(), FileError> {
    let failed = |error: RecordError| FileError::of_error(path, FileErrorKind::Unusable, error);
    let (rec, storage) = rerun::RecordingStreamBuilder::new("pushdrag")
        .memory()
        .map_err(|e| FileError::of_error(path, FileErrorKind::Unusable, e))?;
    log(&rec)
        .and_then(|()| Ok(rec.flush_blocking()?))
        .map_err(failed)?;
    drop(rec);
    let bytes = storage.drain_as_bytes().map_err(|e| {
        FileError::caused_by(
            path,
            FileErrorKind::Unusable,
            "cannot encode the recording",
            e,
        )
    })?;
    write_atomically(path, &bytes)
}

/// `report/{group}/rate`, `.../ci95_low`, `.../ci95_high` (bar charts over the four stages,
/// in percent) and `report/{group}/table` (the counts as markdown).
pub fn write_report_chart(path: &Path, rows: &[GroupRow]) -> Result<(), FileError> {
    write(path, |rec| {
        for row in rows {
            let base = format!("report/{}", crate::record::safe_name(&row.tag));
            let measure = |f: &dyn Fn(&crate::research::Tally) -> Option<f64>| -> Vec<f64> {
                row.stages
                    .iter()
                    .map(|t| f(t).map_or(0.0, |v| v * 100.0))
                    .collect()
            };
            rec.log(
                format!("{base}/rate"),
                &rerun::BarChart::new(measure(&|t| t.rate())).with_color(rerun::Color::from_rgb(
                    SERIES[0][0],
                    SERIES[0][1],
                    SERIES[0][2],
                )),
            )?;
            rec.log(
                format!("{base}/ci95_low"),
                &rerun::BarChart::new(measure(&|t| t.ci95().map(|[low, _]| low))),
            )?;
            rec.log(
                format!("{base}/ci95_high"),
                &rerun::BarChart::new(measure(&|t| t.ci95().map(|[_, high]| high))),
            )?;
            let mut table = format!(
                "# {}\n\nBars, left to right: {}. Rates in percent.\n\n| stage | attempts | \
                 successes | rate | 95% interval |\n|---|---|---|---|---|\n",
                row.tag,
                Column::ALL.map(Column::key).join(", ")
            );
            for (name, tally) in Column::ALL.map(Column::key).iter().zip(&row.stages) {
                let rate = tally
                    .rate()
                    .map_or("-".to_owned(), |r| format!("{:.1}%", r * 100.0));
                let ci = tally.ci95().map_or("-".to_owned(), |[l, h]| {
                    format!("{:.1}% to {:.1}%", l * 100.0, h * 100.0)
                });
                table.push_str(&format!(
                    "| {name} | {} | {} | {rate} | {ci} |\n",
                    tally.attempts, tally.successes
                ));
            }
            rec.log(
                format!("{base}/table"),
                &rerun::TextDocument::from_markdown(table),
            )?;
        }
        Ok(())
    })
}

/// `sweep/stage{1,2,3}/{strategy}`: targets per strategy, and
/// `sweep/stage{1,2,3}/success_unchanged` and `.../success_changed` (percent), on a
/// timeline named after the parameter (the value for whole numbers, else the value's index;
/// `sweep/values` lists them).
pub fn write_sweep_chart(path: &Path, key: &str, rows: &[SweepRow]) -> Result<(), FileError> {
    let whole = rows.iter().all(|r| r.value.parse::<i64>().is_ok());
    let timeline = rerun::TimelineName::try_new(key).map_err(|e| {
        FileError::caused_by(
            path,
            FileErrorKind::Unusable,
            format_args!("timeline `{key}`"),
            e,
        )
    })?;
    write(path, |rec| {
        let values: Vec<String> = rows
            .iter()
            .enumerate()
            .map(|(index, row)| format!("- {index}: {key} = {}", row.value))
            .collect();
        rec.log_static(
            "sweep/values",
            &rerun::TextDocument::from_markdown(values.join("\n")),
        )?;
        for stage in Stage::ALL.map(Stage::index) {
            let names = Strategy::options(Stage::ALL[stage]);
            for (strategy, name) in names.iter().enumerate() {
                let colour = SERIES[stage];
                let shade = 1.0 - 0.35 * strategy as f32;
                rec.log_static(
                    format!("sweep/stage{}/{name}", stage + 1),
                    &rerun::SeriesLines::new()
                        .with_names([format!("stage {} {name}", stage + 1)])
                        .with_colors([rerun::Color::from_rgb(
                            (f32::from(colour[0]) * shade) as u8,
                            (f32::from(colour[1]) * shade) as u8,
                            (f32::from(colour[2]) * shade) as u8,
                        )]),
                )?;
            }
        }
        for (index, row) in rows.iter().enumerate() {
            let time = if whole {
                row.value.parse::<i64>().unwrap_or(index as i64)
            } else {
                index as i64
            };
            rec.set_time_sequence(timeline, time);
            for (stage, counts) in row.strategies.iter().enumerate() {
                for (name, count) in counts {
                    rec.log(
                        format!("sweep/stage{}/{name}", stage + 1),
                        &rerun::Scalars::new([*count as f64]),
                    )?;
                }
                for (label, tally) in [
                    ("success_unchanged", row.unchanged[stage]),
                    ("success_changed", row.changed[stage]),
                ] {
                    if let Some(rate) = tally.rate() {
                        rec.log(
                            format!("sweep/stage{}/{label}", stage + 1),
                            &rerun::Scalars::new([rate * 100.0]),
                        )?;
                    }
                }
            }
        }
        Ok(())
    })
}
