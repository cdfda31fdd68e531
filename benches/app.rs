//! The app's latency on a D435-sized frame (407,040 points with rgb) with 3 targets: from a
//! parameter change in the panel to the new plan handed to the viewer (the log messages
//! flushed into the viewer's channel, as the window feeds it). A threshold (`t_h`) re-plans
//! on the UI thread (goal 5 ms). A geometry change (`block_margin`, recount; goal 20 ms) and
//! an HSI filter change (refilter, recount, the cloud re-sent) run in the background: for
//! those the UI thread's own time is measured too (the change, then every poll until the
//! result is installed; goal 16 ms in all), and the longest single block is printed.
//! While another writer holds the session's lock for 5 s (the very `flock` a second pushdrag
//! process takes), the panel keeps labelling and reading the labels again: the longest
//! stretch the UI thread spends in one frame's work (its actions applied, then `poll`; goal
//! under 16 ms) is what that case reports. Every block's label is shown throughout (the
//! `L` key), and the labels' switch itself is timed on the UI thread.

mod common;

use common::{d435_sized_coloured_cloud, target_at};
use criterion::{Criterion, criterion_group, criterion_main};
use pushdrag::app::Action;
use pushdrag::app::workbench::Workbench;
use pushdrag::formats::pcd::{PcdEncoding, write_pcd};
use pushdrag::model::{ParamKey, ParamValue};
use std::time::{Duration, Instant};

/// The viewer's end of the feed: with the `viewer` feature, the very channel the window gives
/// `re_viewer::App::add_log_receiver`; without it (`--no-default-features --features record`,
/// which builds in release without the viewer stack), a standard channel of the same messages.
#[cfg(feature = "viewer")]
mod viewer_channel {
    use rerun::external::re_log_channel::{self, LogReceiver, LogSource};

    pub struct Receiver(LogReceiver);

    pub fn feed() -> (pushdrag::app::workbench::Feed, Receiver) {
        let (sender, receiver) = re_log_channel::log_channel(LogSource::Sdk);
        let feed: pushdrag::app::workbench::Feed = std::sync::Arc::new(move |messages| {
            for message in messages {
                let _ = sender.send(message.clone().into());
            }
        });
        (feed, Receiver(receiver))
    }

    impl Receiver {
        pub fn drain(&self) {
            while self.0.try_recv().is_ok() {}
        }
    }
}

#[cfg(not(feature = "viewer"))]
mod viewer_channel {
    pub struct Receiver(std::sync::mpsc::Receiver<rerun::log::LogMsg>);

    pub fn feed() -> (pushdrag::app::workbench::Feed, Receiver) {
        let (sender, receiver) = std::sync::mpsc::channel();
        let sender = std::sync::Mutex::new(sender);
        let feed: pushdrag::app::workbench::Feed = std::sync::Arc::new(move |messages| {
            if let Ok(sender) = sender.lock() {
                for message in messages {
                    let _ = sender.send(message.clone());
                }
            }
        });
        (feed, Receiver(receiver))
    }

    impl Receiver {
        pub fn drain(&self) {
            while self.0.try_recv().is_ok() {}
        }
    }
}

/// A session of the D435-sized cloud with three berries, opened as the app opens one.
fn workbench() -> (Workbench, viewer_channel::Receiver) {
    let (feed, receiver) = viewer_channel::feed();
    let mut workbench = Workbench::new(feed);
    let folder = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-app");
    std::fs::create_dir_all(&folder).expect("a scratch folder");
    let cloud = d435_sized_coloured_cloud();
    std::fs::write(
        folder.join("cloud.pcd"),
        write_pcd(&cloud, PcdEncoding::Binary),
    )
    .expect("the cloud written");
    let mut session = String::from("name = \"benchmark\"\n[cloud]\npath = \"cloud.pcd\"\n");
    for (index, (u, v)) in [(300.0, 200.0), (424.0, 240.0), (560.0, 300.0)]
        .into_iter()
        .enumerate()
    {
        let target = target_at(u, v);
        session.push_str(&format!(
            "\n[[targets]]\nid = \"{}\"\ncenter = [{}, {}, {}]\nsize = [{}, {}, {}]\nsource = \"manual\"\n",
            index + 1,
            target.center.x,
            target.center.y,
            target.center.z,
            target.size.x,
            target.size.y,
            target.size.z
        ));
    }
    std::fs::write(folder.join("session.toml"), session).expect("the session written");
    workbench.apply(Action::OpenPath(folder));
    assert!(workbench.wait_for_load(Duration::from_secs(300)), "opened");
    // Measured with every label shown (the occupied blocks' are always logged; the free
    // ones' too, their showing a switch).
    workbench.apply(Action::ShowAllBlockLabels(true));
    (workbench, receiver)
}

