//! One frame's analysis, from a cloud in the RoI frame to a plan per target, kept in steps
//! that can be redone alone: a parameter that only shapes the paths re-plans
//! ([`FrameAnalysis::replan`]), a geometry change recounts ([`FrameAnalysis::recount`]), a
//! filter change refilters, detects again when the targets come from the detector, and
//! recounts ([`FrameAnalysis::refilter`]). No I/O.

use super::contacts::{Contacts, NearPoints, contacts_near};
use super::detect::{DetectParams, detect_ripe};
use super::hsi::{FilterResult, HsiFilter};
use crate::model::{BlockCounts, Cloud, Params, TargetBox};
use crate::planner::{self, Plan};
use crate::roi::{Roi, count_points_for_targets};
use std::sync::Arc;

/// A target's RoI, block counts and plan.
#[derive(Clone, Debug)]
pub struct PlannedTarget {
    pub roi: Roi,
    pub counts: BlockCounts,
    pub plan: Plan,
    /// What the gripper touches (when planned on a cloud).
    pub contacts: Option<Contacts>,
}

/// Plans each target: with `given` counts (an occupancy input), else counting all targets'
/// blocks in `positions` in one pass (none: every block empty).
pub fn plan_targets(
    targets: &[TargetBox],
    positions: Option<&[[f32; 3]]>,
    given: Option<Vec<BlockCounts>>,
    params: &Params,
) -> Vec<PlannedTarget> {
    let rois: Vec<Roi> = targets.iter().map(|&t| Roi::new(t, params)).collect();
    let counts = match (given, positions) {
        (Some(counts), _) => counts,
        (None, Some(positions)) => count_points_for_targets(&rois, positions),
        (None, None) => vec![BlockCounts::default(); rois.len()],
    };
    rois.into_iter()
        .zip(counts)
        .map(|(roi, counts)| {
            let plan = planner::plan(&roi, &counts, params);
            PlannedTarget {
                roi,
                counts,
                plan,
                contacts: None,
            }
        })
        .collect()
}

/// Gives every planned target its contacts among `positions` (those `kept` by the filter,
/// when given).
pub fn add_contacts(
    planned: &mut [PlannedTarget],
    positions: &[[f32; 3]],
    kept: Option<&[bool]>,
    params: &Params,
) {
    for target in planned {
        target.contacts = Some(crate::perception::contacts::contacts(
            &target.plan,
            &target.roi.target,
            positions,
            kept,
            params,
        ));
    }
}

/// Where a frame's targets come from.
#[derive(Clone, Debug, PartialEq)]
pub enum TargetSource {
    /// Boxes given with ids (a session's targets, a bag's detections).
    Given(Vec<(String, TargetBox)>),
    /// The built-in ripe-berry detector on the filtered cloud.
    Detector,
}

/// A frame's cloud in the RoI frame, what the HSI filter kept of it, and its planned targets.
#[derive(Clone, Debug)]
pub struct FrameAnalysis {
    /// Shared with the input's frame and with background jobs (never copied).
    pub cloud_in_roi: Arc<Cloud>,
    pub filter: FilterResult,
    pub source: TargetSource,
    /// The positions the filter kept: what the blocks count (shared with clones).
    kept_positions: Arc<Vec<[f32; 3]>>,
    pub targets: Vec<(String, PlannedTarget)>,
    /// Per target, the points near its gripper paths (for the contacts of the next re-plan).
    near: Vec<Option<NearPoints>>,
}

impl FrameAnalysis {
    /// The positions the filter kept: what the blocks count.
    pub fn kept_positions(&self) -> &[[f32; 3]] {
        &self.kept_positions
    }

    /// Filters, finds the targets (given, or detected), counts and plans.
    pub fn new(
        cloud_in_roi: Arc<Cloud>,
        hsi_filter: &HsiFilter,
        source: TargetSource,
        params: &Params,
    ) -> FrameAnalysis {
        let filter = hsi_filter.apply(&cloud_in_roi);
        let mut analysis = FrameAnalysis {
            cloud_in_roi,
            filter,
            source,
            kept_positions: Arc::new(Vec::new()),
            targets: Vec::new(),
            near: Vec::new(),
        };
        analysis.after_filter(params);
        analysis
    }

    /// Applies another HSI filter: the kept points, the detected targets (when they come from
    /// the detector), the counts and the plans all follow.
    pub fn refilter(&mut self, hsi_filter: &HsiFilter, params: &Params) {
        self.filter = hsi_filter.apply(&self.cloud_in_roi);
        self.after_filter(params);
    }

    /// Recounts the blocks (new geometry) and re-plans, keeping the targets.
    pub fn recount(&mut self, params: &Params) {
        let boxes: Vec<TargetBox> = self.targets.iter().map(|(_, t)| t.roi.target).collect();
        let planned = plan_targets(&boxes, Some(&self.kept_positions), None, params);
        for ((_, target), planned) in self.targets.iter_mut().zip(planned) {
            *target = planned;
        }
        self.find_contacts(params);
    }

    /// Re-plans on the counts already made (a parameter that moves no block).
    pub fn replan(&mut self, params: &Params) {
        for (_, target) in &mut self.targets {
            target.plan = planner::plan(&target.roi, &target.counts, params);
        }
        self.find_contacts(params);
    }

    /// Every target's contacts on the filtered cloud (indices into `cloud_in_roi`).
    fn find_contacts(&mut self, params: &Params) {
        self.near.resize(self.targets.len(), None);
        for ((_, target), near) in self.targets.iter_mut().zip(&mut self.near) {
            target.contacts = Some(contacts_near(
                &target.plan,
                &target.roi.target,
                &self.cloud_in_roi.positions,
                Some(&self.filter.kept),
                params,
                near,
            ));
        }
    }

