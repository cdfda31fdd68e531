//! Zig-zag paths and the joining of the three stages into one timed polyline.

use crate::model::Layer;
use nalgebra::{Point3, Vector3};

/// The stage a waypoint belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    Horizontal,
    Vertical,
    Drag,
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Stage {
    pub const ALL: [Stage; 3] = [Stage::Horizontal, Stage::Vertical, Stage::Drag];

    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Horizontal => "horizontal",
            Stage::Vertical => "vertical",
            Stage::Drag => "drag",
        }
    }

    /// 1, 2 or 3, as in the paper's paths 1, 2 and 3.
    pub fn number(self) -> u8 {
        match self {
            Stage::Horizontal => 1,
            Stage::Vertical => 2,
            Stage::Drag => 3,
        }
    }

    /// 0, 1 or 2: the stage's place in per-stage arrays.
    pub fn index(self) -> usize {
        usize::from(self.number()) - 1
    }

    /// The layers the stage looks at: stage 1 under the fruit, stage 2 beside it, stage 3
    /// above it.
    pub fn layers(self) -> &'static [Layer] {
        match self {
            Stage::Horizontal => &[Layer::Below],
            Stage::Vertical => &[Layer::Upper, Layer::Lower],
            Stage::Drag => &[Layer::Above],
        }
    }

    /// The layers in words: `layer 4`, `layers 2-3`, `layer 1`.
    pub fn layers_text(self) -> &'static str {
        match self {
            Stage::Horizontal => "layer 4",
            Stage::Vertical => "layers 2-3",
            Stage::Drag => "layer 1",
        }
    }

    /// `stage 1 horizontal (layer 4)`, as tables head their columns.
    pub fn title(self) -> &'static str {
        match self {
            Stage::Horizontal => "stage 1 horizontal (layer 4)",
            Stage::Vertical => "stage 2 vertical (layers 2-3)",
            Stage::Drag => "stage 3 drag (layer 1)",
        }
    }
}

/// A vertex of the gripper's polyline, reached at time `t` (seconds from the start).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waypoint {
    pub t: f64,
    pub position: Point3<f64>,
    /// The stage of the segment that ends here (stage 1 for the first waypoint).
    pub stage: Stage,
}

/// `segments` straight segments from `start` to `end` whose interior vertices swing
/// `+amplitude`, `-amplitude`, ... along `lateral_unit`; vertex `k` lies `k/segments` of the way.
pub fn zigzag_path(
    start: Point3<f64>,
    end: Point3<f64>,
    lateral_unit: Vector3<f64>,
    segments: u32,
    amplitude: f64,
) -> Vec<Point3<f64>> {
    let segments = segments.max(1);
    (0..=segments)
        .map(|k| {
            let along = start + (end - start) * (f64::from(k) / f64::from(segments));
            if k == 0 || k == segments {
                along
            } else {
                let side = if k % 2 == 1 { 1.0 } else { -1.0 };
                along + lateral_unit * (side * amplitude)
            }
        })
        .collect()
}

/// Joins the stages' vertex lists (each starting where the previous one ended) into one
/// polyline, each vertex once, timed at constant `speed` from `t = 0`.
pub fn join<'a>(
    stage_paths: impl IntoIterator<Item = (Stage, &'a [Point3<f64>])>,
    speed: f64,
) -> Vec<Waypoint> {
    let mut waypoints: Vec<Waypoint> = Vec::new();
    for (stage, path) in stage_paths {
        let mut vertices = path.iter();
        if !waypoints.is_empty() {
            vertices.next(); // the previous stage's last vertex
        }
        for &position in vertices {
            let t = match waypoints.last() {
                Some(previous) => previous.t + (position - previous.position).norm() / speed,
                None => 0.0,
            };
            waypoints.push(Waypoint { t, position, stage });
        }
    }
    waypoints
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zigzag_alternates_and_keeps_ends_on_the_line() {
        let start = Point3::new(0.0, -0.05, 0.0);
        let end = Point3::origin();
        let left = Vector3::new(-1.0, 0.0, 0.0);
        let path = zigzag_path(start, end, left, 5, 0.02);
        assert_eq!(path.len(), 6);
        assert_eq!(path[0], start);
        assert_eq!(path[5], end);
        let offsets: Vec<f64> = path.iter().map(|p| -p.x).collect();
        for (k, offset) in offsets.iter().enumerate() {
            let expected = match k {
                0 | 5 => 0.0,
                1 | 3 => 0.02,
                _ => -0.02,
            };
            assert!((offset - expected).abs() < 1e-12, "vertex {k}: {offset}");
            assert!(
                (path[k].y - (-0.05 + 0.01 * k as f64)).abs() < 1e-12,
                "evenly spaced"
            );
        }
    }

    #[test]
    fn join_shares_vertices_and_times_by_length() {
        let stage1 = [Point3::new(0.0, -0.05, 0.0), Point3::origin()];
        let stage2 = [Point3::origin(), Point3::new(0.0, 0.0, 0.1)];
        let stage3 = [Point3::new(0.0, 0.0, 0.1), Point3::new(0.0, 0.0, 0.13)];
        let waypoints = join(
            [
                (Stage::Horizontal, &stage1[..]),
                (Stage::Vertical, &stage2[..]),
                (Stage::Drag, &stage3[..]),
            ],
            0.1,
        );
        let stages: Vec<Stage> = waypoints.iter().map(|w| w.stage).collect();
        assert_eq!(
            stages,
            [
                Stage::Horizontal,
                Stage::Horizontal,
                Stage::Vertical,
                Stage::Drag
            ]
        );
        let times: Vec<f64> = waypoints.iter().map(|w| w.t).collect();
        for (time, expected) in times.iter().zip([0.0, 0.5, 1.5, 1.8]) {
            assert!((time - expected).abs() < 1e-12, "{times:?}");
        }
    }

    #[test]
    fn a_single_vertex_stage_starts_the_polyline() {
        let stage1 = [Point3::origin()];
        let stage2 = [Point3::origin(), Point3::new(0.0, 0.0, 0.05)];
        let waypoints = join(
            [
                (Stage::Horizontal, &stage1[..]),
                (Stage::Vertical, &stage2[..]),
            ],
            0.1,
        );
        assert_eq!(waypoints.len(), 2);
        assert_eq!(waypoints[0].stage, Stage::Horizontal);
        assert_eq!(waypoints[0].t, 0.0);
        assert_eq!(waypoints[1].stage, Stage::Vertical);
    }
}
