//! The shipped sessions: `pushdrag plan sessions/X` gives each one's stored expected
//! decisions, and `pushdrag synth` regenerates each one's files byte for byte from its seed.

mod common;

use common::{pushdrag, scratch};
use std::path::{Path, PathBuf};

fn shipped_sessions() -> Vec<PathBuf> {
    let sessions = common::shipped_sessions();
    assert!(sessions.len() >= 7, "{} sessions", sessions.len());
    sessions
}

/// The session file read with the toml crate, independently of pushdrag's loader.
fn session_table(session: &Path) -> toml::Table {
    let text = std::fs::read_to_string(session.join("session.toml")).expect("session.toml");
    text.parse().expect("TOML")
}

#[test]
fn every_shipped_session_plans_as_stored() {
    for session in shipped_sessions() {
        let table = session_table(&session);
        let output = pushdrag(&["plan", &session.to_string_lossy(), "--json"]);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let plan: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
        let targets = table["targets"].as_array().expect("targets");
        assert_eq!(
            plan["targets"].as_array().map(Vec::len),
            Some(targets.len())
        );
        for (stored, planned) in targets
            .iter()
            .zip(plan["targets"].as_array().into_iter().flatten())
        {
            assert_eq!(planned["id"].as_str(), stored["id"].as_str());
            let expected = stored["expected"].as_table().expect("expected decisions");
            for stage in ["horizontal", "vertical", "drag"] {
                assert_eq!(
                    planned["stages"][stage]["strategy"].as_str(),
                    expected[stage].as_str(),
                    "{}: target {}: {stage}",
                    session.display(),
                    stored["id"]
                );
            }
        }
    }
}

#[test]
fn every_shipped_session_regenerates_identically() {
    for session in shipped_sessions() {
        let table = session_table(&session);
        let tags = table["tags"].as_table().expect("tags");
        let scenario = tags["scenario"].as_str().expect("scenario");
        let seed = tags["seed"].as_str().expect("seed");
        let name = session
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let out = scratch(&format!("sessions-regenerated/{name}"));
        let out_text = out.to_string_lossy().into_owned();
        let mut args = vec![
            "synth",
            "--scenario",
            scenario,
            "--seed",
            seed,
            "--out",
            &out_text,
        ];
        if let Some(frames) = tags.get("frames").and_then(|f| f.as_str()) {
            args.extend(["--frames", frames]);
        }
        let image_bag = tags.get("image_bag").and_then(|c| c.as_str());
        if let Some(container) = image_bag {
            args.extend(["--image-bag", container]);
            for flag in ["compressed", "moving"] {
                if tags.get(flag).and_then(|v| v.as_str()) == Some("true") {
                    args.push(if flag == "compressed" {
                        "--compressed"
                    } else {
                        "--moving"
                    });
                }
            }
        }
        let output = pushdrag(&args);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let files: Vec<&str> = match image_bag {
            Some("ros1") => vec!["bag.bag", "truth.json"],
            Some("sqlite3") => vec!["bag/bag_0.db3", "bag/metadata.yaml", "truth.json"],
            Some(_) => vec!["bag/bag_0.mcap", "bag/metadata.yaml", "truth.json"],
            None if tags.contains_key("frames") => vec!["cloud.mcap"],
            None => vec!["cloud.pcd"],
        };
        for file in files.into_iter().chain(["labels.bin", "session.toml"]) {
            let shipped = std::fs::read(session.join(file)).expect("shipped file");
            let fresh = std::fs::read(out.join(file)).expect("regenerated file");
            assert!(
                shipped == fresh,
                "{}: {file} differs from a fresh synth",
                session.display()
            );
        }
    }
}

#[test]
fn a_session_without_targets_plans_the_detected_berries() {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/fig8a-drag");
    let copy = scratch("sessions-without-targets");
    std::fs::copy(shipped.join("cloud.pcd"), copy.join("cloud.pcd")).expect("copy cloud");
    let text = std::fs::read_to_string(shipped.join("session.toml")).expect("read");
    let without_targets = &text[..text.find("[[targets]]").expect("targets")];
    std::fs::write(copy.join("session.toml"), without_targets).expect("write");
    let output = pushdrag(&["plan", &copy.to_string_lossy(), "--json"]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let plan: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let targets = plan["targets"].as_array().expect("targets");
    assert_eq!(targets.len(), 1, "the one ripe berry");
    assert_eq!(targets[0]["id"], "berry-1");
    assert_eq!(targets[0]["stages"]["drag"]["strategy"], "drag");
}