/// Times `change(n)` for the next `iterations` values of the running count `n` (so each
/// change is a real one), until its log is in the viewer's channel; the channel is drained
/// outside the timing.
fn time_changes(
    workbench: &mut Workbench,
    receiver: &viewer_channel::Receiver,
    changes: &mut u64,
    iterations: u64,
    ui_only: bool,
    mut change: impl FnMut(&mut Workbench, u64),
) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iterations {
        *changes += 1;
        let started = Instant::now();
        change(workbench, *changes);
        let on_ui_thread = started.elapsed();
        // The app hands its log over without waiting; the latency runs until it is in the
        // viewer's channel.
        workbench.flush_viewer();
        total += if ui_only {
            on_ui_thread
        } else {
            started.elapsed()
        };
        receiver.drain();
    }
    total
}

/// The UI thread's time and the whole latency of background changes, as `time_changes`; the
/// thread polls every 200 µs, as a window repainting while a job runs would.
struct Background {
    ui: Duration,
    latency: Duration,
    /// Every single stretch the UI thread spent in a call (the change, each poll).
    blocks: Vec<Duration>,
}

fn time_background_changes(
    workbench: &mut Workbench,
    receiver: &viewer_channel::Receiver,
    changes: &mut u64,
    iterations: u64,
    mut change: impl FnMut(&mut Workbench, u64),
) -> Background {
    let mut measured = Background {
        ui: Duration::ZERO,
        latency: Duration::ZERO,
        blocks: Vec::new(),
    };
    for _ in 0..iterations {
        *changes += 1;
        let started = Instant::now();
        change(workbench, *changes);
        let mut block = started.elapsed();
        measured.ui += block;
        measured.blocks.push(block);
        loop {
            let polled = Instant::now();
            workbench.poll();
            let done = !workbench.is_retuning();
            block = polled.elapsed();
            measured.ui += block;
            measured.blocks.push(block);
            if done {
                break;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        workbench.flush_viewer();
        measured.latency += started.elapsed();
        receiver.drain();
    }
    measured
}

/// How long the other writer holds the session's lock.
const LOCK_HELD: Duration = Duration::from_secs(5);

/// The bench session's file.
fn session_file() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-app/session.toml")
}

/// One run of the app's frames (every 5 ms: the panel's actions of that frame applied, then
/// `poll`) while another writer holds the session's lock for [`LOCK_HELD`], until every save
/// asked for meanwhile is answered; returns the longest frame's work on the UI thread.
fn longest_frame_while_locked(
    workbench: &mut Workbench,
    receiver: &viewer_channel::Receiver,
) -> Duration {
    let (held, is_held) = std::sync::mpsc::channel();
    let holder = std::thread::spawn(move || {
        let lock = pushdrag::store::SessionLock::acquire(&session_file()).expect("locked");
        held.send(()).expect("told");
        std::thread::sleep(LOCK_HELD);
        drop(lock);
    });
    is_held.recv().expect("the lock is held");
    let started = Instant::now();
    let mut longest = Duration::ZERO;
    let mut frame: u64 = 0;
    while started.elapsed() < LOCK_HELD + Duration::from_millis(500) || workbench.disk_busy() {
        frame += 1;
        let target = ((frame / 50) % 3 + 1).to_string();
        let actions = match frame % 50 {
            0 => vec![Action::EditOutcome {
                target,
                outcome: pushdrag::formats::session::Outcome {
                    whole: if frame.is_multiple_of(100) {
                        pushdrag::formats::session::StageOutcome::Success
                    } else {
                        pushdrag::formats::session::StageOutcome::Failure
                    },
                    ..Default::default()
                },
                typing: false,
            }],
            10 | 12 | 14 => vec![Action::EditOutcome {
                target,
                outcome: pushdrag::formats::session::Outcome {
                    note: format!("typed in frame {frame}"),
                    ..Default::default()
                },
                typing: true,
            }],
            25 => vec![Action::ReloadLabels],
            40 => vec![Action::FlushOutcome],
            _ => Vec::new(),
        };
        let frame_started = Instant::now();
        workbench.apply_all(actions);
        workbench.poll();
        longest = longest.max(frame_started.elapsed());
        receiver.drain();
        std::thread::sleep(Duration::from_millis(5));
    }
    holder.join().expect("the holder ran");
    longest
}

/// A change made to the workbench, given the running count.
type ChangeFn = dyn Fn(&mut Workbench, u64);

fn latency(c: &mut Criterion) {
    let (mut workbench, receiver) = workbench();
    receiver.drain();
    let mut changes = 0;
    let mut group = c.benchmark_group("app change to viewer, 407,040 points, 3 targets");
    for ui_only in [false, true] {
        let label = if ui_only {
            "threshold t_h (re-plan): UI thread"
        } else {
            "threshold t_h (re-plan)"
        };
        group.bench_function(label, |b| {
            b.iter_custom(|iterations| {
                time_changes(
                    &mut workbench,
                    &receiver,
                    &mut changes,
                    iterations,
                    ui_only,
                    |workbench, i| {
                        let t_h = if i % 2 == 0 { 6 } else { 4 };
                        workbench
                            .set_param(ParamKey::ThresholdH, ParamValue::Count(t_h))
                            .expect("valid");
                    },
                )
            });
        });
    }
    // The labels' switch (the `L` key): on the UI thread, a static component per target.
    group.bench_function("every block's label shown or hidden: UI thread", |b| {
        b.iter_custom(|iterations| {
            let mut ui = Duration::ZERO;
            for _ in 0..iterations {
                changes += 1;
                let started = Instant::now();
                workbench.apply(Action::ShowAllBlockLabels(changes.is_multiple_of(2)));
                ui += started.elapsed();
                workbench.flush_viewer();
                receiver.drain();
            }
            workbench.apply(Action::ShowAllBlockLabels(true));
            ui
        });
    });
    let mut blocks: Vec<Duration> = Vec::new();
    let geometry = |workbench: &mut Workbench, i: u64| {
        let margin = if i.is_multiple_of(2) { 0.006 } else { 0.005 };
        workbench
            .set_param(ParamKey::BlockMargin, ParamValue::Positive(margin))
            .expect("valid");
    };
    let filter = |workbench: &mut Workbench, i: u64| {
        let mut filter = pushdrag::perception::hsi::HsiFilter::default();
        filter.rules[0].intensity = Some([if i.is_multiple_of(2) { 0.5 } else { 0.45 }, 1.0]);
        workbench.set_filter(filter);
    };
    let changes_of: [(&str, &ChangeFn); 2] = [
        ("geometry block_margin (recount)", &geometry),
        ("HSI filter (refilter, recount, re-send the cloud)", &filter),
    ];
    for (name, change) in changes_of {
        for ui_only in [false, true] {
            let label = if ui_only {
                format!("{name}: UI thread")
            } else {
                name.to_owned()
            };
            group.bench_function(label, |b| {
                b.iter_custom(|iterations| {
                    let measured = time_background_changes(
                        &mut workbench,
                        &receiver,
                        &mut changes,
                        iterations,
                        change,
                    );
                    blocks.extend(
                        measured
                            .blocks
                            .iter()
                            .filter(|b| **b > Duration::from_micros(50)),
                    );
                    if ui_only {
                        measured.ui
                    } else {
                        measured.latency
                    }
                });
            });
        }
    }
    group.finish();
    blocks.sort_unstable();
    let at = |fraction: f64| {
        blocks
            .get(((blocks.len() as f64 * fraction) as usize).min(blocks.len().saturating_sub(1)))
            .copied()
            .unwrap_or_default()
    };
    println!(
        "UI thread's blocks over 50 us on background changes: {}, median {:?}, 99th percentile \
         {:?}, longest {:?}, over 16 ms: {}",
        blocks.len(),
        at(0.5),
        at(0.99),
        blocks.last().copied().unwrap_or_default(),
        blocks
            .iter()
            .filter(|b| **b > Duration::from_millis(16))
            .count()
    );
    println!(
        "last change: {:?}",
        workbench.last_update.as_ref().map(|u| (u.what, u.elapsed))
    );

    // Each sample is one 5 s run; what it reports is that run's longest frame (criterion's
    // iteration count is ignored: the time given back is the longest frame per iteration).
    let mut group = c.benchmark_group("app UI thread while another writer holds the lock 5 s");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(1));
    let mut longest_frames: Vec<Duration> = Vec::new();
    group.bench_function("labels saved and read again: longest frame", |b| {
        b.iter_custom(|iterations| {
            let longest = longest_frame_while_locked(&mut workbench, &receiver);
            longest_frames.push(longest);
            longest * u32::try_from(iterations).unwrap_or(u32::MAX)
        });
    });
    group.finish();
    let errors: Vec<_> = workbench.messages.iter().filter(|m| m.is_error).collect();
    println!(
        "UI thread's longest frame while the lock was held 5 s, over {} runs: {:?} (goal under \
         16 ms; errors said: {}); each run's: {:?}",
        longest_frames.len(),
        longest_frames.iter().max().copied().unwrap_or_default(),
        errors.len(),
        longest_frames
    );
}

criterion_group!(benches, latency);
criterion_main!(benches);