    /// Takes its targets from `source` instead (a session's boxes edited on disk): found,
    /// counted and planned on the points already kept, not filtered again.
    pub fn retarget(&mut self, source: TargetSource, params: &Params) {
        self.source = source;
        self.find_targets(params);
    }

    /// The target ids, in order.
    pub fn target_ids(&self) -> Vec<&str> {
        self.targets.iter().map(|(id, _)| id.as_str()).collect()
    }

    fn after_filter(&mut self, params: &Params) {
        // Room for every point up front (collected from a filter, the vector grew by doubling,
        // copied and faulted in again each time), and shared as it is: made into an
        // `Arc<[_]>`, a D435 frame's 4.9 MB were copied once more.
        let mut kept_positions = Vec::with_capacity(self.cloud_in_roi.positions.len());
        kept_positions.extend(
            (self.cloud_in_roi.positions.iter())
                .zip(&self.filter.kept)
                .filter(|(_, keep)| **keep)
                .map(|(p, _)| *p),
        );
        self.kept_positions = Arc::new(kept_positions);
        self.find_targets(params);
    }

    /// The targets from the source (given, or detected on the kept points), counted and
    /// planned.
    fn find_targets(&mut self, params: &Params) {
        let targets: Vec<(String, TargetBox)> = match &self.source {
            TargetSource::Given(targets) => targets.clone(),
            TargetSource::Detector => {
                let filtered = Cloud {
                    positions: self.kept_positions.to_vec(),
                    colours: self.cloud_in_roi.colours.as_ref().map(|colours| {
                        colours
                            .iter()
                            .zip(&self.filter.kept)
                            .filter(|(_, keep)| **keep)
                            .map(|(c, _)| *c)
                            .collect()
                    }),
                    ..Cloud::default()
                };
                detect_ripe(&filtered, &DetectParams::default())
                    .into_iter()
                    .map(|berry| (berry.id, berry.target))
                    .collect()
            }
        };
        let boxes: Vec<TargetBox> = targets.iter().map(|(_, t)| *t).collect();
        let planned = plan_targets(&boxes, Some(&self.kept_positions), None, params);
        self.targets = targets.into_iter().map(|(id, _)| id).zip(planned).collect();
        // Other kept points: the points near each target are found again.
        self.near.clear();
        self.find_contacts(params);
    }
}

/// The first target whose centre lies outside the cloud's bounds, in words; `None` when all
/// lie within (or the cloud has no finite point).
pub fn target_outside_cloud(cloud: &Cloud, targets: &[(String, TargetBox)]) -> Option<String> {
    let (low, high) = cloud.bounds()?;
    targets.iter().find_map(|(id, target)| {
        let c = target.center;
        let inside = (0..3).all(|a| c[a] >= f64::from(low[a]) && c[a] <= f64::from(high[a]));
        (!inside).then(|| {
            format!(
                "target {id}: centre ({:.3}, {:.3}, {:.3}) is outside the cloud's bounds \
                 ({:.3}..{:.3}, {:.3}..{:.3}, {:.3}..{:.3})",
                c.x, c.y, c.z, low[0], high[0], low[1], high[1], low[2], high[2]
            )
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BlockName, Layer};

    fn cloud_with_leaf_under_right() -> Cloud {
        // A layer-4 patch under the right column of a 30 mm target at the origin.
        let mut positions = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                positions.push([
                    0.024 + 0.0004 * i as f32,
                    -0.015 + 0.0015 * j as f32,
                    -0.035,
                ]);
            }
        }
        Cloud {
            positions,
            ..Cloud::default()
        }
    }

    fn target() -> (String, TargetBox) {
        let target = TargetBox::new([0.0, 0.0, 0.0], [0.03, 0.03, 0.04]);
        ("1".to_owned(), target.expect("a valid box"))
    }

    #[test]
    fn replan_keeps_the_counts_and_recount_follows_the_geometry() {
        let params = Params::default();
        let mut analysis = FrameAnalysis::new(
            Arc::new(cloud_with_leaf_under_right()),
            &HsiFilter { rules: Vec::new() },
            TargetSource::Given(vec![target()]),
            &params,
        );
        let counts = analysis.targets[0].1.counts;
        let below: u32 = BlockName::ALL
            .iter()
            .map(|&name| counts.get(Layer::Below, name))
            .sum();
        assert_eq!(below, 400, "the whole patch lies in layer 4");
        let mut zigzag = params.clone();
        zigzag.t_h = 8;
        analysis.replan(&zigzag);
        assert_eq!(analysis.targets[0].1.counts, counts);
        assert_eq!(
            analysis.targets[0].1.plan.horizontal.strategy.as_str(),
            "zigzag"
        );
        // A margin wide enough that the patch falls in the central column instead.
        let mut wider = params.clone();
        wider.block_margin = 0.05;
        analysis.recount(&wider);
        assert_ne!(analysis.targets[0].1.counts, counts);
    }

    #[test]
    fn a_target_outside_the_cloud_is_named() {
        let cloud = cloud_with_leaf_under_right();
        let mut far = target();
        far.1 = TargetBox::new([1.0, 0.0, 0.0], [0.03, 0.03, 0.04]).expect("a valid box");
        far.0 = "far".to_owned();
        let message = target_outside_cloud(&cloud, &[far]).expect("outside");
        assert!(
            message.starts_with("target far: centre (1.000"),
            "{message}"
        );
    }
}
