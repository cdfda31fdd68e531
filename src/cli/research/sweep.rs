//! `pushdrag sweep`: every target planned for each value of one parameter, with the strategies
//! chosen and the success rates of the targets whose strategy changes.

use super::*;

/// `pushdrag sweep`.
pub fn sweep_command(args: &SweepArgs) -> Result<String, CliError> {
    let (key, values) = research::sweep_values(&args.param)
        .map_err(|message| CliError::Text(format!("--param {}: {message}", args.param)))?;
    for value in &values {
        Params::default()
            .set_from_text(key, value)
            .map_err(|error| CliError::Override {
                assignment: format!("{key}={value}"),
                error,
            })?;
    }
    let (targets, partial) = load_targets(&args.folders.dirs, "sweep")?;
    if targets.iter().any(|t| t.from_cloud)
        && key.spec().group == pushdrag::model::ParamGroup::Geometry
    {
        return Err(CliError::Text(format!(
            "--param {key}: a geometry sweep needs recounting every cloud; sweep it on \
             occupancy sessions, or use whatif for single values"
        )));
    }
    let rows = research::sweep(&targets, &values, |params, value| {
        params.set_from_text(key, value).map_err(|e| e.to_string())
    })
    .map_err(CliError::Text)?;
    #[cfg(feature = "record")]
    if let Some(path) = &args.charts.rrd {
        pushdrag::record::charts::write_sweep_chart(path, key.name(), &rows)?;
    }
    for (path, format) in args.charts.files() {
        pushdrag::research::charts::write_sweep_chart(path, format, key.name(), &rows)?;
    }
    if args.csv {
        let mut text = format!("{key},stage,strategy,targets\n");
        for row in &rows {
            for (stage, counts) in Stage::ALL.iter().zip(&row.strategies) {
                for (strategy, count) in counts {
                    let _ = writeln!(text, "{},{stage},{strategy},{count}", row.value);
                }
            }
        }
        text.push_str(&format!(
            "\n{key},stage,unchanged_attempts,unchanged_successes,changed_attempts,changed_successes\n"
        ));
        for row in &rows {
            for ((stage, unchanged), changed) in
                Stage::ALL.iter().zip(&row.unchanged).zip(&row.changed)
            {
                let _ = writeln!(
                    text,
                    "{},{stage},{},{},{},{}",
                    row.value,
                    unchanged.attempts,
                    unchanged.successes,
                    changed.attempts,
                    changed.successes
                );
            }
        }
        if partial.is_some() {
            text.push_str(&format!("# {}", partial_note(partial)));
        }
        return Ok(text);
    }
    Ok(sweep_text(key.name(), &rows, targets.len(), partial))
}

fn sweep_text(key: &str, rows: &[SweepRow], targets: usize, partial: Partial) -> String {
    let mut text = partial_note(partial);
    let _ = writeln!(
        text,
        "sweep of {key} over {targets} targets: targets per strategy, and among labelled \
         targets with obstacles the success rate of those whose strategy is unchanged from \
         their session's own / changed"
    );
    let mut header = format!("{key:>8}");
    for stage in Stage::ALL {
        for strategy in Strategy::options(stage) {
            header.push_str(&format!(" {:>9}", format!("{}:{strategy}", stage.number())));
        }
    }
    header.push_str("   success unchanged / changed (stages 1, 2, 3)");
    let _ = writeln!(text, "{header}");
    for row in rows {
        let mut line = format!("{:>8}", row.value);
        for counts in &row.strategies {
            for (_, count) in counts {
                line.push_str(&format!(" {count:>9}"));
            }
        }
        line.push_str("  ");
        for (unchanged, changed) in row.unchanged.iter().zip(&row.changed) {
            line.push_str(&format!(
                " {}/{}",
                percent(unchanged.rate()),
                percent(changed.rate())
            ));
        }
        let _ = writeln!(text, "{line}");
    }
    text
}
