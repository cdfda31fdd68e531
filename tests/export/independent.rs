//! The independent readers of `export`'s files (ignored: they need g++, libpcl-dev and a
//! python with plyfile): PCL 1.13's `PCDReader` into `pcl::PointXYZRGB` and `plyfile` read
//! every point within 1 mm of the cloud the planner uses and every colour exactly.

use super::common;
use super::{GENERATED, Generated, export, finite, generate, planned_cloud};
use std::path::{Path, PathBuf};

/// The C++ reader: PCL's `PCDReader` into `pcl::PointCloud<pcl::PointXYZRGB>`, printing
/// `width height points is_dense`, then `x y z r g b` a point.
const PCL_READER: &str = r#"
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <cstdio>
int main(int argc, char **argv) {
  if (argc != 2) { std::fprintf(stderr, "usage: read_pcd FILE.pcd\n"); return 2; }
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  pcl::PCDReader reader;
  if (reader.read(argv[1], cloud) != 0) { std::fprintf(stderr, "PCL cannot read %s\n", argv[1]); return 1; }
  std::printf("%u %u %zu %d\n", cloud.width, cloud.height, cloud.size(), cloud.is_dense ? 1 : 0);
  for (const auto &p : cloud.points)
    std::printf("%.9g %.9g %.9g %u %u %u\n", p.x, p.y, p.z, unsigned(p.r), unsigned(p.g), unsigned(p.b));
  return 0;
}
"#;

/// The plyfile reader: the vertex element's properties, then `x y z red green blue` a vertex.
const PLYFILE_READER: &str = r#"
import sys
from plyfile import PlyData
ply = PlyData.read(sys.argv[1])
vertex = ply["vertex"]
print(ply.text, " ".join(p.name for p in vertex.properties), vertex.count)
for v in vertex.data:
    print("%.9g %.9g %.9g %d %d %d" % (v["x"], v["y"], v["z"], v["red"], v["green"], v["blue"]))
"#;

/// The compiled PCL reader, built once per source text under the target folder.
fn pcl_reader() -> PathBuf {
    let folder = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pcl-reader");
    std::fs::create_dir_all(&folder).expect("a folder");
    let source = folder.join("read_pcd.cpp");
    let binary = folder.join("read_pcd");
    let unchanged = std::fs::read_to_string(&source).is_ok_and(|text| text == PCL_READER);
    if unchanged && binary.is_file() {
        return binary;
    }
    std::fs::write(&source, PCL_READER).expect("written");
    let built = std::process::Command::new("g++")
        .args([
            "-O1",
            "-std=c++17",
            "-I/usr/include/pcl-1.13",
            "-I/usr/include/eigen3",
        ])
        .arg(&source)
        .args(["-lpcl_io", "-lpcl_common", "-o"])
        .arg(&binary)
        .output()
        .expect("g++ runs (install g++ and libpcl-dev)");
    assert!(
        built.status.success(),
        "the PCL reader does not build: {}",
        String::from_utf8_lossy(&built.stderr)
    );
    binary
}

/// The points an independent reader printed after its first line.
fn printed_points(text: &str) -> Vec<([f32; 3], [u8; 3])> {
    text.lines()
        .skip(1)
        .map(|line| {
            let values: Vec<&str> = line.split(' ').collect();
            let number = |i: usize| values[i].parse::<f32>().expect("a number");
            let channel = |i: usize| values[i].parse::<u8>().expect("a channel");
            (
                [number(0), number(1), number(2)],
                [channel(3), channel(4), channel(5)],
            )
        })
        .collect()
}

/// The inputs of the independent tier: the generated ones, and the shared bags when
/// `PUSHDRAG_INTEROP_DATA` names them.
fn independent_inputs() -> Vec<(String, Generated)> {
    let mut inputs: Vec<(String, Generated)> = GENERATED
        .iter()
        .map(|(name, args)| (name.to_string(), generate("independent", name, args)))
        .collect();
    if let Some(data) = std::env::var_os("PUSHDRAG_INTEROP_DATA") {
        let folder = Path::new(&data).join("realsense_ros");
        for bag in ["d435_drag_mcap", "d435_single_db3", "d435_zigzag.bag"] {
            let stem = bag.trim_end_matches(".bag");
            let truth = folder.join(format!("{stem}.truth.json"));
            let truth = serde_json::from_slice(&std::fs::read(&truth).expect("a truth file"))
                .expect("truth is JSON");
            inputs.push((
                bag.to_owned(),
                Generated {
                    bag: folder.join(bag),
                    truth,
                },
            ));
        }
    }
    inputs
}

