//! Occupancy counting kernels: one pass over the points, in groups of eight, without
//! per-point branches.
//!
//! Exactness: a point's f32 coordinate `v` and an f64 boundary `e` satisfy `v >= e` exactly
//! when `v >= up(e)`, with `up(e)` the smallest f32 not below `e` (and `v < e` exactly when
//! `v < up(e)`). So every boundary is rounded up to f32 once, and the kernels compare in f32
//! with the same result as comparing the widened point with the f64 blocks of [`Roi::block`].

use super::Roi;
use crate::model::BlockCounts;

/// Points handled together: their 24 floats are compared lane by lane.
const GROUP: usize = 8;
const LANES: usize = GROUP * 3;
/// Bit `3 i` of a group's lane mask stands for point `i`.
const FIRST_LANE_OF_EACH_POINT: u32 = 0b001_001_001_001_001_001_001_001;
/// Slots 0..36 are the blocks (`layer_index * 9 + block_index`); slot 36 takes the rest.
const OUTSIDE_SLOT: u8 = 36;
const SLOTS: usize = 37;
/// Counter sets used in turn, so that runs of points in one block do not wait on each other.
const COUNTER_SETS: usize = 4;
/// Boundaries compared per axis (x and y have four, padded with +inf; z has five).
const EDGES: usize = 5;
/// Levels 0..=5 per axis: how many of an axis's boundaries a coordinate reaches.
const LEVELS: usize = EDGES + 1;

/// The smallest f32 that is not below `value`.
fn round_up_to_f32(value: f64) -> f32 {
    let nearest = value as f32;
    if f64::from(nearest) < value {
        nearest.next_up()
    } else {
        nearest
    }
}

/// The largest f32 that is not above `value`.
fn round_down_to_f32(value: f64) -> f32 {
    let nearest = value as f32;
    if f64::from(nearest) > value {
        nearest.next_down()
    } else {
        nearest
    }
}

/// The slot of a point from its per-axis levels `(x, y, z)`: inside the RoI when x and y
/// reached 1..=3 boundaries and z 1..=4.
const SLOT_BY_LEVELS: [u8; LEVELS * LEVELS * LEVELS] = {
    let mut table = [OUTSIDE_SLOT; LEVELS * LEVELS * LEVELS];
    let mut x = 1;
    while x <= 3 {
        let mut y = 1;
        while y <= 3 {
            let mut z = 1;
            while z <= 4 {
                let layer_index = 4 - z; // z level 1 is layer 4, the bottom one
                let block_index = (y - 1) * 3 + (x - 1);
                table[(x * LEVELS + y) * LEVELS + z] = (layer_index * 9 + block_index) as u8;
                z += 1;
            }
            y += 1;
        }
        x += 1;
    }
    table
};

/// Counts per slot, in [`COUNTER_SETS`] interleaved sets.
#[derive(Clone, Copy, Debug)]
struct SlotCounters([[u32; SLOTS]; COUNTER_SETS]);

impl SlotCounters {
    fn new() -> SlotCounters {
        SlotCounters([[0; SLOTS]; COUNTER_SETS])
    }

    fn block_counts(&self) -> BlockCounts {
        let mut counts = BlockCounts::default();
        for (slot, count) in counts.counts.iter_mut().flatten().enumerate() {
            *count = self.0.iter().map(|set| set[slot]).sum();
        }
        counts
    }
}

/// A RoI's boundaries in exact f32 form, laid out per lane of a group's floats
/// (`x, y, z, x, y, z, ...`).
#[derive(Clone, Debug)]
struct LaneEdges {
    edges: [[f32; LANES]; EDGES],
    target_min: [f32; LANES],
    target_max: [f32; LANES],
}

impl LaneEdges {
    fn new(roi: &Roi) -> LaneEdges {
        let x = [
            roi.x_edges[0],
            roi.x_edges[1],
            roi.x_edges[2],
            roi.x_edges[3],
            f64::INFINITY,
        ];
        let y = [
            roi.y_edges[0],
            roi.y_edges[1],
            roi.y_edges[2],
            roi.y_edges[3],
            f64::INFINITY,
        ];
        let axes = [x, y, roi.z_edges];
        let target_min = roi.target.min();
        let target_max = roi.target.max();
        LaneEdges {
            edges: std::array::from_fn(|edge| {
                std::array::from_fn(|lane| round_up_to_f32(axes[lane % 3][edge]))
            }),
            target_min: std::array::from_fn(|lane| round_up_to_f32(target_min[lane % 3])),
            target_max: std::array::from_fn(|lane| round_up_to_f32(target_max[lane % 3])),
        }
    }

