//! The research tools through the real binary: `report` on generated labelled session sets
//! (the expected table computed here, independently), `whatif` and `sweep` on the shipped
//! sessions, and what the gripper touches in the paper's Fig. 8(a) case.
#![cfg(feature = "record")]

mod common;

use common::{pushdrag, scratch, shipped_sessions};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

const BLOCKS: [&str; 9] = [
    "L_F", "C_F", "R_F", "L_C", "C_C", "R_C", "L_R", "C_R", "R_R",
];
const LABELS: [&str; 3] = ["success", "failure", "unknown"];

/// A small deterministic generator (xorshift).
struct Random(u64);

impl Random {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// One generated labelled pick: its group, occupied blocks per layer (1..=4) and labels.
struct Pick {
    cultivar: &'static str,
    occupied: [Vec<&'static str>; 4],
    labels: [&'static str; 3],
    /// The failure-cause tag (none when empty) and the session's `setting` tag.
    cause: &'static str,
    setting: &'static str,
}

fn write_session(folder: &Path, index: usize, pick: &Pick) {
    let dir = folder.join(format!("s{index:05}"));
    std::fs::create_dir_all(&dir).expect("folder");
    let mut text = format!(
        "name = \"s{index:05}\"\n[tags]\ncultivar = \"{}\"\nsetting = \"{}\"\n\n[[targets]]\n\
         id = \"1\"\ncenter = [0.0, 0.0, 0.0]\nsize = [0.03, 0.03, 0.04]\n\n[targets.occupied]\n",
        pick.cultivar, pick.setting
    );
    for (layer, blocks) in pick.occupied.iter().enumerate() {
        let names: Vec<String> = blocks.iter().map(|b| format!("\"{b}\"")).collect();
        let _ = writeln!(text, "{} = [{}]", layer + 1, names.join(", "));
    }
    let _ = writeln!(
        text,
        "\n[targets.outcome]\nhorizontal = \"{}\"\nvertical = \"{}\"\ndrag = \"{}\"",
        pick.labels[0], pick.labels[1], pick.labels[2]
    );
    if !pick.cause.is_empty() {
        let _ = writeln!(text, "cause_tag = \"{}\"", pick.cause);
    }
    std::fs::write(dir.join("session.toml"), text).expect("written");
}

/// Layers per stage, as layer numbers: stage 1 works in layer 4, stage 2 in 2-3, stage 3 in 1.
const STAGE_LAYERS: [&[usize]; 3] = [&[4], &[2, 3], &[1]];

/// The table computed here from the generated picks: per cultivar, per stage (and whole)
/// attempts and successes.
fn expected_table(picks: &[Pick]) -> BTreeMap<String, [(u64, u64); 4]> {
    expected_table_by(picks, |pick| pick.cultivar.to_owned())
}

/// The same, per group `group` names.
fn expected_table_by(
    picks: &[Pick],
    group: impl Fn(&Pick) -> String,
) -> BTreeMap<String, [(u64, u64); 4]> {
    let mut table: BTreeMap<String, [(u64, u64); 4]> = BTreeMap::new();
    for pick in picks {
        let row = table.entry(group(pick)).or_default();
        let obstacles: Vec<bool> = STAGE_LAYERS
            .iter()
            .map(|layers| layers.iter().any(|&l| !pick.occupied[l - 1].is_empty()))
            .collect();
        for stage in 0..3 {
            if obstacles[stage] && pick.labels[stage] != "unknown" {
                row[stage].0 += 1;
                row[stage].1 += u64::from(pick.labels[stage] == "success");
            }
        }
        let with: Vec<usize> = (0..3).filter(|&s| obstacles[s]).collect();
        if with.is_empty() {
            continue;
        }
        if with.iter().any(|&s| pick.labels[s] == "failure") {
            row[3].0 += 1;
        } else if with.iter().all(|&s| pick.labels[s] == "success") {
            row[3].0 += 1;
            row[3].1 += 1;
        }
    }
    table
}

fn json(output: &std::process::Output) -> serde_json::Value {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("JSON")
}

#[test]
fn report_counts_rates_and_wilson_bounds_as_computed_independently() {
    let folder = scratch("research-report");
    let mut random = Random(0x9e37_79b9_7f4a_7c15);
    let picks: Vec<Pick> = (0..300)
        .map(|_| Pick {
            cultivar: ["Murano", "Malling Centenary"][random.below(2) as usize],
            occupied: std::array::from_fn(|_| {
                let mut blocks: Vec<&'static str> = BLOCKS
                    .iter()
                    .copied()
                    .filter(|_| random.below(5) == 0)
                    .collect();
                if random.below(3) == 0 {
                    blocks.clear();
                }
                blocks
            }),
            labels: std::array::from_fn(|_| LABELS[random.below(3) as usize]),
            cause: ["", "stem", "leaf-captured"][random.below(3) as usize],
            setting: ["separation", "no-separation"][random.below(2) as usize],
        })
        .collect();
    for (index, pick) in picks.iter().enumerate() {
        write_session(&folder, index, pick);
    }
    let expected = expected_table(&picks);
    let report = json(&pushdrag(&[
        "report",
        &folder.to_string_lossy(),
        "--by",
        "cultivar",
        "--json",
    ]));
    let groups = report["groups"].as_array().expect("groups");
    assert_eq!(groups.len(), expected.len());
    for group in groups {
        let tag = group["tag"].as_str().expect("tag");
        let row = expected[tag];
        for (stage, name) in ["horizontal", "vertical", "drag", "whole"]
            .iter()
            .enumerate()
        {
            let cell = &group["stages"][name];
            let (attempts, successes) = row[stage];
            assert_eq!(cell["attempts"], attempts, "{tag} {name}");
            assert_eq!(cell["successes"], successes, "{tag} {name}");
            let rate = cell["rate"].as_f64().expect("a rate");
            assert!((rate - successes as f64 / attempts as f64).abs() < 1e-12);
            // Wilson, written out here.
            let (n, p, z) = (
                attempts as f64,
                successes as f64 / attempts as f64,
                1.959964,
            );
            let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
            let half = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
            let ci = cell["ci95"].as_array().expect("an interval");
            assert!((ci[0].as_f64().expect("low") - (centre - half)).abs() < 1e-6);
            assert!((ci[1].as_f64().expect("high") - (centre + half)).abs() < 1e-6);
        }
    }

    // By the failure-cause tag (`(none)` without one), and by two keys at once: the groups
    // and counts as counted here.
    for (keys, expected) in [
        (
            "cause",
            expected_table_by(&picks, |pick| {
                if pick.cause.is_empty() {
                    "(none)"
                } else {
                    pick.cause
                }
                .to_owned()
            }),
        ),
        (
            "cultivar,setting",
            expected_table_by(&picks, |pick| {
                format!("{} / {}", pick.cultivar, pick.setting)
            }),
        ),
    ] {
        let report = json(&pushdrag(&[
            "report",
            &folder.to_string_lossy(),
            "--by",
            keys,
            "--json",
        ]));
        let counted: BTreeMap<String, [(u64, u64); 4]> = report["groups"]
            .as_array()
            .expect("groups")
            .iter()
            .map(|group| {
                let cells = ["horizontal", "vertical", "drag", "whole"].map(|name| {
                    let cell = &group["stages"][name];
                    (
                        cell["attempts"].as_u64().expect("attempts"),
                        cell["successes"].as_u64().expect("successes"),
                    )
                });
                (group["tag"].as_str().expect("tag").to_owned(), cells)
            })
            .collect();
        assert_eq!(counted, expected, "--by {keys}");
        assert_eq!(
            report["by"],
            serde_json::json!(keys.split(',').collect::<Vec<_>>())
        );
    }
    assert!(
        expected_table_by(&picks, |pick| pick.cause.to_owned())["stem"][3].0 > 10,
        "enough labelled stem failures to count"
    );
    let text = pushdrag(&[
        "report",
        &folder.to_string_lossy(),
        "--by",
        "cultivar",
        "--by",
        "setting",
    ]);
    assert!(
        String::from_utf8_lossy(&text.stdout).contains("cultivar, setting = Murano / separation"),
        "{}",
        String::from_utf8_lossy(&text.stdout)
    );

    // The text and CSV tables say the same.
    let csv = pushdrag(&[
        "report",
        &folder.to_string_lossy(),
        "--by",
        "cultivar",
        "--csv",
    ]);
    let csv = String::from_utf8_lossy(&csv.stdout).into_owned();
    let (attempts, successes) = expected["Murano"][3];
    assert!(
        csv.lines()
            .any(|l| l.starts_with(&format!("Murano,whole,{attempts},{successes},"))),
        "{csv}"
    );
    let text = pushdrag(&["report", &folder.to_string_lossy(), "--by", "cultivar"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("cultivar = Murano"));

    // The charts: a PNG and a recording the rerun decoder reads.
    let png = folder.join("report.png");
    let svg = folder.join("report.svg");
    let rrd = folder.join("report.rrd");
    let out = pushdrag(&[
        "report",
        &folder.to_string_lossy(),
        "--by",
        "cultivar",
        "--png",
        &png.to_string_lossy(),
        "--svg",
        &svg.to_string_lossy(),
        "--rrd",
        &rrd.to_string_lossy(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(&std::fs::read(&png).expect("a PNG")[1..4], b"PNG");
    // The SVG's text is text: every group's tag and every stage's name are in it.
    let svg = std::fs::read_to_string(&svg).expect("an SVG");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    let texts = svg_texts(&svg);
    for name in expected
        .keys()
        .map(String::as_str)
        .chain(["horizontal", "whole"])
    {
        assert!(texts.iter().any(|t| t == name), "{name} in {texts:?}");
    }
    assert!(std::fs::metadata(&rrd).expect("a recording").len() > 1000);
}

/// The text of every `<text>` element of an SVG, trimmed.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|element| {
            let (_, rest) = element.split_once('>')?;
            let (text, _) = rest.split_once("</text>")?;
            Some(text.trim().to_owned())
        })
        .collect()
}

#[test]
fn nine_of_ten_has_the_known_wilson_interval() {
    let folder = scratch("research-wilson");
    for index in 0..10 {
        let pick = Pick {
            cultivar: "x",
            occupied: [vec![], vec![], vec![], vec!["R_C"]],
            labels: [
                if index < 9 { "success" } else { "failure" },
                "unknown",
                "unknown",
            ],
            cause: "",
            setting: "x",
        };
        write_session(&folder, index, &pick);
    }
    let report = json(&pushdrag(&["report", &folder.to_string_lossy(), "--json"]));
    let cell = &report["groups"][0]["stages"]["horizontal"];
    assert_eq!(
        (cell["attempts"].as_u64(), cell["successes"].as_u64()),
        (Some(10), Some(9))
    );
    let ci = cell["ci95"].as_array().expect("an interval");
    assert!(
        (ci[0].as_f64().expect("low") - 0.596).abs() < 5e-4,
        "{ci:?}"
    );
    assert!(
        (ci[1].as_f64().expect("high") - 0.982).abs() < 5e-4,
        "{ci:?}"
    );
    assert_eq!(report["groups"][0]["tag"], "all");
    // The whole pick: only stage 1 had obstacles, so it decides.
    assert_eq!(report["groups"][0]["stages"]["whole"]["successes"], 9);
}

#[test]
fn whatif_t_h_6_changes_fig4a_stage_1_and_nothing_else() {
    let sessions = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let result = json(&pushdrag(&[
        "whatif",
        &sessions.to_string_lossy(),
        "--set",
        "t_h=6",
        "--json",
    ]));
    let changes = result["changes"].as_array().expect("changes");
    // The scene of Fig. 4(a), as a cloud and as a robot's image bag.
    let changed: Vec<&str> = changes
        .iter()
        .filter_map(|c| c["session"].as_str())
        .collect();
    assert_eq!(
        changed,
        ["fig4a-single-push", "robot-fig4a-single-push"],
        "{changes:?}"
    );
    for change in changes {
        assert_eq!(change["stages"]["horizontal"]["old"], "single");
        assert_eq!(change["stages"]["horizontal"]["new"], "zigzag");
        assert_eq!(change["stages"]["vertical"]["changed"], false);
        assert_eq!(change["stages"]["drag"]["changed"], false);
    }
    let text = pushdrag(&["whatif", &sessions.to_string_lossy(), "--set", "t_h=6"]);
    let text = String::from_utf8_lossy(&text.stdout).into_owned();
    assert!(
        text.starts_with("t_h 4 -> 6 changes stage 1 horizontal (layer 4) on 2 targets"),
        "{text}"
    );
}

#[test]
fn whatif_a_geometry_change_recounts_the_clouds_and_agrees_with_plan() {
    // Wider blocks move the block boundaries: the clouds are counted again.
    let sessions = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let result = json(&pushdrag(&[
        "whatif",
        &sessions.to_string_lossy(),
        "--set",
        "block_margin=0.03",
        "--json",
    ]));
    let changes = result["changes"].as_array().expect("changes");
    assert!(!changes.is_empty(), "{result}");
    for change in changes {
        let session = sessions.join(change["session"].as_str().expect("a session"));
        let planned = json(&pushdrag(&[
            "plan",
            &session.to_string_lossy(),
            "--set",
            "block_margin=0.03",
            "--json",
        ]));
        let target = planned["targets"]
            .as_array()
            .expect("targets")
            .iter()
            .find(|t| t["id"] == change["target"])
            .expect("the changed target");
        for stage in ["horizontal", "vertical", "drag"] {
            assert_eq!(
                change["stages"][stage]["new"], target["stages"][stage]["strategy"],
                "{stage} of {}",
                change["session"]
            );
        }
    }
}

/// Whether a target of `plan --json` has an occupied block in layer 4.
fn has_layer4_obstacles(target: &serde_json::Value) -> bool {
    target["layers"]
        .as_array()
        .expect("layers")
        .iter()
        .filter(|layer| layer["layer"] == 4)
        .flat_map(|layer| layer["blocks"].as_array().expect("blocks").iter())
        .any(|block| block["occupied"] == true)
}

#[test]
fn a_t_h_sweep_goes_from_all_single_to_all_zigzag() {
    let mut with_obstacles = 0;
    let mut targets = 0;
    for session in shipped_sessions() {
        let plan = json(&pushdrag(&["plan", &session.to_string_lossy(), "--json"]));
        for target in plan["targets"].as_array().expect("targets") {
            targets += 1;
            with_obstacles += usize::from(has_layer4_obstacles(target));
        }
    }
    assert!(with_obstacles > 0 && with_obstacles < targets);
    let sessions = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let out = pushdrag(&[
        "sweep",
        &sessions.to_string_lossy(),
        "--param",
        "t_h=0..8",
        "--csv",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = String::from_utf8_lossy(&out.stdout).into_owned();
    let count = |value: u32, strategy: &str| -> usize {
        csv.lines()
            .find_map(|line| {
                let fields: Vec<&str> = line.split(',').collect();
                (fields.len() == 4
                    && fields[0] == value.to_string()
                    && fields[1] == "horizontal"
                    && fields[2] == strategy)
                    .then(|| fields[3].parse().expect("a count"))
            })
            .unwrap_or_else(|| panic!("t_h {value} {strategy} in {csv}"))
    };
    assert_eq!(count(0, "single"), with_obstacles);
    assert_eq!(count(0, "zigzag"), 0);
    assert_eq!(count(8, "zigzag"), with_obstacles);
    assert_eq!(count(8, "single"), 0);
    for value in 0..=8 {
        assert_eq!(count(value, "none"), targets - with_obstacles);
    }
    let png = scratch("research-sweep").join("sweep.png");
    let svg = png.with_extension("svg");
    let out = pushdrag(&[
        "sweep",
        &sessions.to_string_lossy(),
        "--param",
        "t_h=0..8",
        "--png",
        &png.to_string_lossy(),
        "--svg",
        &svg.to_string_lossy(),
    ]);
    assert!(out.status.success());
    assert_eq!(&std::fs::read(&png).expect("a PNG")[1..4], b"PNG");
    let texts = svg_texts(&std::fs::read_to_string(&svg).expect("an SVG"));
    for text in ["stage 1: zigzag", "stage 3: drag", "t_h", "8"] {
        assert!(texts.iter().any(|t| t == text), "{text} in {texts:?}");
    }
}

#[test]
fn bad_research_input_is_one_error_line() {
    let sessions = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let empty = scratch("research-empty");
    for args in [
        vec!["report", "/no/such/folder"],
        vec!["report", &*empty.to_string_lossy()],
        vec!["whatif", &*sessions.to_string_lossy(), "--set", "t_h=9"],
        vec!["whatif", &*sessions.to_string_lossy(), "--set", "bogus=1"],
        vec!["sweep", &*sessions.to_string_lossy(), "--param", "t_h=8..0"],
        vec![
            "sweep",
            &*sessions.to_string_lossy(),
            "--param",
            "t_h=0..12",
        ],
    ]
    .iter()
    .map(|a| a.iter().map(|s| s.to_string()).collect::<Vec<_>>())
    {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = pushdrag(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.starts_with("error: ") && stderr.lines().count() == 1,
            "{stderr}"
        );
    }
}

#[test]
fn the_push_back_of_fig8a_touches_the_layer_1_leaf_and_an_isolated_berry_nothing() {
    let sessions = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let plan = json(&pushdrag(&[
        "plan",
        &sessions.join("fig8a-drag").to_string_lossy(),
        "--json",
    ]));
    let target = &plan["targets"][0];
    let drag = &target["stages"]["drag"]["contacts"];
    let moves = drag["moves"].as_array().expect("moves");
    assert_eq!(moves.len(), 2, "the drag, then the push back: {drag}");
    assert!(
        moves[1].as_u64().expect("a count") > 10,
        "the push back touches: {drag}"
    );
    assert_eq!(drag["swallowed"], 0, "lateral moves push");
    // The touched points are those of the occupied layer-1 blocks: the recording has them.
    let rrd = scratch("research-contacts").join("fig8a.rrd");
    let out = pushdrag(&[
        "record",
        &sessions.join("fig8a-drag").to_string_lossy(),
        "-o",
        &rrd.to_string_lossy(),
    ]);
    assert!(out.status.success());
    let file = std::fs::File::open(&rrd).expect("recorded");
    let mut touched: Vec<[f32; 3]> = Vec::new();
    for message in
        rerun::external::re_log_encoding::DecoderApp::decode_eager(std::io::BufReader::new(file))
            .expect("an rrd")
    {
        if let Ok(rerun::log::LogMsg::ArrowMsg(store, arrow)) = message
            && store.is_recording()
        {
            let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).expect("a chunk");
            if chunk.entity_path().to_string() == "/targets/1/contacts/stage3" {
                let component = rerun::Points3D::descriptor_positions().component;
                for batch in chunk.iter_component::<rerun::components::Position3D>(component) {
                    touched.extend(batch.iter().map(|p| [p.x(), p.y(), p.z()]));
                }
            }
        }
    }
    assert_eq!(
        touched.len() as u64,
        drag["points"].as_u64().expect("points")
    );
    let layer1 = target["layers"]
        .as_array()
        .expect("layers")
        .iter()
        .find(|l| l["layer"] == 1)
        .expect("layer 1");
    let occupied: Vec<(Vec<f64>, Vec<f64>)> = layer1["blocks"]
        .as_array()
        .expect("blocks")
        .iter()
        .filter(|b| b["occupied"] == true)
        .map(|b| {
            let v = |key: &str| -> Vec<f64> {
                b[key]
                    .as_array()
                    .expect("corner")
                    .iter()
                    .filter_map(|x| x.as_f64())
                    .collect()
            };
            (v("min"), v("max"))
        })
        .collect();
    for point in &touched {
        let inside = occupied.iter().any(|(low, high)| {
            (0..3).all(|a| {
                f64::from(point[a]) >= low[a] - 1e-6 && f64::from(point[a]) <= high[a] + 1e-6
            })
        });
        assert!(inside, "{point:?} is not in an occupied layer-1 block");
    }

    let isolated = json(&pushdrag(&[
        "plan",
        &sessions.join("isolated-berry").to_string_lossy(),
        "--json",
    ]));
    for stage in ["horizontal", "vertical", "drag"] {
        assert_eq!(
            isolated["targets"][0]["stages"][stage]["contacts"]["points"], 0,
            "{stage}"
        );
    }
}

/// Defect: with a geometry change, `whatif` read every cloud a second time for the recount,
/// ignored Ctrl-C there, and printed PARTIAL over a result that covered every session.
#[test]
fn whatif_with_a_geometry_change_stops_at_ctrl_c_and_reports_only_what_it_read() {
    let folder = scratch("whatif-interrupted");
    let mut names = Vec::new();
    for copy in 0..4 {
        for session in shipped_sessions() {
            let name = format!(
                "{copy}-{}",
                session.file_name().expect("a name").to_string_lossy()
            );
            let to = folder.join(&name);
            std::fs::create_dir_all(&to).expect("folder");
            copy_folder(&session, &to);
            let toml = to.join("session.toml");
            let text = std::fs::read_to_string(&toml).expect("read");
            let original = session
                .file_name()
                .expect("a name")
                .to_string_lossy()
                .into_owned();
            std::fs::write(
                &toml,
                text.replacen(
                    &format!("name = \"{original}\""),
                    &format!("name = \"{name}\""),
                    1,
                ),
            )
            .expect("renamed");
            names.push(name);
        }
    }
    names.sort();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_pushdrag"))
        .args(["whatif"])
        .arg(&folder)
        .args(["--set", "block_margin=0.03", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawned");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let interrupted = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(interrupted.success());
    let output = child.wait_with_output().expect("waited");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let read = json["partial"]["sessions_read"]
        .as_u64()
        .unwrap_or_else(|| panic!("stopped before the end: {json}")) as usize;
    assert!(read < names.len(), "{json}");
    let read_names = &names[..read];
    for change in json["changes"].as_array().expect("a list") {
        let session = change["session"].as_str().expect("a name");
        assert!(
            read_names.iter().any(|n| n == session),
            "{session} was not read before Ctrl-C, yet reported ({read} of {})",
            names.len()
        );
    }
}

/// Copies a folder's files and subfolders (a session's bag folder) into `to`.
fn copy_folder(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("folder");
    for entry in std::fs::read_dir(from).expect("listed") {
        let path = entry.expect("an entry").path();
        let target = to.join(path.file_name().expect("a name"));
        if path.is_dir() {
            copy_folder(&path, &target);
        } else {
            std::fs::copy(&path, &target).expect("copied");
        }
    }
}

/// A bag's pick attempts count as picks of their own, planned on their own frame: `whatif`
/// lists a labelled attempt with its outcome, and `report` says how many attempts it read.
#[test]
fn whatif_and_report_count_a_bags_pick_attempts() {
    use pushdrag::formats::session::{OutcomeField, OutcomePatch, Session};
    let folder = scratch("research-attempts");
    let session_folder = folder.join("mcap-fig8a-drag");
    std::fs::create_dir_all(&session_folder).expect("folder");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/mcap-fig8a-drag");
    for file in std::fs::read_dir(&shipped).expect("shipped") {
        let file = file.expect("an entry").path();
        std::fs::copy(
            &file,
            session_folder.join(file.file_name().expect("a name")),
        )
        .expect("copied");
    }
    let mut session = Session::load(&session_folder).expect("loads");
    // Saved with frame 2's stamp, as the app saves an attempt.
    let stamp = pushdrag::input::open_input(&session_folder)
        .expect("opens")
        .frames
        .stamp_ns(2);
    assert!(session.add_attempt(2, stamp, "1").expect("marked"));
    let mut patch = OutcomePatch::default();
    patch.set(OutcomeField::Drag, "failure").expect("valid");
    session
        .apply_attempt_patch(2, "1", &patch)
        .expect("labelled");
    session.save().expect("saved");

    // No block occupied: the drag of Fig. 8(a) goes, for the target and for its attempt.
    let result = json(&pushdrag(&[
        "whatif",
        &folder.to_string_lossy(),
        "--set",
        "min_points=100000",
        "--json",
    ]));
    let changes = result["changes"].as_array().expect("changes");
    let attempt = changes
        .iter()
        .find(|c| c["target"] == "1 @ frame 2")
        .unwrap_or_else(|| panic!("the attempt is listed: {changes:?}"));
    assert_eq!(attempt["stages"]["drag"]["old"], "drag");
    assert_eq!(attempt["stages"]["drag"]["new"], "none");
    assert_eq!(attempt["outcome"]["drag"], "failure");
    assert!(changes.iter().any(|c| c["target"] == "1"), "{changes:?}");

    let report = json(&pushdrag(&["report", &folder.to_string_lossy(), "--json"]));
    assert_eq!(report["bag_attempts"], 1);
    assert_eq!(report["targets"], 2, "the session's target and its attempt");
    assert_eq!(report["groups"][0]["stages"]["drag"]["attempts"], 1);
}
