//! The last minute of a live graph, bounded in bytes: every message read, in arrival order,
//! sharing its bytes with the frame source (an `Arc`, not a copy). The oldest go when they are
//! older than the time kept or when the bytes held pass the budget; a transient-local topic's
//! last messages (`/tf_static`, sent once when the robot starts) are kept whatever their age,
//! so what is saved still has its static transforms. What is held becomes a ROS 2 MCAP in
//! memory (the app scrubs a paused stream as a bag) or a rosbag2 folder on disk.

use super::ring_writer::{metadata_yaml, write_mcap};
use super::{LiveMessage, TopicQos};
use crate::formats::{FileError, FormatError};
use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// The byte budget when none is given: 1 GiB.
pub const DEFAULT_BUDGET_BYTES: usize = 1024 * 1024 * 1024;

/// How long is kept when nothing else is said: 60 s.
pub const DEFAULT_KEEP: Duration = Duration::from_secs(60);

/// One held message.
#[derive(Clone, Debug)]
pub(super) struct RingMessage {
    pub topic: Arc<str>,
    pub received_ns: u64,
    pub data: Arc<[u8]>,
}

/// What the ring knows of a topic: its type and the QoS it was read with.
#[derive(Clone, Debug)]
pub(super) struct RingTopic {
    pub schema: String,
    pub qos: TopicQos,
}

/// The messages of the last `keep`, within `budget_bytes`.
#[derive(Debug)]
pub struct MessageRing {
    keep_ns: u64,
    budget_bytes: usize,
    /// Messages of volatile topics, oldest first.
    messages: VecDeque<RingMessage>,
    /// The last `depth` messages of each transient-local topic, never aged out.
    latched: BTreeMap<Arc<str>, VecDeque<RingMessage>>,
    topics: BTreeMap<Arc<str>, RingTopic>,
    held_bytes: usize,
    /// Messages let go because the bytes held passed the budget (not because of their age).
    over_budget: u64,
}

/// A ROS 2 bag folder the ring saved.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SavedBag {
    pub dir: PathBuf,
    pub messages: u64,
    pub topics: usize,
    /// The bytes of the messages (not of the files).
    pub bytes: u64,
    /// The first and last arrival, nanoseconds since the Unix epoch.
    pub span: Option<(u64, u64)>,
}

/// Why the ring could not be saved.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    #[error("{0}: already exists; a bag is saved only into a new folder")]
    Exists(PathBuf),
    #[error("{0}")]
    File(#[from] FileError),
    #[error("{dir}: {error}")]
    Format { dir: PathBuf, error: FormatError },
}

impl MessageRing {
    /// A ring that keeps `keep` of messages, within `budget_bytes`.
    pub fn new(keep: Duration, budget_bytes: usize) -> MessageRing {
        MessageRing {
            keep_ns: u64::try_from(keep.as_nanos()).unwrap_or(u64::MAX),
            budget_bytes,
            messages: VecDeque::new(),
            latched: BTreeMap::new(),
            topics: BTreeMap::new(),
            held_bytes: 0,
            over_budget: 0,
        }
    }

    /// Holds `message` (its bytes shared), letting go of what is now too old or over budget.
    pub fn push(&mut self, message: &LiveMessage) {
        let topic: Arc<str> = match self.topics.get_key_value(message.topic.as_str()) {
            Some((name, _)) => name.clone(),
            None => {
                let name: Arc<str> = message.topic.as_str().into();
                self.topics.insert(
                    name.clone(),
                    RingTopic {
                        schema: message.schema.clone(),
                        qos: message.qos,
                    },
                );
                name
            }
        };
        let held = RingMessage {
            topic: topic.clone(),
            received_ns: message.received_ns,
            data: message.data.clone(),
        };
        self.held_bytes += held.data.len();
        if message.qos.transient_local {
            let kept = self.latched.entry(topic).or_default();
            kept.push_back(held);
            while kept.len() > message.qos.depth.max(1) as usize {
                if let Some(old) = kept.pop_front() {
                    self.held_bytes -= old.data.len();
                }
            }
        } else {
            self.messages.push_back(held);
        }
        let oldest_kept_ns = message.received_ns.saturating_sub(self.keep_ns);
        while self
            .messages
            .front()
            .is_some_and(|m| m.received_ns < oldest_kept_ns)
        {
            self.pop_oldest();
        }
        while self.held_bytes > self.budget_bytes && !self.messages.is_empty() {
            self.pop_oldest();
            self.over_budget += 1;
        }
    }

    fn pop_oldest(&mut self) {
        if let Some(old) = self.messages.pop_front() {
            self.held_bytes -= old.data.len();
        }
    }

    /// The bytes of the messages held.
    pub fn held_bytes(&self) -> usize {
        self.held_bytes
    }

    /// The most bytes held.
    pub fn budget_bytes(&self) -> usize {
        self.budget_bytes
    }

    /// How long is kept.
    pub fn keep(&self) -> Duration {
        Duration::from_nanos(self.keep_ns)
    }

    /// How many messages were let go because the budget was reached before their time.
    pub fn over_budget(&self) -> u64 {
        self.over_budget
    }

