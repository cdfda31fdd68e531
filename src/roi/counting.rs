//! Occupancy counting kernels: one pass over the points, stretch by stretch, in SIMD-shaped
//! lane loops and without per-point branches.
//!
//! Shape: the cloud is read in stretches of [`STRETCH`] points. Each stretch's bounding box
//! is taken first (a min/max over the raw `x y z` floats, which the compiler keeps in six SIMD
//! registers). Only when that box meets a RoI is the stretch turned into x, y and z quads
//! (four points per quad), and only those RoIs go over it: a group of eight points none of
//! which lies in the RoI's box costs a dozen lane-wise compares, the others get their slot
//! (block or none) lane by lane and are added to counters. Which RoIs a stretch's box meets
//! is found four RoIs at a time, as one bit per RoI; a pass takes up to 64 RoIs.
//!
//! The lane loops (`[f32; 4]` arrays, one operation per loop) are what the compiler turns into
//! SSE instructions without `unsafe`; where it did not (see the `#[inline(never)]` notes), the
//! function boundary is what keeps a result in one register.
//!
//! Exactness: a point's f32 coordinate `v` and an f64 boundary `e` satisfy `v >= e` exactly
//! when `v >= up(e)`, with `up(e)` the smallest f32 not below `e` (and `v < e` exactly when
//! `v < up(e)`). So every boundary is rounded up to f32 once, and the kernels compare in f32
//! with the same result as comparing the widened point with the f64 blocks of [`Roi::block`].
//! A NaN coordinate fails every compare, so such a point is in no box and counts nowhere.

use super::Roi;
use crate::model::BlockCounts;
use crate::model::lanes::{higher, lower};

/// Points per stretch: bounded once, and (when a RoI is near) turned into quads in L1.
/// (Measured on the benchmark's scene: 64 and 96 count ten targets equally fast, 96 one
/// target faster; 32 is slower for both, 128 for ten.)
const STRETCH: usize = 96;
/// Points per quad: one SIMD register per axis.
const QUAD: usize = 4;
/// Floats in which the axis pattern `x y z` lines up with four lanes again (four points).
const PATTERN: usize = 12;
/// Slots 0..36 are the blocks (`layer_index * 9 + block_index`); slot 36 takes the rest.
/// Counter sets have 64 slots, so that a slot masked with `SLOT_MASK` is always in range.
const OUTSIDE_SLOT: u32 = 36;
const SLOTS: usize = 64;
const SLOT_MASK: u32 = 63;

/// Four lanes of one axis, or of all-ones / zero masks.
type Quad = [f32; QUAD];
type MaskQuad = [u32; QUAD];

#[inline(always)]
fn at_least(values: &Quad, edges: &Quad) -> MaskQuad {
    std::array::from_fn(|lane| {
        if values[lane] >= edges[lane] {
            u32::MAX
        } else {
            0
        }
    })
}

#[inline(always)]
fn below(values: &Quad, edges: &Quad) -> MaskQuad {
    std::array::from_fn(|lane| {
        if values[lane] < edges[lane] {
            u32::MAX
        } else {
            0
        }
    })
}

#[inline(always)]
fn and(a: MaskQuad, b: MaskQuad) -> MaskQuad {
    std::array::from_fn(|lane| a[lane] & b[lane])
}

/// `a` and not `b`.
#[inline(always)]
fn and_not(a: MaskQuad, b: MaskQuad) -> MaskQuad {
    std::array::from_fn(|lane| a[lane] & !b[lane])
}

#[inline(always)]
fn or(a: MaskQuad, b: MaskQuad) -> MaskQuad {
    std::array::from_fn(|lane| a[lane] | b[lane])
}

#[inline(always)]
fn any(mask: MaskQuad) -> bool {
    mask.iter().fold(0, |any, lane| any | lane) != 0
}

#[inline(always)]
fn add(a: [u32; QUAD], b: [u32; QUAD]) -> [u32; QUAD] {
    std::array::from_fn(|lane| a[lane] + b[lane])
}

/// Ones where a mask is set: a mask turned into a 0/1 count.
#[inline(always)]
fn ones(mask: MaskQuad) -> [u32; QUAD] {
    std::array::from_fn(|lane| mask[lane] & 1)
}

