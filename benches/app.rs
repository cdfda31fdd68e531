//! The app's latency on a D435-sized frame (407,040 points with rgb) with 3 targets: from a
//! parameter change in the panel to the new plan handed to the viewer (the log messages
//! flushed into the viewer's channel, as the window feeds it). A threshold (`t_h`) re-plans;
//! a geometry change (`block_margin`) recounts. Goals: 5 ms and 20 ms. An HSI filter change
//! (refilter, recount, the cloud re-sent) is measured too.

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
    let folder = std::env::temp_dir().join(format!("pushdrag-bench-app-{}", std::process::id()));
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
    (workbench, receiver)
}

/// Times `change(n)` for the next `iterations` values of the running count `n` (so each
/// change is a real one); the viewer's channel is drained outside the timing.
fn time_changes(
    workbench: &mut Workbench,
    receiver: &viewer_channel::Receiver,
    changes: &mut u64,
    iterations: u64,
    mut change: impl FnMut(&mut Workbench, u64),
) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iterations {
        *changes += 1;
        let started = Instant::now();
        change(workbench, *changes);
        total += started.elapsed();
        receiver.drain();
    }
    total
}

fn latency(c: &mut Criterion) {
    let (mut workbench, receiver) = workbench();
    receiver.drain();
    let mut changes = 0;
    let mut group = c.benchmark_group("app change to viewer, 407,040 points, 3 targets");
    group.bench_function("threshold t_h (re-plan)", |b| {
        b.iter_custom(|iterations| {
            time_changes(
                &mut workbench,
                &receiver,
                &mut changes,
                iterations,
                |workbench, i| {
                    let t_h = if i % 2 == 0 { 6 } else { 4 };
                    workbench
                        .set_param(ParamKey::ThresholdH, ParamValue::Count(t_h))
                        .expect("valid");
                },
            )
        });
    });
    group.bench_function("geometry block_margin (recount)", |b| {
        b.iter_custom(|iterations| {
            time_changes(
                &mut workbench,
                &receiver,
                &mut changes,
                iterations,
                |workbench, i| {
                    let margin = if i % 2 == 0 { 0.006 } else { 0.005 };
                    workbench
                        .set_param(ParamKey::BlockMargin, ParamValue::Positive(margin))
                        .expect("valid");
                },
            )
        });
    });
    group.bench_function("HSI filter (refilter, recount, re-send the cloud)", |b| {
        b.iter_custom(|iterations| {
            time_changes(
                &mut workbench,
                &receiver,
                &mut changes,
                iterations,
                |workbench, i| {
                    let mut filter = pushdrag::perception::hsi::HsiFilter::default();
                    filter.rules[0].intensity = Some([if i % 2 == 0 { 0.5 } else { 0.45 }, 1.0]);
                    workbench.set_filter(filter);
                },
            )
        });
    });
    group.finish();
    println!(
        "last change: {:?}",
        workbench.last_update.as_ref().map(|u| (u.what, u.elapsed))
    );
}

criterion_group!(benches, latency);
criterion_main!(benches);
