//! The scenes `pushdrag synth` knows by name, and the decisions each is built for.

use crate::planner::{DragStrategy, HorizontalStrategy, VerticalStrategy};

/// The scenarios `pushdrag synth` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scenario {
    IsolatedBerry,
    Fig4aSinglePush,
    Fig8aDrag,
    Fig8bZigzag,
    DenseCluster,
    SmearedTable,
    TwoTargets,
}

impl Scenario {
    pub const ALL: [Scenario; 7] = [
        Scenario::IsolatedBerry,
        Scenario::Fig4aSinglePush,
        Scenario::Fig8aDrag,
        Scenario::Fig8bZigzag,
        Scenario::DenseCluster,
        Scenario::SmearedTable,
        Scenario::TwoTargets,
    ];

    /// The name `pushdrag synth --scenario` takes.
    pub fn as_str(self) -> &'static str {
        match self {
            Scenario::IsolatedBerry => "isolated-berry",
            Scenario::Fig4aSinglePush => "fig4a-single-push",
            Scenario::Fig8aDrag => "fig8a-drag",
            Scenario::Fig8bZigzag => "fig8b-zigzag",
            Scenario::DenseCluster => "dense-cluster",
            Scenario::SmearedTable => "smeared-table",
            Scenario::TwoTargets => "two-targets",
        }
    }

    pub fn from_name(name: &str) -> Option<Scenario> {
        Scenario::ALL.into_iter().find(|s| s.as_str() == name)
    }

    /// Every scenario's name, comma-separated, for messages.
    pub fn names_text() -> String {
        Scenario::ALL.map(Scenario::as_str).join(", ")
    }
}

/// The three stages' strategies a scenario is built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Decision {
    pub horizontal: HorizontalStrategy,
    pub vertical: VerticalStrategy,
    pub drag: DragStrategy,
}

impl Decision {
    pub(super) const fn new(
        horizontal: HorizontalStrategy,
        vertical: VerticalStrategy,
        drag: DragStrategy,
    ) -> Decision {
        Decision {
            horizontal,
            vertical,
            drag,
        }
    }

    /// The decision a plan made.
    pub fn of(plan: &crate::planner::Plan) -> Decision {
        Decision::new(
            plan.horizontal.strategy,
            plan.vertical.strategy,
            plan.drag.strategy,
        )
    }
}
