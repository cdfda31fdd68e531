//! A TF buffer, as ROS's tf2 keeps one: the static links of `/tf_static` and the timed
//! samples of `/tf`, looked up at a stamp by composing the links between two frames
//! (interpolating `/tf` samples: linear translation, slerp rotation). A stamp outside a
//! link's samples is an error, never an extrapolation; a missing link names the frames and
//! the tree that was found.

use nalgebra::{Isometry3, Translation3};
use std::collections::BTreeMap;

/// One parent -> child link: its static transform, or its samples in stamp order.
#[derive(Clone, Debug, PartialEq)]
struct Link {
    parent: String,
    kind: LinkKind,
}

#[derive(Clone, Debug, PartialEq)]
enum LinkKind {
    Static(Isometry3<f64>),
    /// `parent_from_child` by stamp: a sample is added in `O(log n)` whatever the order the
    /// bag holds them in.
    Dynamic(BTreeMap<u64, Isometry3<f64>>),
}

/// One stamped link, as a `geometry_msgs/TransformStamped` carries it: the child frame's
/// pose in the parent frame at `stamp_ns`.
#[derive(Clone, Debug, PartialEq)]
pub struct StampedTransform {
    pub stamp_ns: u64,
    pub parent: String,
    pub child: String,
    pub parent_from_child: Isometry3<f64>,
}

/// Why a lookup failed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TfError {
    #[error("no transform from {source_frame} to {target_frame}: the TF tree has {tree}")]
    NotConnected {
        source_frame: String,
        target_frame: String,
        tree: String,
    },
    #[error(
        "no transform from {source_frame} to {target_frame} at {stamp_ns} ns: /tf has {parent} -> \
         {child} from {first_ns} to {last_ns} ns only (no extrapolation)"
    )]
    OutsideSamples {
        source_frame: String,
        target_frame: String,
        parent: String,
        child: String,
        stamp_ns: u64,
        first_ns: u64,
        last_ns: u64,
    },
    #[error(
        "no transform from {source_frame} to {target_frame}: {parent} -> {child} is not finite \
         ({topic} holds a NaN or infinite number)"
    )]
    NotFinite {
        source_frame: String,
        target_frame: String,
        parent: String,
        child: String,
        topic: &'static str,
    },
}

/// The links of `/tf_static` and `/tf`, by child frame (a frame has one parent in TF).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TfBuffer {
    links: BTreeMap<String, Link>,
}

/// A tree deeper than this is a loop (a hostile bag), not a robot.
const MAX_DEPTH: usize = 256;

impl TfBuffer {
    pub fn is_empty(&self) -> bool {
        self.links.is_empty()
    }

    /// Adds a `/tf_static` link: `parent_from_child` for all time. A later one replaces it.
    pub fn add_static(&mut self, parent: &str, child: &str, parent_from_child: Isometry3<f64>) {
        self.links.insert(
            child.to_owned(),
            Link {
                parent: parent.to_owned(),
                kind: LinkKind::Static(parent_from_child),
            },
        );
    }

    /// Adds a `/tf` sample of `parent_from_child` at `stamp_ns`. A static link of the same
    /// child keeps priority, as in tf2; a sample at a stamp already held replaces it.
    pub fn add_sample(
        &mut self,
        parent: &str,
        child: &str,
        stamp_ns: u64,
        parent_from_child: Isometry3<f64>,
    ) {
        let link = self.links.entry(child.to_owned()).or_insert_with(|| Link {
            parent: parent.to_owned(),
            kind: LinkKind::Dynamic(BTreeMap::new()),
        });
        if let LinkKind::Dynamic(samples) = &mut link.kind {
            if link.parent != parent {
                link.parent = parent.to_owned();
            }
            samples.insert(stamp_ns, parent_from_child);
        }
    }

    /// The stamps of every `/tf` sample of the links from `frame` up to its root, in order,
    /// each once (none when the chain does not move).
    pub fn sample_stamps(&self, frame: &str) -> Vec<u64> {
        let mut stamps: Vec<u64> = self
            .chain(frame)
            .iter()
            .filter_map(|child| self.links.get(child))
            .filter_map(|link| match &link.kind {
                LinkKind::Dynamic(samples) => Some(samples.keys().copied()),
                LinkKind::Static(_) => None,
            })
            .flatten()
            .collect();
        stamps.sort_unstable();
        stamps.dedup();
        stamps
    }

