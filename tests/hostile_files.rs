//! Paths that are not what they claim: a FIFO (opening it waits for a writer forever), a
//! device (`/dev/zero` never ends), a bag folder whose `metadata.yaml` lists one file a
//! hundred thousand times. Each is refused in one line, at once.

mod common;

use common::bounded::run_bounded;
use std::path::Path;
use std::process::Command;

fn make_fifo(path: &Path) {
    let status = Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs");
    assert!(status.success(), "mkfifo {}", path.display());
}

fn symlink(target: &str, link: &Path) {
    std::os::unix::fs::symlink(target, link).expect("symlink");
}

/// Defect: `info` and `plan --cloud` on a FIFO blocked in `open` for ever.
#[test]
fn a_fifo_is_refused_without_waiting_for_a_writer() {
    let folder = common::scratch("hostile-fifo");
    let fifo = folder.join("cloud.pcd");
    make_fifo(&fifo);
    let fifo_text = fifo.to_string_lossy();
    for args in [
        vec!["info", &fifo_text],
        vec![
            "plan",
            "--cloud",
            &fifo_text,
            "--target",
            "0,0,0,0.03,0.03,0.04",
        ],
    ] {
        run_bounded(&args, &[]).assert_refused(&["cloud.pcd", "not a regular file"]);
    }
}

/// Defect: a PCD linked to `/dev/zero` was read until memory ran out ("cannot read: out of
/// memory" after asking for gigabytes).
#[test]
fn a_device_is_refused_before_reading() {
    let folder = common::scratch("hostile-device");
    let device = folder.join("cloud.pcd");
    symlink("/dev/zero", &device);
    run_bounded(&["info", &device.to_string_lossy()], &[])
        .assert_refused(&["cloud.pcd", "not a regular file"]);
}

/// A bag folder whose parts are a FIFO, or a device, or one file listed again and again.
#[test]
fn a_bag_folder_listing_a_fifo_a_device_or_one_file_many_times_is_refused() {
    let folder = common::scratch("hostile-bag-parts");
    let metadata = |names: &[String]| {
        let mut text = String::from(
            "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n  \
             relative_file_paths:\n",
        );
        for name in names {
            text.push_str(&format!("  - {name}\n"));
        }
        text
    };

    let fifo_bag = folder.join("fifo");
    std::fs::create_dir_all(&fifo_bag).expect("folder");
    make_fifo(&fifo_bag.join("bag_0.mcap"));
    std::fs::write(
        fifo_bag.join("metadata.yaml"),
        metadata(&["bag_0.mcap".into()]),
    )
    .expect("write");
    run_bounded(&["info", &fifo_bag.to_string_lossy()], &[])
        .assert_refused(&["bag_0.mcap", "not a regular file"]);

    let device_bag = folder.join("device");
    std::fs::create_dir_all(&device_bag).expect("folder");
    symlink("/dev/zero", &device_bag.join("bag_0.db3"));
    std::fs::write(
        device_bag.join("metadata.yaml"),
        metadata(&["bag_0.db3".into()]),
    )
    .expect("write");
    run_bounded(&["info", &device_bag.to_string_lossy()], &[])
        .assert_refused(&["bag_0.db3", "not a regular file"]);

    // One real bag file listed 100,000 times: it would be walked, and counted, each time.
    let repeated = folder.join("repeated");
    std::fs::create_dir_all(&repeated).expect("folder");
    let synth = folder.join("synth");
    let synth_text = synth.to_string_lossy();
    run_bounded(
        &[
            "synth",
            "--scenario",
            "isolated-berry",
            "--frames",
            "1",
            "--out",
            &synth_text,
        ],
        &[],
    )
    .assert_success();
    std::fs::copy(synth.join("cloud.mcap"), repeated.join("bag_0.mcap")).expect("copy");
    let names = vec!["bag_0.mcap".to_owned(); 100_000];
    std::fs::write(repeated.join("metadata.yaml"), metadata(&names)).expect("write");
    run_bounded(&["info", &repeated.to_string_lossy()], &[])
        .assert_refused(&["metadata.yaml", "lists `bag_0.mcap` more than once"]);
}

/// A session whose cloud is a FIFO: `plan SESSION` is refused, naming it.
#[test]
fn a_session_whose_cloud_is_a_fifo_is_refused() {
    let folder = common::scratch("hostile-session-fifo").join("s");
    let synth = run_bounded(
        &[
            "synth",
            "--scenario",
            "isolated-berry",
            "--out",
            &folder.to_string_lossy(),
        ],
        &[],
    );
    synth.assert_success();
    std::fs::remove_file(folder.join("cloud.pcd")).expect("remove");
    make_fifo(&folder.join("cloud.pcd"));
    run_bounded(&["plan", &folder.to_string_lossy()], &[])
        .assert_refused(&["cloud.pcd", "not a regular file"]);
}

/// A session file or an occupancy file nested a hundred thousand deep: the parsers' recursion
/// limits refuse them in one line, never a stack overflow.
#[test]
fn files_nested_past_the_parsers_recursion_limits_are_refused() {
    let folder = common::scratch("hostile-nesting");
    let session = folder.join("s");
    std::fs::create_dir_all(&session).expect("folder");
    let depth = 100_000;
    std::fs::write(
        session.join("session.toml"),
        format!(
            "name = \"deep\"\ndescription = \"\"\nv = {}{}\n",
            "[".repeat(depth),
            "]".repeat(depth)
        ),
    )
    .expect("write");
    run_bounded(&["plan", &session.to_string_lossy()], &[])
        .assert_refused(&["session.toml", "recursion"]);
    let occupancy = folder.join("deep.json");
    std::fs::write(
        &occupancy,
        format!("{}1{}", "{\"target\":".repeat(depth), "}".repeat(depth)),
    )
    .expect("write");
    run_bounded(&["plan", "--occupancy", &occupancy.to_string_lossy()], &[])
        .assert_refused(&["deep.json"]);
}
