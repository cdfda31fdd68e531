//! The `pushdrag` binary: parses the command line and dispatches to the desktop app
//! ([`pushdrag::app`]) or a command ([`cli`], private to the binary).

mod cli;

use clap::Parser;
use cli::Cli;
#[cfg(feature = "viewer")]
use cli::Command;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        #[cfg(feature = "viewer")]
        Some(Command::View(args)) => view(args),
        #[cfg(feature = "viewer")]
        None => view(cli.view),
        #[cfg(not(feature = "viewer"))]
        None => Err(
            "no command given, and this build has no desktop app (feature `viewer`): \
                     see `pushdrag --help`"
                .to_owned(),
        ),
        Some(command) => cli::run(command).map_err(|e| e.to_string()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::from(2)
        }
    }
}

#[cfg(feature = "viewer")]
fn view(args: cli::ViewArgs) -> Result<(), String> {
    let start = cli::view_start_actions(&args).map_err(|e| e.to_string())?;
    #[cfg(feature = "live")]
    let live = cli::view::live_settings(&args).map_err(|e| e.to_string())?;
    #[cfg(feature = "live")]
    if live.is_some() {
        cli::memory::keep_frame_buffers();
    }
    pushdrag::app::run(pushdrag::app::ViewOptions {
        #[cfg(feature = "live")]
        live,
        #[cfg(feature = "live")]
        pause_after: args.pause_after,
        path: args
            .path
            .unwrap_or_else(pushdrag::app::default_sessions_folder),
        screenshot: args.screenshot,
        window_size: args.window_size,
        plan_every: args.plan_every.map(|every| every as usize),
        start,
    })
    .map_err(|e| e.to_string())
}
