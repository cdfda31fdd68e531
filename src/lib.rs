//! pushdrag: a visual debugger for the push-and-drag obstacle-separation method of
//! strawberry-harvesting robots (Xiong, Ge, From).
//!
//! Layers, lowest first; a lower one never imports a higher one:
//! [`model`] (shared types, parameters) <- [`roi`] (the 36 blocks, occupancy counting)
//! <- [`planner`] (groups, the three stages, the timed trajectory) <- [`perception`] (HSI
//! filter, detector, extrinsics, TF, camera models, synthetic scenes) <- [`formats`] (reading
//! and writing files: clouds, bags, sessions, recordings) <- [`input`] (opening any input the
//! one way: a session, a cloud, a bag, a recording; placing its frames in the RoI frame) and
//! [`store`] (writing sessions safely) <- [`research`] (success tables, what-if, sweeps) <-
//! `record` (Rerun logging, feature `record`) <- `app` (the desktop window: its state with
//! `record`, the window with `viewer`) and the command line, which is the binary's own. `roi`
//! and `planner` do no I/O.
//!
//! The types most users need are re-exported here:
//!
//! ```
//! use pushdrag::{BlockCounts, Params, Roi, TargetBox, plan};
//!
//! let target = TargetBox::new([0.0, 0.0, 0.0], [0.03, 0.03, 0.035]).expect("a box");
//! let params = Params::default();
//! let roi = Roi::new(target, &params);
//! let decision = plan(&roi, &BlockCounts::default(), &params);
//! println!("{}", decision.horizontal.strategy.as_str());
//! ```
//!
//! A file goes through [`open_input`] (every kind the command line opens) and is planned with
//! [`Input::analyse`]; an error names the file ([`FileError`]).

pub use formats::session::Session;
pub use formats::{FileError, FormatError};
pub use input::{Input, open_input};
pub use model::{BlockCounts, BlockName, Cloud, Layer, ParamKey, Params, TargetBox};
pub use perception::pipeline::{FrameAnalysis, PlannedTarget, plan_targets};
pub use planner::{Plan, Stage, plan};
pub use roi::{Roi, count_points, count_points_for_targets};

#[cfg(feature = "record")]
pub mod app;
pub mod formats;
pub mod input;
pub mod live;
pub mod model;
pub mod perception;
pub mod planner;
#[cfg(feature = "record")]
pub mod record;
pub mod research;
pub mod roi;
pub mod store;
#[cfg(test)]
mod test_scratch;