    /// The frames from `frame` up to its root, `frame` first.
    fn chain(&self, frame: &str) -> Vec<String> {
        let mut chain = vec![frame.to_owned()];
        while let Some(link) = self.links.get(chain.last().map_or("", String::as_str)) {
            if chain.len() > MAX_DEPTH || chain.contains(&link.parent) {
                break;
            }
            chain.push(link.parent.clone());
        }
        chain
    }

    /// `parent_from_child` of `child`'s link at `stamp_ns`.
    fn link_at(
        &self,
        child: &str,
        stamp_ns: u64,
        source_frame: &str,
        target_frame: &str,
    ) -> Result<Isometry3<f64>, TfError> {
        let Some(link) = self.links.get(child) else {
            return Ok(Isometry3::identity());
        };
        let not_finite = |topic: &'static str| TfError::NotFinite {
            source_frame: source_frame.to_owned(),
            target_frame: target_frame.to_owned(),
            parent: link.parent.clone(),
            child: child.to_owned(),
            topic,
        };
        match &link.kind {
            LinkKind::Static(transform) if is_finite(transform) => Ok(*transform),
            LinkKind::Static(_) => Err(not_finite("/tf_static")),
            LinkKind::Dynamic(samples) => {
                let outside = || TfError::OutsideSamples {
                    source_frame: source_frame.to_owned(),
                    target_frame: target_frame.to_owned(),
                    parent: link.parent.clone(),
                    child: child.to_owned(),
                    stamp_ns,
                    first_ns: samples.keys().next().copied().unwrap_or(0),
                    last_ns: samples.keys().next_back().copied().unwrap_or(0),
                };
                match (
                    samples.range(..stamp_ns).next_back(),
                    samples.range(stamp_ns..).next(),
                ) {
                    (_, Some((stamp, transform))) if *stamp == stamp_ns => Ok(*transform),
                    (Some((before_ns, before)), Some((after_ns, after))) => {
                        let share = (stamp_ns - before_ns) as f64 / (after_ns - before_ns) as f64;
                        Ok(interpolate(before, after, share))
                    }
                    _ => Err(outside()),
                }
                .and_then(|transform| {
                    if is_finite(&transform) {
                        Ok(transform)
                    } else {
                        Err(not_finite("/tf"))
                    }
                })
            }
        }
    }

    /// `target_from_source` at `stamp_ns`: the transform that maps points in `source_frame`
    /// into `target_frame`.
    pub fn lookup(
        &self,
        target_frame: &str,
        source_frame: &str,
        stamp_ns: u64,
    ) -> Result<Isometry3<f64>, TfError> {
        let source_chain = self.chain(source_frame);
        let target_chain = self.chain(target_frame);
        let Some(common) = source_chain.iter().find(|f| target_chain.contains(f)) else {
            return Err(TfError::NotConnected {
                source_frame: source_frame.to_owned(),
                target_frame: target_frame.to_owned(),
                tree: self.tree_text(),
            });
        };
        // common_from_frame for the first frame of a chain that reaches `common`.
        let up_to_common = |chain: &[String]| -> Result<Isometry3<f64>, TfError> {
            let mut common_from_frame = Isometry3::identity();
            for child in chain.iter().take_while(|f| *f != common) {
                let parent_from_child =
                    self.link_at(child, stamp_ns, source_frame, target_frame)?;
                common_from_frame = parent_from_child * common_from_frame;
            }
            Ok(common_from_frame)
        };
        let common_from_source = up_to_common(&source_chain)?;
        let common_from_target = up_to_common(&target_chain)?;
        Ok(common_from_target.inverse() * common_from_source)
    }

    /// The tree as chains from each root, `a -> b -> c`, branches as chains of their own.
    pub fn tree_text(&self) -> String {
        if self.links.is_empty() {
            return "no transforms".to_owned();
        }
        let mut children: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
        for (child, link) in &self.links {
            children
                .entry(link.parent.as_str())
                .or_default()
                .push(child.as_str());
        }
        let roots: Vec<&str> = children
            .keys()
            .copied()
            .filter(|parent| !self.links.contains_key(*parent))
            .collect();
        let mut chains: Vec<String> = Vec::new();
        // Each pending chain starts at a frame (a root, or a branching parent) and its child.
        let mut pending: Vec<(&str, Option<&str>)> =
            roots.iter().rev().map(|root| (*root, None)).collect();
        let mut steps = 0usize;
        while let Some((start, first_child)) = pending.pop() {
            let mut chain = vec![start];
            let mut frame = start;
            let mut next = first_child;
            loop {
                let child = match next.take() {
                    Some(child) => child,
                    None => {
                        let Some((first, rest)) =
                            children.get(frame).and_then(|below| below.split_first())
                        else {
                            break;
                        };
                        pending.extend(rest.iter().rev().map(|other| (frame, Some(*other))));
                        *first
                    }
                };
                steps += 1;
                if steps > self.links.len() + MAX_DEPTH {
                    break;
                }
                chain.push(child);
                frame = child;
            }
            chains.push(chain.join(" -> "));
            if chains.len() > MAX_DEPTH {
                break;
            }
        }
        chains.dedup();
        let only = if self.links.len() == 1 { " only" } else { "" };
        format!("{}{only}", chains.join(", "))
    }

    /// Every link as `(parent, child, static)`, children in name order.
    pub fn links(&self) -> Vec<(String, String, bool)> {
        self.links
            .iter()
            .map(|(child, link)| {
                (
                    link.parent.clone(),
                    child.clone(),
                    matches!(link.kind, LinkKind::Static(_)),
                )
            })
            .collect()
    }
}

