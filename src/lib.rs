//! pushdrag: a visual debugger for the push-and-drag obstacle-separation method of
//! strawberry-harvesting robots (Xiong, Ge, From).
//!
//! Layers, lowest first; a lower one never imports a higher one:
//! [`model`] (shared types, parameters) <- [`roi`] (the 36 blocks, occupancy counting)
//! <- [`planner`] (groups, the three stages, the timed trajectory) <- [`perception`] (HSI
//! filter, detector, extrinsics) <- [`formats`] (files) <- [`research`] (success tables,
//! what-if, sweeps) <- `record` (Rerun logging, feature `record`) <- `app` (the desktop window, feature
//! `viewer`) and the command line, which is the binary's own. `roi` and `planner` do no I/O.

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
