//! Hostile files: every truncation and a few thousand seeded byte mutations of a fixture of
//! each format give `Ok` or `Err`, never a panic, each within 1 s, and never allocate more
//! than 4x the input plus a fixed 64 MiB at their peak.
use pushdrag::formats::bag::{Detection, FrameToWrite, read_bag, write_bag};
use pushdrag::formats::pcd::{PcdEncoding, read_pcd, write_pcd};
use pushdrag::formats::ply::{read_ply, write_ply};
use pushdrag::model::Cloud;

mod common;
use common::counting::{CountingAllocator, peak_while};
use common::tiny_bag::{self, Spoil};
use std::time::{Duration, Instant};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

const FIXED_ALLOWANCE: isize = 64 * 1024 * 1024;

/// Runs `parse` on `input` and checks: no panic, within 1 s, bounded peak allocation.
fn check_one(name: &str, input: &[u8], parse: fn(&[u8]) -> bool) -> bool {
    let started = Instant::now();
    let (result, peak) = peak_while(|| std::panic::catch_unwind(|| parse(input)));
    let elapsed = started.elapsed();
    let Ok(parsed) = result else {
        panic!("{name}: panicked on {} bytes", input.len());
    };
    assert!(elapsed < Duration::from_secs(1), "{name}: took {elapsed:?}");
    let allowance = 4 * input.len() as isize + FIXED_ALLOWANCE;
    assert!(peak <= allowance, "{name}: peak {peak} bytes > {allowance}");
    parsed
}

/// Every truncation, then `mutations` seeded mutations (1-8 random bytes changed, or a
/// byte inserted or removed).
fn hammer(name: &str, fixture: &[u8], parse: fn(&[u8]) -> bool, mutations: usize) {
    hammer_every(name, fixture, parse, mutations, 1);
}

/// [`hammer`] with truncations every `step` bytes.
fn hammer_every(
    name: &str,
    fixture: &[u8],
    parse: fn(&[u8]) -> bool,
    mutations: usize,
    step: usize,
) {
    assert!(parse(fixture), "{name}: the fixture itself parses");
    let mut rejected = 0;
    for length in (0..fixture.len()).step_by(step) {
        if !check_one(name, &fixture[..length], parse) {
            rejected += 1;
        }
    }
    assert!(rejected > 0, "{name}: some truncation is refused");
    let mut state: u64 = 0x2545_F491_4F6C_DD1D ^ fixture.len() as u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for _ in 0..mutations {
        let mut mutated = fixture.to_vec();
        match next() % 10 {
            0 => {
                let at = next() as usize % mutated.len();
                mutated.insert(at, next() as u8);
            }
            1 => {
                let at = next() as usize % mutated.len();
                mutated.remove(at);
            }
            _ => {
                for _ in 0..1 + next() % 8 {
                    let at = next() as usize % mutated.len();
                    // Favour digits and the header, where counts live.
                    mutated[at] = match next() % 3 {
                        0 => b'0' + (next() % 10) as u8,
                        1 => 0xff,
                        _ => next() as u8,
                    };
                }
            }
        }
        check_one(name, &mutated, parse);
    }
}

fn fixture_cloud() -> Cloud {
    let mut state = 7u32;
    let mut next = move || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (state >> 8) as f32 / (1u32 << 24) as f32
    };
    let positions = (0..120)
        .map(|i| {
            if i % 9 == 0 {
                [f32::NAN; 3]
            } else {
                [next() - 0.5, next() - 0.5, next() + 0.2]
            }
        })
        .collect::<Vec<_>>();
    let colours = (0..120).map(|i| [i as u8, 255 - i as u8, 7]).collect();
    Cloud {
        positions,
        colours: Some(colours),
        organized: Some((12, 10)),
        frame_id: "camera".to_owned(),
        timestamp_ns: Some(1_700_000_000_000_000_000),
    }
}

#[test]
fn pcd_in_each_encoding_survives_hostile_bytes() {
    let cloud = fixture_cloud();
    for encoding in [
        PcdEncoding::Ascii,
        PcdEncoding::Binary,
        PcdEncoding::BinaryCompressed,
    ] {
        let bytes = write_pcd(&cloud, encoding);
        hammer(encoding.as_str(), &bytes, |b| read_pcd(b).is_ok(), 3000);
    }
}

