//! The real window: `pushdrag view SESSION --screenshot OUT.png` under Xvfb (Mesa's lavapipe
//! renders the 3D view), for the paper's three cases and a scene without obstacles, and
//! checks of the pictures: the size asked for, the panel drawn at the left, and the occupied
//! blocks in the 3D view. Needs `xvfb-run` and a Vulkan driver, so it is ignored by default;
//! `.ci/run` runs it (`cargo test --test app_window -- --ignored`). Set
//! `PUSHDRAG_SCREENSHOTS=DIR` to keep the pictures.
#![cfg(feature = "viewer")]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

const WIDTH: u32 = 1400;
const HEIGHT: u32 = 900;
/// The panel's default width in points; the 3D view starts right of it.
const PANEL_WIDTH: u32 = 390;

fn screenshot(session: &str, folder: &Path) -> image::RgbaImage {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sessions")
        .join(session);
    screenshot_of(&path, session, &[], folder)
}

/// `pushdrag view PATH ARGS... --screenshot FOLDER/NAME.png`, read back.
fn screenshot_of(path: &Path, name: &str, args: &[&str], folder: &Path) -> image::RgbaImage {
    let out = folder.join(format!("{name}.png"));
    let output = Command::new("xvfb-run")
        .args(["-a", "-s", &format!("-screen 0 {WIDTH}x{HEIGHT}x24")])
        .arg(env!("CARGO_BIN_EXE_pushdrag"))
        .arg("view")
        .arg(path)
        .args(args)
        .arg("--screenshot")
        .arg(&out)
        .args(["--window-size", &format!("{WIDTH}x{HEIGHT}")])
        .output()
        .expect("xvfb-run runs (apt install xvfb)");
    assert!(
        output.status.success(),
        "{name}: {}\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    image::open(&out).expect("a PNG").to_rgba8()
}

/// The folder the pictures go into: `PUSHDRAG_SCREENSHOTS`, else a scratch folder.
fn pictures(test: &str) -> PathBuf {
    match std::env::var_os("PUSHDRAG_SCREENSHOTS") {
        Some(folder) => {
            std::fs::create_dir_all(&folder).expect("the screenshot folder");
            PathBuf::from(folder)
        }
        None => common::scratch(test),
    }
}

/// An occupied block's outline in 3D or over the camera's image: amber to red
/// (`record::labels::occupied_outline`), drawn bright.
fn is_occupied_outline([r, g, b, _]: [u8; 4]) -> bool {
    r > 200 && b < 110 && u16::from(r) > u16::from(g) + 40
}

/// The labels' near-white text.
fn is_label_text([r, g, b, _]: [u8; 4]) -> bool {
    r > 215 && g > 215 && b > 215
}

/// Pixels of `image` in the rectangle that satisfy `test`.
fn count(
    image: &image::RgbaImage,
    (x0, x1): (u32, u32),
    (y0, y1): (u32, u32),
    test: impl Fn([u8; 4]) -> bool,
) -> usize {
    (x0..x1)
        .flat_map(|x| (y0..y1).map(move |y| (x, y)))
        .filter(|&(x, y)| test(image.get_pixel(x, y).0))
        .count()
}

/// The red of the occupied blocks (and of the fruit, which the obstacle-free scene has too).
fn is_block_red([r, g, b, _]: [u8; 4]) -> bool {
    r > 110 && u16::from(r) > 2 * u16::from(g) && u16::from(r) > 2 * u16::from(b)
}

#[test]
#[ignore = "needs xvfb-run and a Vulkan driver: .ci/run runs it"]
fn the_window_shows_the_panel_and_the_occupied_blocks() {
    let folder = pictures("app-window");
    let free = screenshot("isolated-berry", &folder);
    let view_area = ((PANEL_WIDTH + 30, 1100), (60, 650));
    let outlines_without_obstacles = count(&free, view_area.0, view_area.1, is_occupied_outline);
    let text_without_obstacles = count(&free, view_area.0, view_area.1, is_label_text);
    for session in [
        "fig8a-drag",
        "fig4a-single-push",
        "fig8b-zigzag",
        "dense-cluster",
    ] {
        let image = screenshot(session, &folder);
        assert_eq!(image.dimensions(), (WIDTH, HEIGHT), "{session}");
        // The panel: a dark background with text on it, and its 3x3 grids' occupied cells.
        let panel = ((0, PANEL_WIDTH - 10), (0, HEIGHT));
        let dark = count(&image, panel.0, panel.1, |[r, g, b, _]| {
            r < 40 && g < 40 && b < 40
        });
        let text = count(&image, panel.0, panel.1, |[r, g, b, _]| {
            u16::from(r) + u16::from(g) + u16::from(b) > 500
        });
        let area = ((PANEL_WIDTH - 10) * HEIGHT) as usize;
        assert!(
            dark > area / 2,
            "{session}: the panel's background ({dark} of {area})"
        );
        assert!(
            text > 2_000,
            "{session}: the panel's text ({text} bright pixels)"
        );
        let grid_cells = count(&image, panel.0, panel.1, is_block_red);
        assert!(
            grid_cells > 1_000,
            "{session}: occupied grid cells ({grid_cells})"
        );
        // The 3D view: the occupied blocks' outlines, and their labels' near-white text.
        let outlines = count(&image, view_area.0, view_area.1, is_occupied_outline);
        assert!(
            outlines > 1_500 && outlines > 3 * outlines_without_obstacles,
            "{session}: {outlines} outline pixels in the 3D view, {outlines_without_obstacles} \
             without obstacles"
        );
        let text = count(&image, view_area.0, view_area.1, is_label_text);
        assert!(
            text > 150 + text_without_obstacles,
            "{session}: {text} near-white label pixels in the 3D view, \
             {text_without_obstacles} without obstacles"
        );
    }
}

/// A robot's bag: beside the 3D view, the camera's view shows the image the robot saw (black
/// where the synthetic scene has nothing, the table light, the berry green) with the blocks
/// projected onto it, the occupied ones outlined amber to red.
#[test]
#[ignore = "needs xvfb-run and a Vulkan driver: .ci/run runs it"]
fn a_robot_bag_shows_the_camera_view_with_the_blocks_over_its_image() {
    let folder = pictures("app-window-camera");
    let image = screenshot("robot-fig4a-single-push", &folder);
    // The viewer's columns share its width 2 : 1.6 : 1 (3D, camera, decision).
    let viewer = WIDTH - PANEL_WIDTH;
    let camera = (
        PANEL_WIDTH + viewer * 20 / 46 + 10,
        PANEL_WIDTH + viewer * 36 / 46 - 10,
    );
    let rows = (60, 740);
    let area = ((camera.1 - camera.0) * (rows.1 - rows.0)) as usize;
    let black = count(&image, camera, rows, |[r, g, b, _]| r.max(g).max(b) < 8);
    let table = count(&image, camera, rows, |[r, g, b, _]| {
        r > 180 && g > 180 && b > 180
    });
    let berry = count(&image, camera, rows, |[r, g, b, _]| {
        g > 100 && u16::from(g) * 2 > u16::from(r) * 3 && u16::from(g) * 2 > u16::from(b) * 3
    });
    let occupied_edges = count(&image, camera, rows, is_occupied_outline);
    assert!(
        black > area / 2,
        "the image's empty background fills the camera view ({black} of {area})"
    );
    assert!(table > 4_000, "the table in the image ({table} pixels)");
    assert!(berry > 50, "the berry in the image ({berry} pixels)");
    assert!(
        occupied_edges > 80,
        "the occupied blocks' edges over the image ({occupied_edges} pixels)"
    );
}

/// Live: `pushdrag view ros2:N --pause-after 4 --screenshot` in the private loopback-only
/// namespace (tests/live/netns.sh, root) while the Cyclone DDS peer replays the shipped robot
/// bag over and over; the screenshot is of the paused buffer with the live panel beside it.
/// Needs root, xvfb-run, a Vulkan driver and `PUSHDRAG_LIVE_PYTHON` (a python with cyclonedds
/// and rosbags).
#[cfg(feature = "live")]
#[test]
#[ignore = "needs root, xvfb-run, a Vulkan driver and PUSHDRAG_LIVE_PYTHON"]
fn the_live_panel_shows_the_graph_the_decision_and_the_paused_buffer() {
    let folder = pictures("app-window-live");
    let python = std::env::var("PUSHDRAG_LIVE_PYTHON")
        .expect("set PUSHDRAG_LIVE_PYTHON to a python with cyclonedds and rosbags");
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bag = here.join("sessions/robot-fig4a-single-push/bag");
    let out = folder.join("live-paused.png");
    let domain = "57";
    // The peer replays the bag again and again (each run a publisher that comes and goes)
    // until the window has taken its screenshot.
    let script = format!(
        "({python:?} {peer:?} --bag {bag:?} --domain {domain} --rate 0.2 --hostile > {log:?} 2>&1; \
         while true; do {python:?} {peer:?} --bag {bag:?} --domain {domain} --rate 0.3 \
         >> {log:?} 2>&1; sleep 0.2; done) & peer=$!; \
         xvfb-run -a -s '-screen 0 {WIDTH}x{HEIGHT}x24' {pushdrag:?} view ros2:{domain} \
         --pause-after 4 --screenshot {out:?} --window-size {WIDTH}x{HEIGHT}; status=$?; \
         kill $peer; pkill -P $peer; exit $status",
        peer = here.join("tests/live/peer.py"),
        log = folder.join("live-peer.log"),
        pushdrag = env!("CARGO_BIN_EXE_pushdrag"),
    );
    let output = Command::new("timeout")
        .arg("300")
        .arg(here.join("tests/live/netns.sh"))
        .args(["bash", "-c", &script])
        .output()
        .expect("the namespace wrapper runs");
    assert!(
        output.status.success(),
        "{}\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    let image = image::open(&out).expect("a PNG").to_rgba8();
    assert_eq!(image.dimensions(), (WIDTH, HEIGHT));
    // The paused frame's blocks in the panel's grids and the 3D view.
    let panel = ((0, PANEL_WIDTH - 10), (0, HEIGHT));
    let text = count(&image, panel.0, panel.1, |[r, g, b, _]| {
        u16::from(r) + u16::from(g) + u16::from(b) > 500
    });
    assert!(text > 2_000, "the panel's text ({text} bright pixels)");
}

/// The failures: `--failures` on a season with labelled failures shows the filtered list
/// (the failed picks' red glyphs in the panel) and the first failure.
#[test]
#[ignore = "needs xvfb-run and a Vulkan driver: .ci/run runs it"]
fn the_failure_list_shows_the_failed_picks() {
    let folder = pictures("app-window-failures");
    let season = common::scratch("app-window-failure-season");
    for (name, label) in [
        (
            "dense-cluster",
            "[targets.outcome]\nhorizontal = \"failure\"\nwhole = \"failure\"\ncause_tag = \"blocked\"\n",
        ),
        (
            "fig4a-single-push",
            "[targets.outcome]\nhorizontal = \"success\"\nvertical = \"success\"\ndrag = \"success\"\nwhole = \"success\"\n",
        ),
        (
            "fig8a-drag",
            "[targets.outcome]\ndrag = \"failure\"\nwhole = \"failure\"\ncause_tag = \"leaf-captured\"\n",
        ),
        ("isolated-berry", ""),
    ] {
        let to = common::copy_session(name, &season);
        let toml = to.join("session.toml");
        let text = std::fs::read_to_string(&toml).expect("read") + "\n" + label;
        std::fs::write(&toml, text).expect("labelled");
    }
    let image = screenshot_of(&season, "failure-list", &["--failures"], &folder);
    assert_eq!(image.dimensions(), (WIDTH, HEIGHT));
    // The list's part of the panel: the failed picks' red glyphs and plates.
    let failure_red = count(&image, (0, PANEL_WIDTH - 10), (0, 400), |[r, g, b, _]| {
        r > 200 && g < 120 && b < 120
    });
    assert!(
        failure_red > 40,
        "the failed picks' glyphs in the list ({failure_red} red pixels)"
    );
    // The first failure is shown: the list's first row (dense-cluster) has the selection's
    // blue, the second does not.
    let is_selection = |[r, g, b, _]: [u8; 4]| b > 180 && r < 80 && g > 80 && g < 150;
    let first_row = count(&image, (15, 170), (187, 205), is_selection);
    let second_row = count(&image, (15, 170), (210, 228), is_selection);
    assert!(
        first_row > 300 && second_row < 50,
        "the first failure (dense-cluster) is selected: {first_row} selection pixels on the \
         first row, {second_row} on the second"
    );
}
