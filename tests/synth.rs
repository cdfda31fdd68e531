//! Synthetic scenes: deterministic, and planned as each scenario intends once the HSI filter
//! has removed the smeared table points.

mod common;

use pushdrag::model::Params;
use pushdrag::perception::extrinsics::transform_cloud;
use pushdrag::perception::hsi::HsiFilter;
use pushdrag::perception::synth::{Decision, Label, Scenario, render, scene};
use pushdrag::planner;
use pushdrag::roi::{Roi, count_points_for_targets};

fn decisions(scenario: Scenario, filtered: bool) -> Vec<(String, Decision)> {
    let scene = scene(scenario);
    let rendered = render(&scene, 7);
    let cloud = transform_cloud(&scene.roi_from_camera, &rendered.cloud_in_camera);
    let kept = if filtered {
        HsiFilter::default().apply(&cloud).kept
    } else {
        vec![true; cloud.len()]
    };
    let positions: Vec<[f32; 3]> = cloud
        .positions
        .iter()
        .zip(&kept)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect();
    let params = Params::default();
    let rois: Vec<Roi> = scene
        .targets
        .iter()
        .map(|(_, t)| Roi::new(*t, &params))
        .collect();
    let counts = count_points_for_targets(&rois, &positions);
    scene
        .targets
        .iter()
        .zip(rois.iter().zip(&counts))
        .map(|((id, _), (roi, counts))| {
            let plan = planner::plan(roi, counts, &params);
            (id.clone(), Decision::of(&plan))
        })
        .collect()
}

#[test]
fn every_scenario_plans_as_intended() {
    for scenario in Scenario::ALL {
        assert_eq!(
            decisions(scenario, true),
            scene(scenario).expected,
            "{scenario:?}"
        );
    }
}

#[test]
fn the_smeared_table_needs_the_filter() {
    let scene = scene(Scenario::SmearedTable);
    let unfiltered = decisions(Scenario::SmearedTable, false);
    assert_ne!(unfiltered[0].1, scene.expected[0].1);
    let rendered = render(&scene, 7);
    let cloud = transform_cloud(&scene.roi_from_camera, &rendered.cloud_in_camera);
    let kept = HsiFilter::default().apply(&cloud).kept;
    let share_removed = |wanted: &[Label]| {
        let (removed, total) = rendered
            .labels
            .iter()
            .zip(&kept)
            .zip(&cloud.positions)
            .filter(|((label, _), p)| wanted.contains(label) && p[0].is_finite())
            .fold((0usize, 0usize), |(removed, total), ((_, keep), _)| {
                (removed + usize::from(!keep), total + 1)
            });
        assert!(total > 0, "{wanted:?} present");
        removed as f64 / total as f64
    };
    let smeared = share_removed(&[Label::FlyingTable]);
    let crop = share_removed(&[
        Label::TargetBerry,
        Label::RipeBerry,
        Label::UnripeBerry,
        Label::Leaf,
    ]);
    assert!(smeared >= 0.95, "smeared table points removed: {smeared}");
    assert!(crop <= 0.02, "berry and leaf points removed: {crop}");
}

#[test]
fn rendering_is_deterministic() {
    let scene = scene(Scenario::Fig8aDrag);
    let a = render(&scene, 3);
    let b = render(&scene, 3);
    let bits = |c: &pushdrag::model::Cloud| -> Vec<u32> {
        c.positions
            .iter()
            .flat_map(|p| p.map(f32::to_bits))
            .collect()
    };
    assert_eq!(bits(&a.cloud_in_camera), bits(&b.cloud_in_camera));
    assert_eq!(a.cloud_in_camera.colours, b.cloud_in_camera.colours);
    let c = render(&scene, 4);
    assert_ne!(
        bits(&a.cloud_in_camera),
        bits(&c.cloud_in_camera),
        "the seed matters"
    );
}

/// Intersection over union of two boxes.
fn iou(a: &pushdrag::model::TargetBox, b: &pushdrag::model::TargetBox) -> f64 {
    let (a_min, a_max, b_min, b_max) = (a.min(), a.max(), b.min(), b.max());
    let overlap: f64 = (0..3)
        .map(|axis| (a_max[axis].min(b_max[axis]) - a_min[axis].max(b_min[axis])).max(0.0))
        .product();
    let volume = |t: &pushdrag::model::TargetBox| t.size.x * t.size.y * t.size.z;
    overlap / (volume(a) + volume(b) - overlap)
}

#[test]
fn the_detector_finds_every_ripe_berry_and_nothing_else() {
    use pushdrag::perception::detect::{DetectParams, detect_ripe};
    let mut scenes = 0;
    for name in Scenario::ALL {
        for seed in 1..=3 {
            let scene = scene(name);
            let rendered = render(&scene, seed);
            let cloud = transform_cloud(&scene.roi_from_camera, &rendered.cloud_in_camera);
            let detected = detect_ripe(&cloud, &DetectParams::default());
            let truth = scene.ripe_berry_boxes();
            for berry in &truth {
                let best = detected
                    .iter()
                    .map(|d| iou(&d.target, berry))
                    .fold(0.0, f64::max);
                assert!(
                    best >= 0.7,
                    "{name:?} seed {seed}: a ripe berry found with IoU {best}"
                );
            }
            for detection in &detected {
                let best = truth
                    .iter()
                    .map(|t| iou(&detection.target, t))
                    .fold(0.0, f64::max);
                assert!(
                    best >= 0.3,
                    "{name:?} seed {seed}: {} is no ripe berry",
                    detection.id
                );
            }
            scenes += 1;
        }
    }
    assert!(scenes >= 20);
}

/// Defect: `synth` wrote `session.toml` with `format!`, so a `"` in the folder's name (the
/// session's name) made a file that did not parse.
#[test]
fn a_quote_in_the_session_name_stays_valid_toml() {
    let folder = common::scratch("synth-quoted").join("berry \"A\" \\ 1");
    let output = common::pushdrag(&[
        "synth",
        "--scenario",
        "isolated-berry",
        "--out",
        &folder.to_string_lossy(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let session = pushdrag::formats::session::Session::load(&folder).expect("valid TOML");
    assert_eq!(session.name, "berry \"A\" \\ 1");
}

/// `--scenario` is typed: an unknown name is refused by the parser, with the known ones.
#[test]
fn an_unknown_scenario_is_refused_with_the_known_names() {
    let folder = common::scratch("synth-unknown").join("s");
    let output = common::pushdrag(&[
        "synth",
        "--scenario",
        "fig9-nothing",
        "--out",
        &folder.to_string_lossy(),
    ]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.starts_with("error:"), "{stderr}");
    assert!(
        stderr.contains("unknown scenario `fig9-nothing`"),
        "{stderr}"
    );
    assert!(stderr.contains(&Scenario::names_text()), "{stderr}");
    assert!(!folder.exists(), "nothing written");
}