/// The smallest f32 that is not below `value`.
fn round_up_to_f32(value: f64) -> f32 {
    let nearest = value as f32;
    if f64::from(nearest) < value {
        nearest.next_up()
    } else {
        nearest
    }
}

/// Counts per slot, one counter set per quad lane, so that neighbouring points in the same
/// block do not wait on each other's increments.
#[derive(Clone, Copy, Debug)]
struct SlotCounters([[u32; SLOTS]; QUAD]);

impl SlotCounters {
    fn new() -> SlotCounters {
        SlotCounters([[0; SLOTS]; QUAD])
    }

    #[inline(always)]
    fn add(&mut self, slots: [u32; QUAD]) {
        for (set, slot) in self.0.iter_mut().zip(slots) {
            set[(slot & SLOT_MASK) as usize] += 1;
        }
    }

    fn block_counts(&self) -> BlockCounts {
        let mut counts = BlockCounts::default();
        for (slot, count) in counts.counts.iter_mut().flatten().enumerate() {
            *count = self.0.iter().map(|set| set[slot]).sum();
        }
        counts
    }
}

/// Four points as one quad per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
struct PointQuads {
    x: Quad,
    y: Quad,
    z: Quad,
}

impl PointQuads {
    /// Four points' floats `x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3` go to one quad per axis.
    #[inline(always)]
    fn new(floats: &[f32; PATTERN]) -> PointQuads {
        PointQuads {
            x: [floats[0], floats[3], floats[6], floats[9]],
            y: [floats[1], floats[4], floats[7], floats[10]],
            z: [floats[2], floats[5], floats[8], floats[11]],
        }
    }
}

/// Quads per stretch.
const STRETCH_QUADS: usize = STRETCH / QUAD;

/// A stretch as quads, four points each. Not inlined: so the compiler builds the quads with
/// shuffles (inlined, it copied them float by float).
#[inline(never)]
fn stretch_quads(stretch: &[[f32; 3]; STRETCH]) -> [PointQuads; STRETCH_QUADS] {
    let (patterns, _) = stretch.as_flattened().as_chunks::<PATTERN>();
    std::array::from_fn(|index| match patterns.get(index) {
        Some(floats) => PointQuads::new(floats),
        None => PointQuads::new(&[f32::NAN; PATTERN]),
    })
}

/// A value in every lane.
type Splat = Quad;

fn splat(value: f32) -> Splat {
    [value; QUAD]
}

/// An axis-aligned box `[min, max)` with every bound in every lane.
#[derive(Clone, Copy, Debug)]
struct BoxLanes {
    min: [Splat; 3],
    max: [Splat; 3],
}

impl BoxLanes {
    /// The box rounded to exact f32 bounds.
    fn new(min: [f64; 3], max: [f64; 3]) -> BoxLanes {
        BoxLanes {
            min: min.map(|bound| splat(round_up_to_f32(bound))),
            max: max.map(|bound| splat(round_up_to_f32(bound))),
        }
    }

    /// Which of four points lie in the box (none with a NaN coordinate).
    #[inline(always)]
    fn contains(&self, points: &PointQuads) -> MaskQuad {
        let in_x = and(
            at_least(&points.x, &self.min[0]),
            below(&points.x, &self.max[0]),
        );
        let in_y = and(
            at_least(&points.y, &self.min[1]),
            below(&points.y, &self.max[1]),
        );
        let in_z = and(
            at_least(&points.z, &self.min[2]),
            below(&points.z, &self.max[2]),
        );
        and(in_x, and(in_y, in_z))
    }
}

/// Everything one RoI needs to count points, in exact f32 form.
#[derive(Clone, Debug)]
struct RoiKernel {
    roi: BoxLanes,
    /// The target box's x and y bounds `[min, max)`; its points are the target's own. (In z
    /// the target spans layers 2 and 3, `[z_inner[0], z_inner[2])`.)
    target_min_xy: [Splat; 2],
    target_max_xy: [Splat; 2],
    /// The inner block boundaries: two per horizontal axis, three in z.
    x_inner: [Splat; 2],
    y_inner: [Splat; 2],
    z_inner: [Splat; 3],
}

