//! The app's background job runner: a job carries its inputs onto a thread of its own and
//! hands back what it computed through the runner that started it. A runner runs one job at a
//! time: starting another supersedes it (its cancel flag is set and whatever it still hands
//! back is dropped, checked by generation), so a result only ever lands for the job asked for
//! last. The runner knows nothing of the workbench: whoever installs a result checks that the
//! user changed nothing meanwhile.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A job that could not be started.
#[derive(Debug, thiserror::Error)]
#[error("cannot start a background job: {0}")]
pub struct StartError(#[from] std::io::Error);

/// What the job running now says it is doing, and since when it runs (for the panel).
#[derive(Clone, Debug)]
pub struct Progress {
    what: Arc<Mutex<String>>,
    started: Instant,
}

impl Progress {
    /// What the job says it is doing now.
    pub fn what(&self) -> String {
        self.what
            .lock()
            .map(|text| text.clone())
            .unwrap_or_default()
    }

    /// When the job started.
    pub fn started(&self) -> Instant {
        self.started
    }
}

/// What a running job sees: whether it was cancelled (superseded or stopped), where to say
/// what it does now, and where to hand back what it computed.
pub struct JobContext<T> {
    generation: u64,
    cancelled: Arc<AtomicBool>,
    what: Arc<Mutex<String>>,
    sender: Sender<Handed<T>>,
}

impl<T> JobContext<T> {
    /// Whether the job should stop (another was started, or it was cancelled).
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    /// Says what the job does now.
    pub fn say(&self, what: impl Into<String>) {
        if let Ok(mut text) = self.what.lock() {
            *text = what.into();
        }
    }

    /// Hands back one part of a streamed result; false when the job should stop (cancelled,
    /// or the runner is gone).
    pub fn send(&self, part: T) -> bool {
        !self.is_cancelled() && self.hand(Handing::Part(part))
    }

    fn hand(&self, handing: Handing<T>) -> bool {
        self.sender
            .send(Handed {
                generation: self.generation,
                handing,
            })
            .is_ok()
    }
}

enum Handing<T> {
    /// One part of a streamed result; more may follow.
    Part(T),
    /// The job's one result: it has ended.
    Last(T),
    /// A streaming job has ended.
    Ended,
}

struct Handed<T> {
    generation: u64,
    handing: Handing<T>,
}

struct Running {
    generation: u64,
    cancelled: Arc<AtomicBool>,
    progress: Progress,
}

/// Runs one background job at a time, handing back what the latest one computed.
pub struct JobRunner<T> {
    thread_name: &'static str,
    generation: u64,
    running: Option<Running>,
    sender: Sender<Handed<T>>,
    receiver: Receiver<Handed<T>>,
}

impl<T: Send + 'static> JobRunner<T> {
    /// A runner whose jobs run on threads named `thread_name`.
    pub fn new(thread_name: &'static str) -> JobRunner<T> {
        let (sender, receiver) = channel();
        JobRunner {
            thread_name,
            generation: 0,
            running: None,
            sender,
            receiver,
        }
    }

    /// Starts `job`, which returns its one result (the job running now is superseded).
    pub fn start(
        &mut self,
        what: impl Into<String>,
        job: impl FnOnce(&JobContext<T>) -> T + Send + 'static,
    ) -> Result<(), StartError> {
        self.spawn(what.into(), move |context: &JobContext<T>| {
            let result = job(context);
            context.hand(Handing::Last(result));
        })
    }

    /// Starts `job`, which hands back its result in parts through [`JobContext::send`]
    /// (the job running now is superseded).
    pub fn start_streaming(
        &mut self,
        what: impl Into<String>,
        job: impl FnOnce(&JobContext<T>) + Send + 'static,
    ) -> Result<(), StartError> {
        self.spawn(what.into(), move |context: &JobContext<T>| {
            job(context);
            context.hand(Handing::Ended);
        })
    }

    fn spawn(
        &mut self,
        what: String,
        job: impl FnOnce(&JobContext<T>) + Send + 'static,
    ) -> Result<(), StartError> {
        self.cancel();
        self.generation += 1;
        let cancelled = Arc::new(AtomicBool::new(false));
        let what = Arc::new(Mutex::new(what));
        let context = JobContext {
            generation: self.generation,
            cancelled: cancelled.clone(),
            what: what.clone(),
            sender: self.sender.clone(),
        };
        std::thread::Builder::new()
            .name(self.thread_name.to_owned())
            .spawn(move || job(&context))?;
        self.running = Some(Running {
            generation: self.generation,
            cancelled,
            progress: Progress {
                what,
                started: Instant::now(),
            },
        });
        Ok(())
    }

    /// Cancels the job running now: it is asked to stop, and what it still hands back is
    /// dropped.
    pub fn cancel(&mut self) {
        if let Some(running) = self.running.take() {
            running.cancelled.store(true, Ordering::Relaxed);
        }
    }

    /// Whether a job runs (it has not handed back its last result yet).
    pub fn is_running(&self) -> bool {
        self.running.is_some()
    }

    /// What the job running now says, and since when it runs.
    pub fn progress(&self) -> Option<&Progress> {
        self.running.as_ref().map(|running| &running.progress)
    }

    /// What the current job handed back and was not taken yet, without waiting.
    pub fn try_take(&mut self) -> Option<T> {
        loop {
            let handed = self.receiver.try_recv().ok()?;
            if let Some(result) = self.accept(handed) {
                return Some(result);
            }
        }
    }

    /// [`JobRunner::try_take`], waiting at most `timeout` while a job runs.
    pub fn take_within(&mut self, timeout: Duration) -> Option<T> {
        let deadline = Instant::now() + timeout;
        while self.running.is_some() {
            let left = deadline.saturating_duration_since(Instant::now());
            let handed = match self.receiver.recv_timeout(left) {
                Ok(handed) => handed,
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => return None,
            };
            if let Some(result) = self.accept(handed) {
                return Some(result);
            }
        }
        self.try_take()
    }

    /// The result in `handed` when it is the current job's (a superseded job's is dropped).
    fn accept(&mut self, handed: Handed<T>) -> Option<T> {
        let current = self
            .running
            .as_ref()
            .is_some_and(|running| running.generation == handed.generation);
        if !current {
            return None;
        }
        match handed.handing {
            Handing::Part(part) => Some(part),
            Handing::Last(result) => {
                self.running = None;
                Some(result)
            }
            Handing::Ended => {
                self.running = None;
                None
            }
        }
    }
}