    /// Adds a group of points to `counters`. Non-finite coordinates reach level 0 (NaN) or
    /// fall outside, and so land in the outside slot.
    #[inline(always)]
    fn count_group(&self, group: &[[f32; 3]; GROUP], counters: &mut SlotCounters) {
        let floats = group.as_flattened();
        let mut levels = [0u8; LANES];
        let mut in_target = [0u8; LANES];
        for lane in 0..LANES {
            let value = floats[lane];
            let mut level = 0u8;
            for edge in &self.edges {
                level += u8::from(value >= edge[lane]);
            }
            levels[lane] = level;
            in_target[lane] =
                u8::from((value >= self.target_min[lane]) & (value < self.target_max[lane]));
        }
        for point in 0..GROUP {
            let lane = point * 3;
            let (x, y, z) = (
                usize::from(levels[lane]),
                usize::from(levels[lane + 1]),
                usize::from(levels[lane + 2]),
            );
            let block_slot = SLOT_BY_LEVELS[((x * LEVELS + y) * LEVELS + z) % SLOT_BY_LEVELS.len()];
            let target_point = in_target[lane] & in_target[lane + 1] & in_target[lane + 2];
            let slot = if target_point == 1 {
                OUTSIDE_SLOT
            } else {
                block_slot
            };
            counters.0[point % COUNTER_SETS][usize::from(slot)] += 1;
        }
    }
}

/// A conservative f32 box around a RoI, tested on a group of points without branches, so
/// that most groups are skipped with one well-predicted branch.
#[derive(Clone, Copy, Debug)]
struct Prefilter {
    /// The box's min and max, repeated per lane.
    min_pattern: [f32; LANES],
    max_pattern: [f32; LANES],
}

impl Prefilter {
    /// Every point of the RoI passes `min <= p <= max` (points outside may pass too).
    fn new(roi: &Roi) -> Prefilter {
        let (roi_min, roi_max) = roi.bounds();
        Prefilter {
            min_pattern: std::array::from_fn(|lane| round_down_to_f32(roi_min[lane % 3])),
            max_pattern: std::array::from_fn(|lane| round_up_to_f32(roi_max[lane % 3])),
        }
    }

    /// Whether any point of the group may lie in the RoI (NaN never does).
    #[inline(always)]
    fn any_may_contain(&self, group: &[[f32; 3]; GROUP]) -> bool {
        let floats = group.as_flattened();
        let mut lanes_inside = 0u32;
        let bounds = self.min_pattern.iter().zip(&self.max_pattern);
        for (lane, (&value, (&min, &max))) in floats.iter().zip(bounds).enumerate() {
            let inside = (value >= min) & (value <= max);
            lanes_inside |= u32::from(inside) << lane;
        }
        lanes_inside & (lanes_inside >> 1) & (lanes_inside >> 2) & FIRST_LANE_OF_EACH_POINT != 0
    }
}

/// The last, partial group of a cloud, padded with NaN points (which count nowhere).
fn padded_group(remainder: &[[f32; 3]]) -> [[f32; 3]; GROUP] {
    let mut group = [[f32::NAN; 3]; GROUP];
    for (slot, point) in group.iter_mut().zip(remainder) {
        *slot = *point;
    }
    group
}

/// Groups per stretch: a stretch (256 points, 3 KiB) is bounded once, and stays in L1 while
/// each RoI near it goes over its groups.
const STRETCH_GROUPS: usize = 32;

/// Everything one RoI needs to count a stretch.
struct RoiKernel {
    edges: LaneEdges,
    prefilter: Prefilter,
}

impl RoiKernel {
    fn new(roi: &Roi) -> RoiKernel {
        RoiKernel {
            edges: LaneEdges::new(roi),
            prefilter: Prefilter::new(roi),
        }
    }

    /// Whether the box `[low, high]` may meet the RoI (never when an axis is NaN-only, as
    /// then `low` is +inf and `high` -inf).
    #[inline(always)]
    fn may_meet(&self, low: &[f32; 3], high: &[f32; 3]) -> bool {
        let (roi_min, roi_max) = (&self.prefilter.min_pattern, &self.prefilter.max_pattern);
        (high[0] >= roi_min[0])
            & (low[0] <= roi_max[0])
            & (high[1] >= roi_min[1])
            & (low[1] <= roi_max[1])
            & (high[2] >= roi_min[2])
            & (low[2] <= roi_max[2])
    }
}

/// `value` when it is below `low`, else `low`: one `minps` lane, which keeps `low` for NaN.
#[inline(always)]
fn lower(value: f32, low: f32) -> f32 {
    if value < low { value } else { low }
}

/// `value` when it is above `high`, else `high`: one `maxps` lane, which keeps `high` for NaN.
#[inline(always)]
fn higher(value: f32, high: f32) -> f32 {
    if value > high { value } else { high }
}

