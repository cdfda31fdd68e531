//! `report`'s word on pick attempts whose stamp no frame of their bag has: listed by session,
//! target and stamp in the text, the CSV's comments and the JSON, never counted.

use pushdrag::research::{OrphanAttempt, StudyTarget};

/// What `report` read: the study targets, the orphaned attempts, and whether it stopped early.
pub(super) struct Loaded {
    pub targets: Vec<StudyTarget>,
    pub orphans: Vec<OrphanAttempt>,
    pub partial: super::Partial,
}

/// `session s: attempt 1 @ frame 3 (stamp 17... ns, labelled) is orphaned: ...`.
pub(super) fn orphan_line(orphan: &OrphanAttempt) -> String {
    let stamp = orphan.stamp_ns.map_or_else(
        || "no stamp".to_owned(),
        |stamp| format!("stamp {stamp} ns"),
    );
    format!(
        "session {}: attempt {} @ frame {} ({stamp}{}) is orphaned: no frame of its bag has \
         its {}; not counted",
        orphan.session,
        orphan.target,
        orphan.frame,
        if orphan.labelled { ", labelled" } else { "" },
        if orphan.stamp_ns.is_some() {
            "stamp"
        } else {
            "index"
        }
    )
}

/// The text report's closing lines on orphans (nothing when there is none).
pub(super) fn orphans_text(orphans: &[OrphanAttempt]) -> String {
    if orphans.is_empty() {
        return String::new();
    }
    let mut text = format!(
        "\n{} orphaned pick attempt{} (not counted):\n",
        orphans.len(),
        if orphans.len() == 1 { "" } else { "s" }
    );
    for orphan in orphans {
        text.push_str(&format!("  {}\n", orphan_line(orphan)));
    }
    text
}

/// `orphaned_attempts` in the JSON: each with its session, target, saved frame and stamp.
pub(super) fn orphans_json(orphans: &[OrphanAttempt]) -> serde_json::Value {
    orphans
        .iter()
        .map(|orphan| {
            serde_json::json!({
                "session": orphan.session,
                "target": orphan.target,
                "frame": orphan.frame,
                "stamp_ns": orphan.stamp_ns,
                "labelled": orphan.labelled,
            })
        })
        .collect()
}
