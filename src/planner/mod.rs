//! The push-and-drag planner: from block counts to the three stages' decisions (each with a
//! reason naming the blocks and numbers behind it) and one timed gripper polyline.
//!
//! Stage 1 pushes horizontally in layer 4, below the fruit; stage 2 rises through layers 2-3
//! to swallow the fruit; stage 3 drags and pushes back in layer 1, above it.

pub mod groups;
mod stages;
mod trajectory;

pub use groups::{Group, Topology, groups, largest_group};
pub use trajectory::{Stage, Waypoint, zigzag_path};

use crate::model::{BlockCounts, Params};
use crate::roi::Roi;
use nalgebra::{Point3, Vector2};

/// Stage 1's choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum HorizontalStrategy {
    /// Layer 4 is clear.
    None,
    /// One straight push from the free side towards the obstacles.
    Single,
    /// A zig-zag push from the free entrance to the centre.
    Zigzag,
}

/// Stage 2's choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VerticalStrategy {
    Straight,
    Zigzag,
}

/// Stage 3's choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DragStrategy {
    /// Layer 1's `C_C` is clear: straight up.
    None,
    /// Drag towards the free side, then push back.
    Drag,
}

impl HorizontalStrategy {
    pub fn as_str(self) -> &'static str {
        match self {
            HorizontalStrategy::None => "none",
            HorizontalStrategy::Single => "single",
            HorizontalStrategy::Zigzag => "zigzag",
        }
    }
}

impl VerticalStrategy {
    pub fn as_str(self) -> &'static str {
        match self {
            VerticalStrategy::Straight => "straight",
            VerticalStrategy::Zigzag => "zigzag",
        }
    }
}

impl DragStrategy {
    pub fn as_str(self) -> &'static str {
        match self {
            DragStrategy::None => "none",
            DragStrategy::Drag => "drag",
        }
    }
}

/// A stage's strategy, of whichever stage.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Strategy {
    Horizontal(HorizontalStrategy),
    Vertical(VerticalStrategy),
    Drag(DragStrategy),
}

impl Strategy {
    /// The strategies `stage` can take, in the planner's order.
    pub fn options(stage: Stage) -> &'static [Strategy] {
        match stage {
            Stage::Horizontal => &[
                Strategy::Horizontal(HorizontalStrategy::None),
                Strategy::Horizontal(HorizontalStrategy::Single),
                Strategy::Horizontal(HorizontalStrategy::Zigzag),
            ],
            Stage::Vertical => &[
                Strategy::Vertical(VerticalStrategy::Straight),
                Strategy::Vertical(VerticalStrategy::Zigzag),
            ],
            Stage::Drag => &[
                Strategy::Drag(DragStrategy::None),
                Strategy::Drag(DragStrategy::Drag),
            ],
        }
    }

    pub fn stage(self) -> Stage {
        match self {
            Strategy::Horizontal(_) => Stage::Horizontal,
            Strategy::Vertical(_) => Stage::Vertical,
            Strategy::Drag(_) => Stage::Drag,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Strategy::Horizontal(strategy) => strategy.as_str(),
            Strategy::Vertical(strategy) => strategy.as_str(),
            Strategy::Drag(strategy) => strategy.as_str(),
        }
    }
}

impl std::fmt::Display for Strategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Stage 1: the horizontal push in layer 4.
#[derive(Clone, Debug, PartialEq)]
pub struct HorizontalDecision {
    pub strategy: HorizontalStrategy,
    /// Size of the largest group of free ring blocks.
    pub n_h: usize,
    /// The group `direction` was computed from (occupied for single, free for zig-zag); empty
    /// where the front fallback applied or the strategy is none.
    pub group: Group,
    /// `D` in metres; zero for none.
    pub direction: Vector2<f64>,
    pub reason: String,
    /// The stage's vertices, from its start to the centre under the fruit.
    pub path: Vec<Point3<f64>>,
}

/// Stage 2: the rise through layers 2-3.
#[derive(Clone, Debug, PartialEq)]
pub struct VerticalDecision {
    pub strategy: VerticalStrategy,
    /// Unit swing axis of the zig-zag; zero for straight.
    pub axis: Vector2<f64>,
    pub reason: String,
    pub path: Vec<Point3<f64>>,
}

/// Stage 3: the drag and push back in layer 1.
#[derive(Clone, Debug, PartialEq)]
pub struct DragDecision {
    pub strategy: DragStrategy,
    /// The free drag-chain group `direction` was computed from; empty for the `C_F` fallback.
    pub group: Group,
    /// `D_drag` in metres; zero for none.
    pub direction: Vector2<f64>,
    pub reason: String,
    pub path: Vec<Point3<f64>>,
}

/// The planner's whole answer for one target.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub horizontal: HorizontalDecision,
    pub vertical: VerticalDecision,
    pub drag: DragDecision,
    /// The three stages joined into one polyline, each vertex once, timed at `speed`.
    pub waypoints: Vec<Waypoint>,
}

impl Plan {
    /// The strategy chosen for `stage`.
    pub fn strategy(&self, stage: Stage) -> Strategy {
        match stage {
            Stage::Horizontal => Strategy::Horizontal(self.horizontal.strategy),
            Stage::Vertical => Strategy::Vertical(self.vertical.strategy),
            Stage::Drag => Strategy::Drag(self.drag.strategy),
        }
    }

    /// The three stages' strategies, in stage order.
    pub fn strategies(&self) -> [Strategy; 3] {
        Stage::ALL.map(|stage| self.strategy(stage))
    }
}

/// One stage's decision in words: which stage, its layers, the strategy and the reason.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StageSummary<'a> {
    pub stage: Stage,
    /// `layer 4`, `layers 2-3`, `layer 1`.
    pub layers: &'static str,
    pub strategy: &'static str,
    pub reason: &'a str,
}

impl Plan {
    /// The three stages' decisions, stage 1 first.
    pub fn stage_summaries(&self) -> [StageSummary<'_>; 3] {
        [
            StageSummary {
                stage: Stage::Horizontal,
                layers: Stage::Horizontal.layers_text(),
                strategy: self.horizontal.strategy.as_str(),
                reason: &self.horizontal.reason,
            },
            StageSummary {
                stage: Stage::Vertical,
                layers: Stage::Vertical.layers_text(),
                strategy: self.vertical.strategy.as_str(),
                reason: &self.vertical.reason,
            },
            StageSummary {
                stage: Stage::Drag,
                layers: Stage::Drag.layers_text(),
                strategy: self.drag.strategy.as_str(),
                reason: &self.drag.reason,
            },
        ]
    }
}

/// Plans the three stages for the target of `roi` from its block counts.
pub fn plan(roi: &Roi, counts: &BlockCounts, params: &Params) -> Plan {
    let horizontal = stages::horizontal(roi, counts, params);
    let vertical = stages::vertical(roi, counts, params);
    let drag = stages::drag(roi, counts, params);
    let waypoints = trajectory::join(
        [
            (Stage::Horizontal, horizontal.path.as_slice()),
            (Stage::Vertical, vertical.path.as_slice()),
            (Stage::Drag, drag.path.as_slice()),
        ],
        params.speed,
    );
    Plan {
        horizontal,
        vertical,
        drag,
        waypoints,
    }
}

#[cfg(test)]
mod tests;