impl RoiKernel {
    fn new(roi: &Roi) -> RoiKernel {
        let (roi_min, roi_max) = roi.bounds();
        let up = |bound: f64| splat(round_up_to_f32(bound));
        RoiKernel {
            roi: BoxLanes::new(roi_min.coords.into(), roi_max.coords.into()),
            target_min_xy: [up(roi.target.min().x), up(roi.target.min().y)],
            target_max_xy: [up(roi.target.max().x), up(roi.target.max().y)],
            x_inner: [up(roi.x_edges[1]), up(roi.x_edges[2])],
            y_inner: [up(roi.y_edges[1]), up(roi.y_edges[2])],
            z_inner: [up(roi.z_edges[1]), up(roi.z_edges[2]), up(roi.z_edges[3])],
        }
    }

    /// Each of four points' slot: its block when it lies in the RoI (`inside`) and not in
    /// the target, else the outside slot. Not inlined: its result then stays one SIMD
    /// register, where inlined into the counting loop the compiler computed it lane by lane.
    #[inline(never)]
    fn slots(&self, inside: MaskQuad, points: &PointQuads) -> [u32; QUAD] {
        let above_bottom = at_least(&points.z, &self.z_inner[0]);
        let above_centre = at_least(&points.z, &self.z_inner[1]);
        let above_top = at_least(&points.z, &self.z_inner[2]);
        let in_target = and(
            and(
                and(
                    at_least(&points.x, &self.target_min_xy[0]),
                    below(&points.x, &self.target_max_xy[0]),
                ),
                and(
                    at_least(&points.y, &self.target_min_xy[1]),
                    below(&points.y, &self.target_max_xy[1]),
                ),
            ),
            and_not(above_bottom, above_top),
        );
        let counted = and_not(inside, in_target);
        let column = add(
            ones(at_least(&points.x, &self.x_inner[0])),
            ones(at_least(&points.x, &self.x_inner[1])),
        );
        let row = add(
            ones(at_least(&points.y, &self.y_inner[0])),
            ones(at_least(&points.y, &self.y_inner[1])),
        );
        let level = add(ones(above_bottom), add(ones(above_centre), ones(above_top)));
        std::array::from_fn(|lane| {
            // z level 0 is layer 4 (slots 27..36), level 3 is layer 1 (slots 0..9).
            let block_slot = (3 - level[lane]) * 9 + row[lane] * 3 + column[lane];
            (block_slot & counted[lane]) | (OUTSIDE_SLOT & !counted[lane])
        })
    }

    /// Adds eight points (two quads) to `counters` when any of them lies in the RoI.
    #[inline(always)]
    fn count_eight(&self, points: &[PointQuads; 2], counters: &mut SlotCounters) {
        let inside_first = self.roi.contains(&points[0]);
        let inside_second = self.roi.contains(&points[1]);
        if !any(or(inside_first, inside_second)) {
            return;
        }
        counters.add(self.slots(inside_first, &points[0]));
        counters.add(self.slots(inside_second, &points[1]));
    }
}

/// Lane-wise [`lower`].
#[inline(always)]
fn lowest(a: Quad, b: Quad) -> Quad {
    std::array::from_fn(|lane| lower(a[lane], b[lane]))
}

/// Lane-wise [`higher`].
#[inline(always)]
fn highest(a: Quad, b: Quad) -> Quad {
    std::array::from_fn(|lane| higher(a[lane], b[lane]))
}

/// Three quads `a b c` in the 12-float pattern (`x y z x | y z x y | z x y z`) folded with
/// `fold` into `[x, y, z, _]` (lane 3 means nothing): the four lines `a0 a1 a2`, `a3 b0 b1`,
/// `b2 b3 c0` and `c1 c2 c3` are each one point's `x y z`.
#[inline(always)]
fn fold_pattern(pattern: &[Quad; 3], fold: fn(Quad, Quad) -> Quad) -> Quad {
    let [a, b, c] = pattern;
    let first = fold(*a, [a[3], b[0], b[1], b[1]]);
    let second = fold([b[2], b[3], c[0], c[0]], [c[1], c[2], c[3], c[3]]);
    fold(first, second)
}