#[test]
#[ignore = "needs g++, libpcl-dev and PUSHDRAG_PYTHON with plyfile; run with --ignored"]
fn pcl_and_plyfile_read_what_the_planner_uses() {
    let python =
        std::env::var_os("PUSHDRAG_PYTHON").expect("set PUSHDRAG_PYTHON to a python with plyfile");
    let reader = pcl_reader();
    let scratch = common::scratch("export-independent");
    let script = scratch.join("read_ply.py");
    std::fs::write(&script, PLYFILE_READER).expect("written");
    for (name, input) in independent_inputs() {
        let frames = input.truth["frames"].as_array().expect("frames").len();
        for frame in 0..frames {
            let place = format!("{name} frame {frame}");
            let frame_text = frame.to_string();
            let pcd = scratch.join(format!("{name}-{frame}.pcd"));
            let ply = scratch.join(format!("{name}-{frame}.ply"));
            for out in [&pcd, &ply] {
                export(
                    &input.bag,
                    &["--frame", &frame_text, "-o", &out.to_string_lossy()],
                );
            }
            let planned = planned_cloud(&input.bag, frame);
            let (width, height) = planned.organized.expect("organized");
            let colours = planned.colours.clone().expect("colour");
            // PCL: the grid, every point (NaN where there is none) and every colour.
            let run = std::process::Command::new(&reader)
                .arg(&pcd)
                .output()
                .expect("the PCL reader runs");
            let stderr = String::from_utf8_lossy(&run.stderr);
            assert!(run.status.success(), "{place}: {stderr}");
            assert!(
                !stderr.contains("Failed to find match"),
                "{place}: {stderr}"
            );
            let text = String::from_utf8_lossy(&run.stdout);
            let first = text.lines().next().unwrap_or_default();
            assert_eq!(
                first,
                format!("{width} {height} {} 0", planned.len()),
                "{place}: PCL's width height points is_dense"
            );
            let read = printed_points(&text);
            assert_eq!(read.len(), planned.len());
            let mut nan_kept = 0;
            for (index, ((position, colour), expected)) in
                read.iter().zip(&planned.positions).enumerate()
            {
                if finite(expected) {
                    let off = (0..3)
                        .map(|axis| (position[axis] - expected[axis]).abs())
                        .fold(0.0f32, f32::max);
                    assert!(off <= 0.001, "{place}: point {index} is {off} m off in PCL");
                } else {
                    assert!(
                        position.iter().any(|v| v.is_nan()),
                        "{place}: point {index}"
                    );
                    nan_kept += 1;
                }
                assert_eq!(
                    *colour, colours[index],
                    "{place}: point {index}'s colour in PCL"
                );
            }
            assert!(nan_kept > 0, "{place}: no-return pixels are NaN points");
            let truth_finite = input.truth["frames"][frame]["finite_points"].as_u64();
            assert_eq!(
                Some((read.len() - nan_kept) as u64),
                truth_finite,
                "{place}: finite points in PCL against the truth"
            );
            // plyfile: the finite points only, in order, with their colours.
            let run = std::process::Command::new(&python)
                .arg(&script)
                .arg(&ply)
                .output()
                .expect("python runs");
            assert!(
                run.status.success(),
                "{place}: {}",
                String::from_utf8_lossy(&run.stderr)
            );
            let text = String::from_utf8_lossy(&run.stdout);
            let first = text.lines().next().unwrap_or_default();
            let keep: Vec<usize> = (0..planned.len())
                .filter(|&i| finite(&planned.positions[i]))
                .collect();
            assert_eq!(
                first,
                format!("False x y z red green blue {}", keep.len()),
                "{place}: plyfile's binary flag is `text`"
            );
            let read = printed_points(&text);
            assert_eq!(read.len(), keep.len());
            for ((position, colour), &index) in read.iter().zip(&keep) {
                let expected = planned.positions[index];
                let off = (0..3)
                    .map(|axis| (position[axis] - expected[axis]).abs())
                    .fold(0.0f32, f32::max);
                assert!(
                    off <= 0.001,
                    "{place}: point {index} is {off} m off in plyfile"
                );
                assert_eq!(*colour, colours[index], "{place}: point {index} in plyfile");
            }
        }
    }
}