#[test]
fn ply_ascii_and_binary_survive_hostile_bytes() {
    let binary = write_ply(&fixture_cloud());
    hammer("ply binary", &binary, |b| read_ply(b).is_ok(), 3000);
    let mut ascii = String::from(
        "ply\nformat ascii 1.0\ncomment fixture\nelement vertex 40\nproperty float x\n\
         property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n\
         property uchar blue\nelement face 3\nproperty list uchar int vertex_indices\nend_header\n",
    );
    for i in 0..40 {
        ascii.push_str(&format!(
            "{} {} {} {} 0 255\n",
            i as f32 * 0.1,
            1.0 - i as f32 * 0.01,
            0.5,
            i * 5
        ));
    }
    ascii.push_str("3 0 1 2\n3 1 2 3\n4 0 1 2 3\n");
    hammer("ply ascii", ascii.as_bytes(), |b| read_ply(b).is_ok(), 3000);
}

#[test]
fn mcap_with_point_cloud2_survives_hostile_bytes() {
    let cloud = fixture_cloud();
    let detections = [Detection {
        id: "berry".to_owned(),
        class_id: "ripe".to_owned(),
        score: 0.8,
        center: [0.0, 0.0, 0.4],
        size: [0.03, 0.03, 0.04],
        orientation: pushdrag::formats::bag::detection3d::IDENTITY_ORIENTATION,
        frame_id: "camera_depth_optical_frame".to_owned(),
    }];
    let later = Cloud {
        timestamp_ns: Some(1_700_000_000_100_000_000),
        ..cloud.clone()
    };
    let frames = [
        FrameToWrite {
            cloud: &cloud,
            detections: &detections,
        },
        FrameToWrite {
            cloud: &later,
            detections: &[],
        },
    ];
    let bytes = write_bag(&frames, "/camera/points", "/detections").expect("fixture bag");
    hammer("mcap", &bytes, |b| read_bag(b, None).is_ok(), 3000);
}

#[test]
fn claims_of_a_trillion_points_fail_at_once() {
    let header = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n\
                  WIDTH 1000000000000\nHEIGHT 1\nPOINTS 1000000000000\nDATA binary\n";
    let ply = "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\n\
               property float y\nproperty float z\nend_header\n0 0 0\n";
    assert!(!check_one("pcd claim", header.as_bytes(), |b| read_pcd(b).is_ok()));
    assert!(!check_one("ply claim", ply.as_bytes(), |b| read_ply(b).is_ok()));
}

#[test]
fn image_bags_of_every_container_survive_hostile_bytes() {
    use pushdrag::formats::bag::image_writer::{write_mcap, write_ros1};
    let compressed = Spoil {
        compressed: true,
        ..Spoil::default()
    };
    let mcap = write_mcap(&tiny_bag::messages(true, compressed)).expect("fixture MCAP");
    hammer("image mcap", &mcap, |b| read_bag(b, None).is_ok(), 3000);
    let ros1 = write_ros1(&tiny_bag::messages(false, Spoil::default()), "lz4").expect("fixture");
    hammer("ros1 lz4", &ros1, |b| read_bag(b, None).is_ok(), 3000);
    let plain = write_ros1(&tiny_bag::messages(false, Spoil::default()), "none").expect("fixture");
    hammer("ros1 none", &plain, |b| read_bag(b, None).is_ok(), 3000);
}

/// A `.db3` is read through SQLite from its file: each variant is written to a file of this
/// thread's own, then read.
fn read_db3(bytes: &[u8]) -> bool {
    let path = std::env::temp_dir().join(format!(
        "pushdrag-robustness-{}-{:?}.db3",
        std::process::id(),
        std::thread::current().id()
    ));
    if std::fs::write(&path, bytes).is_err() {
        return false;
    }
    let parsed = pushdrag::formats::bag::read_bag_at(&path, None).is_ok();
    let _ = std::fs::remove_file(&path);
    parsed
}

#[test]
fn sqlite3_bags_survive_hostile_bytes() {
    use pushdrag::formats::bag::image_writer::write_sqlite;
    let path =
        std::env::temp_dir().join(format!("pushdrag-db3-fixture-{}.db3", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let compressed = Spoil {
        compressed: true,
        ..Spoil::default()
    };
    write_sqlite(&path, &tiny_bag::messages(true, compressed)).expect("fixture db3");
    let bytes = std::fs::read(&path).expect("fixture reads");
    let _ = std::fs::remove_file(&path);
    hammer_every("db3", &bytes, read_db3, 3000, 7);
}

#[test]
fn an_image_bomb_inside_a_bag_is_refused_at_once() {
    use pushdrag::formats::bag::image_writer::write_mcap;
    let bomb = Spoil {
        compressed: true,
        bomb: true,
        ..Spoil::default()
    };
    let bytes = write_mcap(&tiny_bag::messages(true, bomb)).expect("fixture");
    assert!(!check_one("image bomb", &bytes, |b| read_bag(b, None).is_ok()));
}
