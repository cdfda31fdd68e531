//! The app's "apply to robot", without a window, against a real `pushdrag node` over DDS:
//! the workbench reads the node's parameters, compares the robot's set (A) with the panel's
//! tuning (B) on the shown frame and the season, sends nothing until "apply to robot", then
//! sets them with `set_parameters_atomically` and shows the robot's answer. Everything runs
//! inside the private loopback-only network namespace of tests/live/netns.sh (root): this
//! test binary runs itself again inside one. Ignored tier: runs with `--ignored`, as the
//! other DDS tests (.ci/run).

use pushdrag::app::Action;
use pushdrag::app::ab::{Baseline, compare};
use pushdrag::app::robot::RobotTarget;
use pushdrag::app::workbench::Workbench;
use pushdrag::model::{ParamKey, ParamValue, Params};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

const PATIENCE: Duration = Duration::from_secs(60);
const DOMAIN: u16 = 45;

fn main() {
    let arguments: Vec<String> = std::env::args().collect();
    if !arguments
        .iter()
        .any(|a| a == "--ignored" || a == "--include-ignored")
    {
        println!("app_robot: ignored (needs root; run with --ignored)");
        return;
    }
    if std::env::var("PUSHDRAG_NETNS").as_deref() != Ok("private") {
        // Again, inside a namespace that holds only the loopback.
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/live/netns.sh");
        let status = Command::new(script)
            .arg(std::env::current_exe().expect("this test binary"))
            .arg("--ignored")
            .status()
            .expect("the namespace wrapper runs");
        assert!(
            status.success(),
            "the test inside the namespace failed: {status}"
        );
        return;
    }
    apply_to_robot_is_compared_first_and_sent_only_on_the_click();
    println!("app_robot: ok");
}

/// The node under test, ended (SIGINT) when dropped, so a failed assertion leaves no node.
struct Node(std::process::Child);

impl Node {
    fn stop(&mut self) {
        let _ = Command::new("kill")
            .args(["-INT", &self.0.id().to_string()])
            .status();
        let _ = self.0.wait();
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            self.stop();
        }
    }
}

fn apply_to_robot_is_compared_first_and_sent_only_on_the_click() {
    let scratch = Path::new(env!("CARGO_TARGET_TMPDIR")).join("app_robot");
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).expect("scratch folder");
    let node_log = scratch.join("node.err");
    let mut node = Node(
        Command::new(env!("CARGO_BIN_EXE_pushdrag"))
            .args(["node", "--domain", &DOMAIN.to_string(), "--name", "planner"])
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&node_log).expect("a log file"))
            .spawn()
            .expect("pushdrag node starts"),
    );

    let mut workbench = Workbench::new(Arc::new(|_: &[rerun::log::LogMsg]| {}));
    let sessions = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    workbench.apply(Action::OpenPath(sessions));
    assert!(workbench.wait_for_load(PATIENCE), "the sessions load");
    let fig4a = workbench
        .entries
        .iter()
        .position(|entry| entry.path.ends_with("fig4a-single-push"))
        .expect("the bundled fig4a session");
    workbench.apply(Action::Select(fig4a));
    assert!(workbench.wait_for_load(PATIENCE), "fig4a loads");

    // Linked and read: the robot runs the defaults.
    workbench.apply(Action::ConnectRobot(RobotTarget {
        domain: DOMAIN,
        node: "/planner".to_owned(),
    }));
    let read = |w: &Workbench| w.robot.as_ref().is_some_and(|link| link.params.is_some());
    assert!(
        workbench.wait_for_robot(PATIENCE, read),
        "the robot's parameters read: {:?}",
        workbench.robot.as_ref().map(|link| &link.error)
    );
    let robot = workbench
        .robot
        .as_ref()
        .and_then(|l| l.params.clone())
        .expect("read");
    assert_eq!(robot, Params::default());

    // Tuned in the panel (t_h 6) and compared with the robot's set on the frame: fig4a's
    // horizontal push is a single one under the robot's t_h 4, a zig-zag under 6.
    workbench.apply(Action::SetParam(ParamKey::ThresholdH, ParamValue::Count(6)));
    workbench.apply(Action::SetAb(Some(Baseline::Robot(robot.clone()))));
    let plans = workbench
        .ab_plans()
        .cloned()
        .expect("the robot's set planned");
    let view = workbench.view.as_ref().expect("a view");
    let differing: Vec<_> = compare(view, &plans)
        .into_iter()
        .filter(|c| c.differs())
        .collect();
    assert_eq!(differing.len(), 1, "{differing:?}");
    assert_eq!(
        (
            differing[0].baseline.as_str(),
            differing[0].current.as_str()
        ),
        ("single", "zigzag")
    );
    // And on the season: the tuning asked of it is what differs from the robot's set.
    workbench.apply(Action::LoadSeason);
    let asked = |w: &Workbench| !w.season_busy() && w.season.table.is_some();
    assert!(
        workbench.wait_for_robot(PATIENCE, asked),
        "the season's table"
    );
    assert_eq!(
        workbench.season.asked.as_deref(),
        Some(&[(ParamKey::ThresholdH, ParamValue::Count(6))][..])
    );

    // Nothing was sent: read again, the robot still runs t_h 4, and it logged no change.
    workbench.apply(Action::ReadRobot);
    std::thread::sleep(Duration::from_millis(200));
    assert!(workbench.wait_for_robot(PATIENCE, |w| {
        w.robot.as_ref().is_some_and(|l| l.busy().is_none())
    }));
    assert_eq!(workbench.robot.as_ref().and_then(|l| l.error.clone()), None);
    let robot_now = workbench
        .robot
        .as_ref()
        .and_then(|l| l.params.clone())
        .expect("read");
    assert_eq!(robot_now.t_h, 4);
    let logged = std::fs::read_to_string(&node_log).unwrap_or_default();
    assert!(!logged.contains("parameters set"), "{logged}");

    // The click: the robot takes them, its set is read again, and A/B follows it.
    workbench.apply(Action::ApplyToRobot);
    let answered = |w: &Workbench| {
        w.robot
            .as_ref()
            .is_some_and(|l| l.answer.is_some() && l.busy().is_none())
    };
    assert!(
        workbench.wait_for_robot(PATIENCE, answered),
        "the robot answered: {:?}",
        workbench.robot.as_ref().map(|link| &link.error)
    );
    let link = workbench.robot.as_ref().expect("linked");
    assert_eq!(
        link.error, None,
        "the parameters read again after the apply"
    );
    let answer = link.answer.clone().expect("an answer");
    assert!(answer.successful, "{}", answer.reason);
    assert_eq!(answer.sent.t_h, 6);
    assert_eq!(link.params.as_ref().map(|p| p.t_h), Some(6));
    let now = link.params.clone().expect("read after");
    assert_eq!(
        workbench.ab.as_ref().map(|ab| ab.baseline.clone()),
        Some(Baseline::Robot(now))
    );
    let plans = workbench.ab_plans().cloned().expect("planned");
    let view = workbench.view.as_ref().expect("a view");
    assert!(compare(view, &plans).iter().all(|c| !c.differs()));

    // The node logged the one change the click made.
    node.stop();
    let logged = std::fs::read_to_string(&node_log).unwrap_or_default();
    assert_eq!(
        logged.matches("parameters set: t_h=6").count(),
        1,
        "{logged}"
    );
}
