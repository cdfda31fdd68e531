//! How robust a target's decisions are: each stage's strategy over `samples` perturbed
//! copies of the target, as a D435 and a detector err, and per block how many points it is
//! from flipping its occupancy.
//!
//! The error model, per sample (seeded, so a run repeats exactly):
//! - the detector: the box centre moves by a normal error of [`ErrorModel::centre_sigma_m`]
//!   along each axis, and each side scales by `1 + e`, `e` normal with
//!   [`ErrorModel::size_sigma`] (clamped to `[-0.5, 0.5]`);
//! - the depth: the whole cloud shifts along the camera's viewing direction (RoI `+y`, the
//!   robot facing the plants) by a normal error of [`ErrorModel::depth_sigma_m`], which is
//!   counted as the box shifting the other way. (A D435's RMS depth noise at 0.3 m is well
//!   under a millimetre; its absolute error, within 2 % of the distance, is what moves a
//!   cloud against its blocks.)
//!
//! Every sample's blocks are counted in one pass over the cloud (many RoIs at once) and
//! planned with the same parameters.

use crate::model::{BlockCounts, BlockName, Layer, Params, TargetBox};
use crate::planner::{self, Stage, Strategy};
use crate::roi::{Roi, count_points_for_targets};
use nalgebra::Vector3;

/// The perturbation model's sizes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorModel {
    /// The detector's centre error per axis, metres (standard deviation).
    pub centre_sigma_m: f64,
    /// The detector's relative size error per side (standard deviation).
    pub size_sigma: f64,
    /// The depth error along the viewing direction, metres (standard deviation).
    pub depth_sigma_m: f64,
}

impl Default for ErrorModel {
    /// A detector off by 2 mm and 5 %, a depth off by 2 mm (about 0.7 % at 0.3 m).
    fn default() -> Self {
        ErrorModel {
            centre_sigma_m: 0.002,
            size_sigma: 0.05,
            depth_sigma_m: 0.002,
        }
    }
}

/// What the perturbed samples decided, and how close each block is to flipping.
#[derive(Clone, Debug, PartialEq)]
pub struct Robustness {
    pub samples: usize,
    pub seed: u64,
    pub model: ErrorModel,
    /// Per stage (horizontal, vertical, drag), each option and its share of the samples.
    pub stages: [Vec<(Strategy, f64)>; 3],
    /// Per layer and block (in [`BlockName::ALL`] order), the points that would flip its
    /// occupancy at the nominal box: for an occupied block how many to take away, for a
    /// free one how many to add.
    pub points_to_flip: [[u32; 9]; 4],
}

impl Robustness {
    /// The `count` blocks nearest to flipping at the nominal box, nearest first (ties by
    /// layer, then block order): `(points to add or take away, layer, block)`.
    pub fn nearest_flips(&self, count: usize) -> Vec<(u32, Layer, BlockName)> {
        let mut blocks: Vec<(u32, Layer, BlockName)> = Layer::ALL
            .iter()
            .zip(&self.points_to_flip)
            .flat_map(|(&layer, points)| {
                BlockName::ALL
                    .iter()
                    .zip(points)
                    .map(move |(&block, &points)| (points, layer, block))
            })
            .collect();
        blocks.sort_by_key(|(points, layer, _)| (*points, layer.number()));
        blocks.truncate(count);
        blocks
    }
}

/// A seeded generator (SplitMix64) with normal samples (Box-Muller).
struct Seeded(u64);