/// The running min/max of a stretch's floats per lane of the 12-float pattern, NaN skipped:
/// three quads each, eight points at a time. Not inlined, so that the compiler keeps this
/// loop in six SIMD registers whatever the caller does with the result.
#[inline(never)]
fn pattern_bounds(stretch: &[[f32; 3]; STRETCH]) -> ([Quad; 3], [Quad; 3]) {
    let (patterns, _) = stretch.as_flattened().as_chunks::<QUAD>();
    let (eights, _) = patterns.as_chunks::<6>();
    let mut low = [[f32::INFINITY; QUAD]; 3];
    let mut high = [[f32::NEG_INFINITY; QUAD]; 3];
    for quads in eights {
        for index in 0..3 {
            let (first, second) = (quads[index], quads[index + 3]);
            low[index] = lowest(second, lowest(first, low[index]));
            high[index] = highest(second, highest(first, high[index]));
        }
    }
    (low, high)
}

/// The bounding box of a stretch's coordinates, NaN skipped, as quads `[x, y, z, _]` (lane
/// 3 mixes axes and means nothing).
#[inline(always)]
fn stretch_bounds(stretch: &[[f32; 3]; STRETCH]) -> (Quad, Quad) {
    let (low, high) = pattern_bounds(stretch);
    (fold_pattern(&low, lowest), fold_pattern(&high, highest))
}

/// RoIs counted in one pass over the cloud: which of them a stretch meets is one bit each.
const BATCH: usize = 64;

/// The boxes of up to four RoIs, one lane each (lanes without a RoI never meet anything).
#[derive(Clone, Copy, Debug)]
struct FourBoxes {
    min: [Quad; 3],
    max: [Quad; 3],
}

/// The boxes of a batch of RoIs, four to a [`FourBoxes`].
fn four_boxes(kernels: &[RoiKernel]) -> Vec<FourBoxes> {
    kernels
        .chunks(QUAD)
        .map(|four| {
            let bound = |axis: usize, lane: usize, max: bool| match four.get(lane) {
                Some(kernel) if max => kernel.roi.max[axis][0],
                Some(kernel) => kernel.roi.min[axis][0],
                None if max => f32::NEG_INFINITY,
                None => f32::INFINITY,
            };
            FourBoxes {
                min: std::array::from_fn(|axis| {
                    std::array::from_fn(|lane| bound(axis, lane, false))
                }),
                max: std::array::from_fn(|axis| {
                    std::array::from_fn(|lane| bound(axis, lane, true))
                }),
            }
        })
        .collect()
}

/// One bit per RoI of the batch whose box the box `[low, high]` (quads `[x, y, z, _]`) may
/// meet: `high >= min` and `low < max` on every axis (never when an axis is NaN-only, as
/// then `low` is +inf and `high` -inf).
#[inline(always)]
fn near_rois(boxes: &[FourBoxes], low: &Quad, high: &Quad) -> u64 {
    let mut near = 0u64;
    for (four_index, four) in boxes.iter().enumerate() {
        let mut meets = [u32::MAX; QUAD];
        for axis in 0..3 {
            let (low, high) = (splat(low[axis]), splat(high[axis]));
            meets = and(
                meets,
                and(
                    at_least(&high, &four.min[axis]),
                    below(&low, &four.max[axis]),
                ),
            );
        }
        for (lane, meets) in meets.iter().enumerate() {
            near |= u64::from(meets & 1) << (four_index * QUAD + lane);
        }
    }
    near
}

/// Counts one stretch for every RoI of the batch whose box its bounding box meets.
#[inline(always)]
fn count_stretch(
    stretch: &[[f32; 3]; STRETCH],
    kernels: &[RoiKernel],
    boxes: &[FourBoxes],
    counters: &mut [SlotCounters],
) {
    let (stretch_min, stretch_max) = stretch_bounds(stretch);
    let near = near_rois(boxes, &stretch_min, &stretch_max);
    if near == 0 {
        return;
    }
    let quads = stretch_quads(stretch);
    let (eights, _) = quads.as_chunks::<2>();
    let mut remaining = near;
    while remaining != 0 {
        let index = remaining.trailing_zeros() as usize;
        remaining &= remaining - 1;
        if let (Some(kernel), Some(roi_counters)) = (kernels.get(index), counters.get_mut(index)) {
            for eight in eights {
                kernel.count_eight(eight, roi_counters);
            }
        }
    }
}