    /// The messages held.
    pub fn len(&self) -> usize {
        self.messages.len() + self.latched.values().map(VecDeque::len).sum::<usize>()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The first and last arrival of the messages held (nanoseconds since the Unix epoch).
    pub fn span(&self) -> Option<(u64, u64)> {
        let times = self
            .messages
            .iter()
            .chain(self.latched.values().flatten())
            .map(|m| m.received_ns);
        let (first, last) = times.fold((u64::MAX, 0), |(first, last), t| {
            (first.min(t), last.max(t))
        });
        (first <= last).then_some((first, last))
    }

    /// The messages arrived at or after `since_ns`, with every transient-local topic's held
    /// messages whatever their age, in arrival order.
    pub(super) fn since(&self, since_ns: u64) -> Vec<&RingMessage> {
        let mut chosen: Vec<&RingMessage> = self.latched.values().flatten().collect();
        let start = self.messages.partition_point(|m| m.received_ns < since_ns);
        chosen.extend(self.messages.range(start..));
        chosen.sort_by_key(|m| m.received_ns);
        chosen
    }

    /// What is held since `since_ns` as an in-memory ROS 2 MCAP: every topic a channel with
    /// its `ros2msg` definition, the messages byte for byte at their arrival times.
    pub fn snapshot_mcap(&self, since_ns: u64) -> Result<Vec<u8>, FormatError> {
        let mut bytes = std::io::Cursor::new(Vec::new());
        write_mcap(&mut bytes, &self.topics, &self.since(since_ns), None)?;
        Ok(bytes.into_inner())
    }

    /// What is held since `since_ns` as a ROS 2 bag folder at `dir` (which must not exist):
    /// `DIR/DIR-NAME_0.mcap` and `metadata.yaml` (rosbag2 version 9, each topic with the QoS
    /// it was read with), written in a temporary folder beside `dir` and renamed into place.
    pub fn save_rosbag2(&self, since_ns: u64, dir: &Path) -> Result<SavedBag, SaveError> {
        if dir.exists() {
            return Err(SaveError::Exists(dir.to_owned()));
        }
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| {
                SaveError::File(FileError::new(dir, "not a folder name to save a bag as"))
            })?;
        let messages = self.since(since_ns);
        let temporary = crate::formats::atomic::temporary_beside(dir);
        let written = write_folder(&temporary, &name, &self.topics, &messages);
        if let Err(error) = written {
            std::fs::remove_dir_all(&temporary).ok();
            return Err(match error {
                FolderError::Io(error) => {
                    SaveError::File(FileError::io(dir, "cannot save the bag", error))
                }
                FolderError::Format(error) => SaveError::Format {
                    dir: dir.to_owned(),
                    error,
                },
            });
        }
        // Someone may have made the folder meanwhile: theirs stays, ours goes.
        if dir.exists() {
            std::fs::remove_dir_all(&temporary).ok();
            return Err(SaveError::Exists(dir.to_owned()));
        }
        if let Err(error) = std::fs::rename(&temporary, dir) {
            std::fs::remove_dir_all(&temporary).ok();
            return Err(SaveError::File(FileError::io(
                dir,
                "cannot save the bag",
                error,
            )));
        }
        if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::File::open(parent)
                .and_then(|folder| folder.sync_all())
                .ok();
        }
        let topics: std::collections::BTreeSet<&str> = messages.iter().map(|m| &*m.topic).collect();
        Ok(SavedBag {
            dir: dir.to_owned(),
            messages: messages.len() as u64,
            topics: topics.len(),
            bytes: messages.iter().map(|m| m.data.len() as u64).sum(),
            span: messages
                .first()
                .zip(messages.last())
                .map(|(first, last)| (first.received_ns, last.received_ns)),
        })
    }
}

enum FolderError {
    Io(std::io::Error),
    Format(FormatError),
}

/// The bag's files in `folder` (made here), synced.
fn write_folder(
    folder: &Path,
    name: &str,
    topics: &BTreeMap<Arc<str>, RingTopic>,
    messages: &[&RingMessage],
) -> Result<(), FolderError> {
    std::fs::create_dir(folder).map_err(FolderError::Io)?;
    let file_name = format!("{name}_0.mcap");
    let metadata = metadata_yaml(&file_name, topics, messages);
    let file = std::fs::File::create(folder.join(&file_name)).map_err(FolderError::Io)?;
    let mut out = std::io::BufWriter::new(file);
    write_mcap(&mut out, topics, messages, Some(&metadata)).map_err(FolderError::Format)?;
    let file = out
        .into_inner()
        .map_err(|error| FolderError::Io(error.into_error()))?;
    file.sync_all().map_err(FolderError::Io)?;
    let yaml = folder.join("metadata.yaml");
    std::fs::write(&yaml, metadata.as_bytes()).map_err(FolderError::Io)?;
    std::fs::File::open(&yaml)
        .and_then(|f| f.sync_all())
        .map_err(FolderError::Io)?;
    std::fs::File::open(folder)
        .and_then(|f| f.sync_all())
        .map_err(FolderError::Io)
}

#[cfg(test)]
#[path = "ring_tests.rs"]
mod tests;