impl Seeded {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `(0, 1]`.
    fn unit(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.unit(), self.unit());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The target's box in one perturbed sample.
fn perturbed(target: &TargetBox, model: &ErrorModel, random: &mut Seeded) -> TargetBox {
    let centre_error =
        Vector3::new(random.normal(), random.normal(), random.normal()) * model.centre_sigma_m;
    // The cloud moving by `d` along +y is the box moving by `-d`.
    let depth_error = Vector3::new(0.0, -random.normal() * model.depth_sigma_m, 0.0);
    let scale = Vector3::new(random.normal(), random.normal(), random.normal())
        .map(|e| 1.0 + (e * model.size_sigma).clamp(-0.5, 0.5));
    TargetBox {
        center: target.center + centre_error + depth_error,
        size: target.size.component_mul(&scale),
    }
}

/// Points that flip a block with `count` points at `min_points`.
fn points_to_flip(count: u32, min_points: u32) -> u32 {
    if count >= min_points {
        count - min_points + 1
    } else {
        min_points - count
    }
}

/// The decisions over `samples` perturbed copies of `target` (seeded by `seed`), and how far
/// each block of the nominal box is from flipping. `counts` are the nominal box's counts.
pub fn robustness(
    points_in_roi: &[[f32; 3]],
    target: &TargetBox,
    counts: &BlockCounts,
    params: &Params,
    model: &ErrorModel,
    samples: usize,
    seed: u64,
) -> Robustness {
    let mut random = Seeded(seed);
    let rois: Vec<Roi> = (0..samples)
        .map(|_| Roi::new(perturbed(target, model, &mut random), params))
        .collect();
    let sample_counts = count_points_for_targets(&rois, points_in_roi);
    let mut tallies: [Vec<(Strategy, usize)>; 3] =
        Stage::ALL.map(|stage| Strategy::options(stage).iter().map(|s| (*s, 0)).collect());
    for (roi, counts) in rois.iter().zip(&sample_counts) {
        let plan = planner::plan(roi, counts, params);
        for (stage, tally) in Stage::ALL.iter().zip(tallies.iter_mut()) {
            let chosen = plan.strategy(*stage);
            if let Some(entry) = tally.iter_mut().find(|(option, _)| *option == chosen) {
                entry.1 += 1;
            }
        }
    }
    let share = |count: usize| {
        if samples == 0 {
            0.0
        } else {
            count as f64 / samples as f64
        }
    };
    Robustness {
        samples,
        seed,
        model: *model,
        stages: tallies.map(|tally| {
            tally
                .into_iter()
                .map(|(option, count)| (option, share(count)))
                .collect()
        }),
        points_to_flip: Layer::ALL.map(|layer| {
            BlockName::ALL.map(|name| points_to_flip(counts.get(layer, name), params.min_points))
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::{DragStrategy, VerticalStrategy};
    use crate::roi::count_points;
    use nalgebra::Point3;

    fn berry() -> TargetBox {
        TargetBox {
            center: Point3::new(0.0, 0.0, 0.0),
            size: Vector3::new(0.03, 0.03, 0.04),
        }
    }

    fn share_of(robustness: &Robustness, stage: usize, strategy: Strategy) -> f64 {
        robustness.stages[stage]
            .iter()
            .find(|(option, _)| *option == strategy)
            .map_or(0.0, |(_, share)| *share)
    }

    #[test]
    fn an_isolated_berry_decides_the_same_in_every_sample() {
        let params = Params::default();
        let counts = BlockCounts::default();
        let robustness = robustness(
            &[],
            &berry(),
            &counts,
            &params,
            &ErrorModel::default(),
            200,
            7,
        );
        for stage in 0..3 {
            let top = robustness.stages[stage]
                .iter()
                .map(|(_, share)| *share)
                .fold(0.0, f64::max);
            assert_eq!(top, 1.0, "stage {stage}: {:?}", robustness.stages[stage]);
        }
        assert_eq!(robustness.points_to_flip, [[params.min_points; 9]; 4]);
    }

    /// A leaf of `min_points` points lying exactly on the boundary between layer 2 (beside
    /// the fruit's upper half) and layer 1 (above it), left of the fruit: a box a little
    /// higher puts it in layer 2 (zig-zag up), a little lower in layer 1 (straight up; the
    /// drag looks at layer 1's centre only, so it stays none), so stage 2 splits; and the
    /// same seed gives the same split.
    #[test]
    fn a_leaf_on_a_block_boundary_splits_the_decisions_and_a_seed_repeats() {
        let params = Params::default();
        let target = berry();
        let roi = Roi::new(target, &params);
        let left = roi.block(Layer::Above, BlockName::L_C);
        let (layer1_bottom, _) = roi.layer_extent(Layer::Above);
        let x = ((left.min.x + left.max.x) / 2.0) as f32;
        let y = ((left.min.y + left.max.y) / 2.0) as f32;
        let leaf: Vec<[f32; 3]> = (0..params.min_points)
            .map(|i| [x + i as f32 * 1e-4, y, layer1_bottom as f32])
            .collect();
        let counts = count_points(&roi, &leaf);
        let model = ErrorModel::default();
        let first = robustness(&leaf, &target, &counts, &params, &model, 400, 11);
        let zigzag = share_of(&first, 1, Strategy::Vertical(VerticalStrategy::Zigzag));
        assert!(zigzag > 0.3 && zigzag < 0.7, "{:?}", first.stages);
        assert_eq!(
            share_of(&first, 2, Strategy::Drag(DragStrategy::None)),
            1.0,
            "{:?}",
            first.stages
        );
        // At the nominal box the leaf lies in one of the two left blocks (the f32 point on
        // the f64 edge falls to one side): that block flips with one point fewer, the other
        // needs all of them to become occupied.
        let left = BlockName::ALL
            .iter()
            .position(|name| *name == BlockName::L_C)
            .expect("L_C");
        let mut flips = [
            first.points_to_flip[Layer::Above.index()][left],
            first.points_to_flip[Layer::Upper.index()][left],
        ];
        flips.sort_unstable();
        assert_eq!(flips, [1, params.min_points]);
        let again = robustness(&leaf, &target, &counts, &params, &model, 400, 11);
        assert_eq!(first, again, "a seed repeats exactly");
        let other = robustness(&leaf, &target, &counts, &params, &model, 400, 12);
        assert_ne!(
            first.stages, other.stages,
            "another seed draws other samples"
        );
    }
}
