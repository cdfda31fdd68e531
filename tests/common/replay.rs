//! Running tests/live/replay.sh (a bag replayed by the Cyclone DDS peer to `pushdrag live` or
//! `pushdrag node`) inside the private loopback-only network namespace of tests/live/netns.sh.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};

/// The python with cyclonedds and rosbags (`PUSHDRAG_LIVE_PYTHON`).
pub fn python() -> String {
    std::env::var("PUSHDRAG_LIVE_PYTHON")
        .expect("set PUSHDRAG_LIVE_PYTHON to a python with cyclonedds and rosbags")
}

/// A bag of `../shared/data/realsense_ros/` (`PUSHDRAG_INTEROP_DATA`).
pub fn realsense_bag(name: &str) -> PathBuf {
    let data = std::env::var_os("PUSHDRAG_INTEROP_DATA")
        .expect("set PUSHDRAG_INTEROP_DATA to the shared data folder (../shared/data)");
    Path::new(&data).join("realsense_ros").join(name)
}

/// Runs replay.sh on `bag` and `domain` in `mode`, its files in `out`, with `env` (within
/// two minutes).
pub fn run_replay_script(
    out: &Path,
    bag: &Path,
    domain: u16,
    mode: &str,
    env: &[(&str, String)],
) -> ExitStatus {
    let scripts = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/live");
    Command::new("timeout")
        .envs(env.iter().map(|(key, value)| (*key, value.as_str())))
        .arg("120")
        .arg(scripts.join("netns.sh"))
        .arg(scripts.join("replay.sh"))
        .arg(env!("CARGO_BIN_EXE_pushdrag"))
        .arg(python())
        .arg(bag)
        .arg(domain.to_string())
        .arg(out)
        .arg(mode)
        .status()
        .expect("the namespace wrapper runs")
}