/// Counts a batch of at most [`BATCH`] RoIs in one pass over the points.
fn count_batch(kernels: &[RoiKernel], points_in_roi: &[[f32; 3]], counters: &mut [SlotCounters]) {
    let boxes = four_boxes(kernels);
    let (stretches, remainder) = points_in_roi.as_chunks::<STRETCH>();
    for stretch in stretches {
        count_stretch(stretch, kernels, &boxes, counters);
    }
    if !remainder.is_empty() {
        // The last, partial stretch, padded with NaN points (which count nowhere).
        let mut last = [[f32::NAN; 3]; STRETCH];
        last[..remainder.len()].copy_from_slice(remainder);
        count_stretch(&last, kernels, &boxes, counters);
    }
}

/// Counts several targets' blocks in one pass over the points (one per 64 targets): the cloud
/// is read stretch by stretch (96 points), each stretch is bounded once, and only the RoIs
/// its box meets go over it. Points inside a target box are that target's own and are not
/// counted for it; non-finite points are skipped; blocks are half-open `[min, max)`. The
/// result is in the order of `rois`.
pub fn count_points_for_targets(rois: &[Roi], points_in_roi: &[[f32; 3]]) -> Vec<BlockCounts> {
    let kernels: Vec<RoiKernel> = rois.iter().map(RoiKernel::new).collect();
    let mut counters = vec![SlotCounters::new(); rois.len()];
    for (batch, batch_counters) in kernels.chunks(BATCH).zip(counters.chunks_mut(BATCH)) {
        count_batch(batch, points_in_roi, batch_counters);
    }
    counters.iter().map(SlotCounters::block_counts).collect()
}

/// Counts the points of `points_in_roi` (RoI frame) in the 36 blocks of `roi`, in one pass,
/// with the rules of [`count_points_for_targets`].
pub fn count_points(roi: &Roi, points_in_roi: &[[f32; 3]]) -> BlockCounts {
    let mut counts = count_points_for_targets(std::slice::from_ref(roi), points_in_roi);
    counts.pop().unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_up_to_f32_is_the_smallest_f32_not_below() {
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
            assert!(f64::from(up) >= value, "{value}");
            assert!(f64::from(up.next_down()) < value, "{value}");
        }
        assert_eq!(round_up_to_f32(0.5), 0.5);
    }

    #[test]
    fn quads_hold_each_axis_in_point_order() {
        let floats: [f32; PATTERN] = std::array::from_fn(|index| index as f32);
        let quads = PointQuads::new(&floats);
        for point in 0..QUAD {
            assert_eq!(quads.x[point], (3 * point) as f32);
            assert_eq!(quads.y[point], (3 * point + 1) as f32);
            assert_eq!(quads.z[point], (3 * point + 2) as f32);
        }
    }

    #[test]
    fn stretch_bounds_skip_nan() {
        let mut stretch = [[f32::NAN; 3]; STRETCH];
        let (low, high) = stretch_bounds(&stretch);
        assert_eq!(
            (&low[..3], &high[..3]),
            (&[f32::INFINITY; 3][..], &[f32::NEG_INFINITY; 3][..])
        );
        stretch[5] = [1.0, -2.0, 3.0];
        stretch[40] = [-1.0, 2.0, f32::NAN];
        stretch[63] = [0.5, 0.0, -4.0];
        let (low, high) = stretch_bounds(&stretch);
        assert_eq!(
            (&low[..3], &high[..3]),
            (&[-1.0, -2.0, -4.0][..], &[1.0, 2.0, 3.0][..])
        );
    }

    #[test]
    fn a_stretch_with_one_finite_point_in_four_is_counted() {
        // Only every fourth point has depth: the folded bounds' unused lane is then +inf
        // or -inf, and must not keep the stretch from its RoI.
        let target =
            crate::model::TargetBox::new([0.0, 0.0, 0.0], [0.03, 0.03, 0.04]).expect("target");
        let roi = Roi::new(target, &crate::model::Params::default());
        let block_center = roi.blocks().next().expect("a block").center();
        let mut stretch = [[f32::NAN; 3]; STRETCH];
        for point in stretch.iter_mut().step_by(QUAD) {
            *point = [block_center.x, block_center.y, block_center.z].map(|value| value as f32);
        }
        let counts = count_points(&roi, stretch.as_slice());
        let counted: u32 = counts.counts.iter().flatten().sum();
        assert_eq!(counted, (STRETCH / QUAD) as u32);
    }
}
