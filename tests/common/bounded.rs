//! Runs the real binary on a crafted (hostile) input as a user would meet it, under the
//! bounds every crafted file must keep: an answer within 30 s, at most 1 GiB of address
//! space (`prlimit --as`, so an allocation past it fails and aborts, which is a signal), and
//! either exit 0 or exit 2 with one `error:` line; never a signal.

use std::io::Read;
use std::path::Path;
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The address-space limit a crafted file is run under.
pub const MEMORY_LIMIT_BYTES: u64 = 1 << 30;
/// How long a crafted file may take.
pub const TIME_LIMIT: Duration = Duration::from_secs(30);

/// What a bounded run printed and how it ended.
pub struct Bounded {
    pub status: ExitStatus,
    pub stdout: String,
    pub stderr: String,
    pub elapsed: Duration,
}

impl Bounded {
    /// Asserts the run was refused the way a user should see it: exit 2 and one `error:`
    /// line that contains every one of `words`.
    pub fn assert_refused(&self, words: &[&str]) {
        assert_eq!(
            self.status.code(),
            Some(2),
            "expected exit 2, got {:?}; stderr: {}",
            self.status,
            self.stderr
        );
        let lines: Vec<&str> = self.stderr.lines().collect();
        assert_eq!(
            lines.len(),
            1,
            "expected one error line, got: {}",
            self.stderr
        );
        assert!(
            lines[0].starts_with("error: "),
            "not an error line: {}",
            lines[0]
        );
        for word in words {
            assert!(
                lines[0].contains(word),
                "the error line does not say {word:?}: {}",
                lines[0]
            );
        }
    }

    /// Asserts the run succeeded.
    pub fn assert_success(&self) {
        assert!(
            self.status.success(),
            "expected success, got {:?}; stderr: {}",
            self.status,
            self.stderr
        );
    }
}

/// Runs `pushdrag args` under the time and memory limits (and with `envs` set); panics when
/// it is ended by a signal or runs past the time limit.
pub fn run_bounded(args: &[&str], envs: &[(&str, &str)]) -> Bounded {
    run_bounded_in(args, envs, None)
}

/// [`run_bounded`] in the working folder `folder`.
pub fn run_bounded_in(args: &[&str], envs: &[(&str, &str)], folder: Option<&Path>) -> Bounded {
    let mut command = Command::new("prlimit");
    command
        .arg(format!("--as={MEMORY_LIMIT_BYTES}"))
        .arg("--")
        .arg(env!("CARGO_BIN_EXE_pushdrag"))
        .args(args)
        .envs(envs.iter().copied())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(folder) = folder {
        command.current_dir(folder);
    }
    let started = Instant::now();
    let mut child = command.spawn().expect("prlimit runs the pushdrag binary");
    let mut stdout_pipe = child.stdout.take().expect("stdout piped");
    let mut stderr_pipe = child.stderr.take().expect("stderr piped");
    let stdout_reader = std::thread::spawn(move || {
        let mut text = String::new();
        stdout_pipe.read_to_string(&mut text).ok();
        text
    });
    let stderr_reader = std::thread::spawn(move || {
        let mut text = String::new();
        stderr_pipe.read_to_string(&mut text).ok();
        text
    });
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for pushdrag") {
            break status;
        }
        if started.elapsed() > TIME_LIMIT {
            child.kill().ok();
            child.wait().ok();
            panic!("pushdrag {args:?} ran past {TIME_LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let elapsed = started.elapsed();
    let stdout = stdout_reader.join().unwrap_or_default();
    let stderr = stderr_reader.join().unwrap_or_default();
    assert!(
        status.code().is_some(),
        "pushdrag {args:?} was ended by a signal ({status:?}); stderr: {stderr}"
    );
    Bounded {
        status,
        stdout,
        stderr,
        elapsed,
    }
}