impl<T> Drop for JobRunner<T> {
    /// A runner going away stops its job.
    fn drop(&mut self) {
        if let Some(running) = &self.running {
            running.cancelled.store(true, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc::sync_channel;

    const PATIENCE: Duration = Duration::from_secs(10);

    #[test]
    fn app_job_hands_back_its_result_once() {
        let mut runner = JobRunner::new("test-job");
        runner.start("adding", |_| 2 + 2).expect("started");
        assert!(runner.is_running());
        assert_eq!(runner.take_within(PATIENCE), Some(4));
        assert!(!runner.is_running());
        assert_eq!(runner.try_take(), None);
    }

    #[test]
    fn app_job_superseded_hands_back_nothing() {
        let mut runner = JobRunner::new("test-job");
        let (release, released) = sync_channel::<()>(0);
        let (told, was_told) = channel::<bool>();
        runner
            .start("the first", move |context: &JobContext<&str>| {
                released.recv().ok();
                told.send(context.is_cancelled()).ok();
                "first"
            })
            .expect("started");
        runner.start("the second", |_| "second").expect("started");
        release.send(()).expect("the first job waits");
        assert_eq!(was_told.recv_timeout(PATIENCE), Ok(true), "told to stop");
        assert_eq!(runner.take_within(PATIENCE), Some("second"));
        assert_eq!(runner.take_within(Duration::from_millis(50)), None);
    }

    #[test]
    fn app_job_cancelled_hands_back_nothing_and_stops_streaming() {
        let mut runner = JobRunner::new("test-job");
        let (release, released) = sync_channel::<()>(0);
        let (stopped, said_stop) = channel::<usize>();
        runner
            .start_streaming("counting", move |context: &JobContext<usize>| {
                let mut sent = 0;
                while context.send(sent) {
                    sent += 1;
                    if sent == 3 {
                        released.recv().ok();
                    }
                }
                stopped.send(sent).ok();
            })
            .expect("started");
        let parts: Vec<usize> = (0..3)
            .filter_map(|_| runner.take_within(PATIENCE))
            .collect();
        assert_eq!(parts, [0, 1, 2]);
        runner.cancel();
        release.send(()).expect("the job waits");
        assert_eq!(said_stop.recv_timeout(PATIENCE), Ok(3), "it stops at once");
        assert!(!runner.is_running());
        assert_eq!(
            runner.try_take(),
            None,
            "what it sent after the cancel is dropped"
        );
    }

    #[test]
    fn app_job_streaming_ends_when_the_job_returns() {
        let mut runner = JobRunner::new("test-job");
        runner
            .start_streaming("two parts", |context: &JobContext<u8>| {
                context.say("the first part");
                context.send(1);
                context.send(2);
            })
            .expect("started");
        assert_eq!(runner.take_within(PATIENCE), Some(1));
        assert_eq!(runner.take_within(PATIENCE), Some(2));
        assert_eq!(runner.take_within(PATIENCE), None);
        assert!(!runner.is_running());
    }
}
