//! A generated season of occupancy-only labelled sessions (a season's summary: target boxes,
//! occupied blocks, labels, tags), as the research benchmark and the live what-if read it.
#![allow(dead_code)] // each benchmark and test uses its own subset

use std::fmt::Write;
use std::path::{Path, PathBuf};

const BLOCKS: [&str; 9] = [
    "L_F", "C_F", "R_F", "L_C", "C_C", "R_C", "L_R", "C_R", "R_R",
];
const LABELS: [&str; 3] = ["success", "failure", "unknown"];

/// Writes `sessions` sessions under `folder` (kept when already written: the last one there).
pub fn write_season(folder: &Path, sessions: usize) -> PathBuf {
    if folder
        .join(format!("s{:05}", sessions - 1))
        .join("session.toml")
        .is_file()
    {
        return folder.to_owned();
    }
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut below = |n: u64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state % n
    };
    for index in 0..sessions {
        let dir = folder.join(format!("s{index:05}"));
        std::fs::create_dir_all(&dir).expect("folder");
        let mut text = format!(
            "name = \"s{index:05}\"\n[tags]\ncultivar = \"{}\"\nsetting = \"{}\"\n\n[[targets]]\n\
             id = \"1\"\ncenter = [0.0, 0.0, 0.0]\nsize = [0.03, 0.03, 0.04]\n\n\
             [targets.occupied]\n",
            ["Murano", "Malling Centenary"][below(2) as usize],
            ["separation", "none"][below(2) as usize],
        );
        for layer in 1..=4 {
            let names: Vec<String> = BLOCKS
                .iter()
                .filter(|_| below(4) == 0)
                .map(|b| format!("\"{b}\""))
                .collect();
            let _ = writeln!(text, "{layer} = [{}]", names.join(", "));
        }
        let _ = writeln!(
            text,
            "\n[targets.outcome]\nhorizontal = \"{}\"\nvertical = \"{}\"\ndrag = \"{}\"",
            LABELS[below(3) as usize],
            LABELS[below(3) as usize],
            LABELS[below(3) as usize]
        );
        std::fs::write(dir.join("session.toml"), text).expect("written");
    }
    folder.to_owned()
}

/// Copies the shipped `fig4a-single-push` into `folder` as `a-fig4a-single-push`: first in the
/// list, a session with a cloud for the app to show and tune (an occupancy-only session has no
/// cloud to open).
pub fn add_shown_session(folder: &Path) {
    let shown = folder.join("a-fig4a-single-push");
    std::fs::create_dir_all(&shown).expect("folder");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/fig4a-single-push");
    for file in std::fs::read_dir(&shipped).expect("shipped") {
        let file = file.expect("an entry").path();
        std::fs::copy(&file, shown.join(file.file_name().expect("a name"))).expect("copied");
    }
}