/// Whether every number of a transform is finite.
fn is_finite(transform: &Isometry3<f64>) -> bool {
    transform
        .translation
        .vector
        .iter()
        .chain(transform.rotation.coords.iter())
        .all(|v| v.is_finite())
}

/// Linear translation and slerp rotation between two samples, `share` of the way to `after`.
fn interpolate(before: &Isometry3<f64>, after: &Isometry3<f64>, share: f64) -> Isometry3<f64> {
    let translation = before
        .translation
        .vector
        .lerp(&after.translation.vector, share);
    let rotation = before
        .rotation
        .try_slerp(&after.rotation, share, 1e-9)
        .unwrap_or(before.rotation);
    Isometry3::from_parts(Translation3::from(translation), rotation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, UnitQuaternion, Vector3};

    fn shift(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::translation(x, y, z)
    }

    #[test]
    fn composes_static_links_both_ways() {
        let mut tf = TfBuffer::default();
        tf.add_static("base_link", "camera_link", shift(0.2, 0.0, 0.3));
        let turn = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
        );
        tf.add_static("camera_link", "optical", turn);
        let base_from_optical = tf.lookup("base_link", "optical", 0).expect("linked");
        let point = base_from_optical * Point3::new(1.0, 0.0, 0.0);
        assert!(
            (point - Point3::new(0.2, 1.0, 0.3)).norm() < 1e-12,
            "{point}"
        );
        let optical_from_base = tf.lookup("optical", "base_link", 0).expect("linked");
        let back = optical_from_base * point;
        assert!((back - Point3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(tf.tree_text(), "base_link -> camera_link -> optical");
        tf.add_static("camera_link", "camera_depth_frame", shift(0.0, 0.0, 0.0));
        assert_eq!(
            tf.tree_text(),
            "base_link -> camera_link -> camera_depth_frame, camera_link -> optical"
        );
    }

    #[test]
    fn interpolates_inside_the_samples_and_refuses_outside() {
        let mut tf = TfBuffer::default();
        tf.add_sample("base_link", "camera_link", 100, shift(0.0, 0.0, 0.0));
        tf.add_sample("base_link", "camera_link", 200, shift(1.0, 0.0, 0.0));
        let middle = tf.lookup("base_link", "camera_link", 150).expect("inside");
        assert!((middle.translation.vector.x - 0.5).abs() < 1e-12);
        let exact = tf
            .lookup("base_link", "camera_link", 200)
            .expect("a sample");
        assert!((exact.translation.vector.x - 1.0).abs() < 1e-12);
        let error = tf
            .lookup("base_link", "camera_link", 201)
            .expect_err("outside");
        assert!(
            error.to_string().contains("from 100 to 200 ns only"),
            "{error}"
        );
        assert!(tf.lookup("base_link", "camera_link", 99).is_err());
    }

    #[test]
    fn a_missing_link_names_the_frames_and_the_tree() {
        let mut tf = TfBuffer::default();
        tf.add_static(
            "camera_link",
            "camera_color_optical_frame",
            shift(0.0, 0.0, 0.0),
        );
        let error = tf
            .lookup("base_link", "camera_color_optical_frame", 0)
            .expect_err("no base_link");
        assert_eq!(
            error.to_string(),
            "no transform from camera_color_optical_frame to base_link: the TF tree has \
             camera_link -> camera_color_optical_frame only"
        );
    }

    #[test]
    fn samples_in_any_order_give_the_same_buffer_the_last_written_winning() {
        let stamps: Vec<u64> = (0..50).map(|i| 1_000 + 10 * i).collect();
        let mut ascending = TfBuffer::default();
        for &stamp in &stamps {
            ascending.add_sample("base_link", "arm", stamp, shift(stamp as f64, 0.0, 0.0));
        }
        let mut descending = TfBuffer::default();
        for &stamp in stamps.iter().rev() {
            descending.add_sample("base_link", "arm", stamp, shift(stamp as f64, 0.0, 0.0));
        }
        // Interleaved, with every stamp written twice: first wrong, then right.
        let mut interleaved = TfBuffer::default();
        let (evens, odds): (Vec<u64>, Vec<u64>) = stamps.iter().partition(|s| *s % 20 == 0);
        for &stamp in evens
            .iter()
            .rev()
            .chain(&odds)
            .chain(&evens)
            .chain(odds.iter().rev())
        {
            interleaved.add_sample("base_link", "arm", stamp, shift(-1.0, 0.0, 0.0));
        }
        for &stamp in odds.iter().chain(evens.iter().rev()) {
            interleaved.add_sample("base_link", "arm", stamp, shift(stamp as f64, 0.0, 0.0));
        }
        assert_eq!(ascending, descending);
        assert_eq!(ascending, interleaved);
        assert_eq!(interleaved.sample_stamps("arm"), stamps);
        let between = interleaved
            .lookup("base_link", "arm", 1_015)
            .expect("inside");
        assert!((between.translation.vector.x - 1_015.0).abs() < 1e-9);
        let error = interleaved
            .lookup("base_link", "arm", 999)
            .expect_err("before the first");
        assert!(
            error.to_string().contains("from 1000 to 1490 ns only"),
            "{error}"
        );
    }

    #[test]
    fn a_non_finite_link_is_an_error_that_names_it() {
        let mut tf = TfBuffer::default();
        tf.add_static("base_link", "camera_link", shift(f64::NAN, 0.0, 0.0));
        tf.add_sample("odom", "base_link", 100, shift(0.0, 0.0, 0.0));
        tf.add_sample("odom", "base_link", 200, shift(0.0, f64::INFINITY, 0.0));
        let error = tf.lookup("base_link", "camera_link", 0).expect_err("NaN");
        assert!(
            error
                .to_string()
                .contains("base_link -> camera_link is not finite (/tf_static"),
            "{error}"
        );
        let error = tf.lookup("odom", "base_link", 150).expect_err("infinite");
        assert!(
            error
                .to_string()
                .contains("odom -> base_link is not finite (/tf "),
            "{error}"
        );
    }

    #[test]
    fn a_loop_in_a_hostile_bag_ends() {
        let mut tf = TfBuffer::default();
        tf.add_static("a", "b", shift(1.0, 0.0, 0.0));
        tf.add_static("b", "a", shift(1.0, 0.0, 0.0));
        let _ = tf.lookup("c", "a", 0);
        let _ = tf.tree_text();
        assert!(tf.lookup("a", "b", 0).is_ok());
    }
}
