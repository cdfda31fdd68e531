//! `pushdrag view ros2:[N]`: the app opened on a live ROS 2 graph rather than a path. The
//! source `ros2:` (the domain from ROS_DOMAIN_ID, else 0) or `ros2:N`, and the live flags
//! (`--namespace`, `--roi-frame`, `--buffer`), made into the session's settings.

use super::{CliError, ViewArgs};
use pushdrag::live::LiveSettings;
use pushdrag::live::dds::domain_id;
use std::path::Path;
use std::time::Duration;

/// The longest buffer asked for (a day): past it a typo, not a wish.
const LONGEST_BUFFER_S: f64 = 86_400.0;

/// Whether `path` names a live source (`ros2:` or `ros2:N`) rather than a file.
pub fn is_live_source(path: &Path) -> bool {
    path.to_str().is_some_and(|text| text.starts_with("ros2:"))
}

/// The live settings of `view ros2:[N] [--namespace NS] [--roi-frame F] [--buffer S]`;
/// `None` when the path is not a live source (a live flag without one is an error).
pub fn live_settings(args: &ViewArgs) -> Result<Option<LiveSettings>, CliError> {
    let live_flags = args.namespace.is_some() || args.roi_frame.is_some() || args.buffer.is_some();
    let Some(text) = args
        .path
        .as_deref()
        .filter(|path| is_live_source(path))
        .and_then(Path::to_str)
    else {
        if live_flags {
            return Err(CliError::Text(
                "--namespace, --roi-frame and --buffer go with a live source: `view ros2:[N]`"
                    .to_owned(),
            ));
        }
        return Ok(None);
    };
    let domain = match text.trim_start_matches("ros2:") {
        "" => None,
        number => Some(number.parse::<u16>().map_err(|_| {
            CliError::Text(format!(
                "`{text}`: the domain after ros2: must be a number (ros2:0 ... ros2:232)"
            ))
        })?),
    };
    let domain = domain_id(domain).map_err(|e| CliError::Text(e.to_string()))?;
    let mut settings = LiveSettings {
        domain,
        namespace: args.namespace.clone(),
        roi_frame: args.roi_frame.clone(),
        ..LiveSettings::default()
    };
    if let Some(seconds) = args.buffer {
        if !(seconds.is_finite() && seconds > 0.0 && seconds <= LONGEST_BUFFER_S) {
            return Err(CliError::Text(format!(
                "--buffer {seconds}: seconds in (0, {LONGEST_BUFFER_S}]"
            )));
        }
        settings.buffer = Duration::from_secs_f64(seconds);
    }
    Ok(Some(settings))
}
