//! The command line: argument definitions and the commands `plan` and `params`.
//!
//! Every failure becomes one [`CliError`] line; `main` prints it after `error:` and exits 2.

mod plan_output;

use crate::formats::FileError;
use crate::formats::occupancy::read_occupancy;
use crate::model::{BlockCounts, ParamError, Params};
use crate::planner;
use crate::roi::Roi;
use clap::{Args, Parser, Subcommand};
use std::io::Write;
use std::path::PathBuf;

/// pushdrag: plan and inspect push-and-drag obstacle separation for strawberry picking.
#[derive(Debug, Parser)]
#[command(name = "pushdrag", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Plan the three stages for a target from its block occupancy.
    Plan(PlanArgs),
    /// Print the effective parameters as TOML (defaults, then --params, then --set).
    Params(ParamArgs),
}

/// Where the parameters come from.
#[derive(Debug, Args)]
pub struct ParamArgs {
    /// A TOML file of parameters; keys it leaves out keep their defaults.
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Override one parameter (repeatable), e.g. --set t_h=6 --set a_h=0.03 (metres).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// An occupancy JSON file: the target box and the occupied blocks per layer.
    #[arg(long, value_name = "FILE.json")]
    pub occupancy: PathBuf,
    #[command(flatten)]
    pub params: ParamArgs,
    /// Print the plan as JSON instead of a readable summary.
    #[arg(long)]
    pub json: bool,
}

/// A command that failed; its text is one line naming the file or argument at fault.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("--set {assignment}: {error}")]
    Override {
        assignment: String,
        error: ParamError,
    },
    #[error("cannot write the output: {0}")]
    Output(std::io::Error),
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    let output = match cli.command {
        Command::Plan(args) => plan_command(&args)?,
        Command::Params(args) => effective_params(&args)?.to_toml_string(),
    };
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(output.as_bytes())
        .and_then(|()| stdout.flush())
    {
        // A reader that stopped early (`| head`) is not an error of ours.
        Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        result => result.map_err(CliError::Output),
    }
}

/// Defaults, then the `--params` file, then each `--set` in order.
pub fn effective_params(args: &ParamArgs) -> Result<Params, CliError> {
    let mut params = match &args.params {
        Some(path) => {
            let text = crate::formats::read_text(path, 1024 * 1024)?;
            Params::from_toml_str(&text).map_err(|error| FileError::new(path, error.to_string()))?
        }
        None => Params::default(),
    };
    for assignment in &args.overrides {
        params
            .apply_override(assignment)
            .map_err(|error| CliError::Override {
                assignment: assignment.clone(),
                error,
            })?;
    }
    Ok(params)
}

fn plan_command(args: &PlanArgs) -> Result<String, CliError> {
    let params = effective_params(&args.params)?;
    let input = read_occupancy(&args.occupancy)?;
    let counts = BlockCounts::from_occupied(&input.occupied, params.min_points);
    let roi = Roi::new(input.target, &params);
    let plan = planner::plan(&roi, &counts, &params);
    let report = plan_output::TargetReport {
        roi: &roi,
        counts: &counts,
        params: &params,
        plan: &plan,
    };
    Ok(if args.json {
        report.to_json()
    } else {
        report.to_text()
    })
}