/// The bounding box of a stretch's coordinates, NaN skipped. The floats are taken four at a
/// time; three such quads repeat the axis pattern (x y z x, y z x y, z x y z), so the running
/// min/max is lane-wise SIMD on three accumulator quads.
#[inline(always)]
fn stretch_bounds(stretch: &[[[f32; 3]; GROUP]]) -> ([f32; 3], [f32; 3]) {
    let floats = stretch.as_flattened().as_flattened();
    let (quads, _) = floats.as_chunks::<4>();
    let mut low = [[f32::INFINITY; 4]; 3];
    let mut high = [[f32::NEG_INFINITY; 4]; 3];
    let (triples, _) = quads.as_chunks::<3>();
    for triple in triples {
        for (quad, (low, high)) in triple.iter().zip(low.iter_mut().zip(high.iter_mut())) {
            for lane in 0..4 {
                low[lane] = lower(quad[lane], low[lane]);
                high[lane] = higher(quad[lane], high[lane]);
            }
        }
    }
    let mut stretch_min = [f32::INFINITY; 3];
    let mut stretch_max = [f32::NEG_INFINITY; 3];
    for (quad_index, (low, high)) in low.iter().zip(&high).enumerate() {
        for lane in 0..4 {
            let axis = (quad_index * 4 + lane) % 3;
            stretch_min[axis] = lower(low[lane], stretch_min[axis]);
            stretch_max[axis] = higher(high[lane], stretch_max[axis]);
        }
    }
    (stretch_min, stretch_max)
}

/// Counts one stretch for every RoI whose box its bounding box meets.
fn count_stretch(
    stretch: &[[[f32; 3]; GROUP]],
    kernels: &[RoiKernel],
    counters: &mut [SlotCounters],
) {
    let (stretch_min, stretch_max) = stretch_bounds(stretch);
    for (kernel, roi_counters) in kernels.iter().zip(counters) {
        if !kernel.may_meet(&stretch_min, &stretch_max) {
            continue;
        }
        for group in stretch {
            if kernel.prefilter.any_may_contain(group) {
                kernel.edges.count_group(group, roi_counters);
            }
        }
    }
}

/// Counts several targets' blocks in one pass over the points: the cloud is read stretch by
/// stretch (256 points), each stretch is bounded once, and only the RoIs its box meets go
/// over it, skipping groups of 8 points that their prefilter rejects. Points inside a target
/// box are that target's own and are not counted for it; non-finite points are skipped;
/// blocks are half-open `[min, max)`. The result is in the order of `rois`.
pub fn count_points_for_targets(rois: &[Roi], points_in_roi: &[[f32; 3]]) -> Vec<BlockCounts> {
    let kernels: Vec<RoiKernel> = rois.iter().map(RoiKernel::new).collect();
    let mut counters = vec![SlotCounters::new(); rois.len()];
    let (groups, remainder) = points_in_roi.as_chunks::<GROUP>();
    for stretch in groups.chunks(STRETCH_GROUPS) {
        count_stretch(stretch, &kernels, &mut counters);
    }
    if !remainder.is_empty() {
        count_stretch(&[padded_group(remainder)], &kernels, &mut counters);
    }
    counters.iter().map(SlotCounters::block_counts).collect()
}

/// Counts the points of `points_in_roi` (RoI frame) in the 36 blocks of `roi`, in one pass:
/// groups of 8 points that the RoI's prefilter rejects cost a few SIMD compares, the others
/// are counted exactly. The rules are those of [`count_points_for_targets`].
pub fn count_points(roi: &Roi, points_in_roi: &[[f32; 3]]) -> BlockCounts {
    let kernel = RoiKernel::new(roi);
    let mut counters = SlotCounters::new();
    let (groups, remainder) = points_in_roi.as_chunks::<GROUP>();
    for group in groups {
        if kernel.prefilter.any_may_contain(group) {
            kernel.edges.count_group(group, &mut counters);
        }
    }
    kernel
        .edges
        .count_group(&padded_group(remainder), &mut counters);
    counters.block_counts()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_to_f32_brackets_the_value() {
        for value in [
            0.1f64,
            -0.1,
            0.02,
            1.0 / 3.0,
            0.0,
            1e-40,
            -1e-40,
            1e300,
            -1e300,
        ] {
            let up = round_up_to_f32(value);
            let down = round_down_to_f32(value);
            assert!(
                f64::from(up) >= value && f64::from(down) <= value,
                "{value}"
            );
            assert!(f64::from(up.next_down()) < value || up == f32::NEG_INFINITY.next_up());
            assert!(f64::from(down.next_up()) > value || down == f32::MAX);
        }
        assert_eq!(round_up_to_f32(0.5), 0.5);
        assert_eq!(round_down_to_f32(0.5), 0.5);
    }

    #[test]
    fn slot_table_covers_the_36_blocks_once() {
        let mut seen = [0u32; SLOTS];
        for slot in SLOT_BY_LEVELS {
            seen[usize::from(slot)] += 1;
        }
        assert!(seen[..36].iter().all(|&count| count == 1), "{seen:?}");
        // Level (1, 1, 1): column L, row F, bottom layer 4 -> slot 3 * 9 + 0.
        assert_eq!(SLOT_BY_LEVELS[(LEVELS + 1) * LEVELS + 1], 27);
    }
}
