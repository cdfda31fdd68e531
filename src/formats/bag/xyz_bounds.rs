//! Counting and bounding the points of a PointCloud2 row whose `x y z` are three consecutive
//! little-endian floats, as fast as the bytes arrive (`info` reads every frame of a bag).
//!
//! A point counts when its three coordinates are finite; its bounds are the min and max per
//! axis. For the usual point sizes (12, 16 and 32 bytes: `x y z`, `x y z rgb`, PCL's padded
//! `x y z _ rgb ...`) four points go at once, one lane each, in `[f32; 4]` lane loops the
//! compiler turns into SSE instructions: a point not counted becomes NaN, which a min or max
//! with the running value second passes over (`minps`/`maxps`). Other sizes, and the points
//! after the last four, go point by point.

use crate::model::lanes::{higher, lower};

/// The count of finite points and their running bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct XyzBounds {
    pub(super) finite: usize,
    pub(super) low: [f32; 3],
    pub(super) high: [f32; 3],
}

impl Default for XyzBounds {
    fn default() -> Self {
        XyzBounds {
            finite: 0,
            low: [f32::INFINITY; 3],
            high: [f32::NEG_INFINITY; 3],
        }
    }
}

impl XyzBounds {
    /// `(min, max)`, when a point was counted.
    pub(super) fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        (self.finite > 0).then_some((self.low, self.high))
    }

    /// Adds one point when its coordinates are all finite.
    pub(super) fn add(&mut self, position: [f32; 3]) {
        if position.iter().all(|v| v.is_finite()) {
            self.finite += 1;
            for (axis, &value) in position.iter().enumerate() {
                if value < self.low[axis] {
                    self.low[axis] = value;
                }
                if value > self.high[axis] {
                    self.high[axis] = value;
                }
            }
        }
    }

    /// Adds every point of `row`: points of `point_step` bytes, `x y z` the floats at
    /// `x_at`, `x_at + 4` and `x_at + 8` of each (the caller checked `x_at + 12 <=
    /// point_step`).
    pub(super) fn add_row(&mut self, row: &[u8], point_step: usize, x_at: usize) {
        let rest = match point_step {
            12 => self.add_fours::<12>(row, x_at),
            16 => self.add_fours::<16>(row, x_at),
            32 => self.add_fours::<32>(row, x_at),
            _ => row,
        };
        for point in rest.chunks_exact(point_step) {
            let float = |at: usize| {
                let mut raw = [0u8; 4];
                raw.copy_from_slice(&point[at..at + 4]);
                f32::from_le_bytes(raw)
            };
            self.add([float(x_at), float(x_at + 4), float(x_at + 8)]);
        }
    }

    /// Adds the points of `row` (of `STEP` bytes each) four at a time; returns the bytes
    /// left over (fewer than four points).
    fn add_fours<'r, const STEP: usize>(&mut self, row: &'r [u8], x_at: usize) -> &'r [u8] {
        let (points, _) = row.as_chunks::<STEP>();
        let (fours, _) = points.as_chunks::<4>();
        let mut lanes = Lanes::new(*self);
        lanes.add(fours, x_at);
        *self = lanes.finish(*self);
        &row[fours.len() * 4 * STEP..]
    }
}

/// +0 for a finite `value`, NaN for NaN or an infinity: one `subps` lane.
#[allow(clippy::eq_op)] // not 0 for every float: that is the point
#[inline(always)]
fn zero_if_finite(value: f32) -> f32 {
    value - value
}

/// Four lanes of one axis.
type Quad = [f32; 4];

/// The running count and bounds of four lanes (point `i` of each four in lane `i`).
struct Lanes {
    low: [Quad; 3],
    high: [Quad; 3],
    finite: [u32; 4],
}

impl Lanes {
    fn new(bounds: XyzBounds) -> Lanes {
        Lanes {
            low: bounds.low.map(|low| [low; 4]),
            high: bounds.high.map(|high| [high; 4]),
            finite: [0; 4],
        }
    }

    /// Not inlined: so that the compiler keeps the lanes in SIMD registers whatever the
    /// caller does.
    #[inline(never)]
    fn add<const STEP: usize>(&mut self, fours: &[[[u8; STEP]; 4]], x_at: usize) {
        let float = |point: &[u8; STEP], at: usize| {
            let mut raw = [0u8; 4];
            raw.copy_from_slice(&point[at..at + 4]);
            f32::from_le_bytes(raw)
        };
        let (mut low, mut high, mut finite) = (self.low, self.high, self.finite);
        for four in fours {
            let axes: [Quad; 3] = [x_at, x_at + 4, x_at + 8]
                .map(|at| std::array::from_fn(|lane| float(&four[lane], at)));
            // +0 for a point whose three coordinates are finite, NaN for any other.
            let spoiled: Quad = std::array::from_fn(|lane| {
                zero_if_finite(axes[0][lane])
                    + zero_if_finite(axes[1][lane])
                    + zero_if_finite(axes[2][lane])
            });
            for lane in 0..4 {
                // An ordered comparison: false for NaN.
                #[allow(clippy::eq_op)] // not true of every float: that is the point
                let counted = spoiled[lane] == spoiled[lane];
                finite[lane] += u32::from(counted);
            }
            for axis in 0..3 {
                // `v - +0` is `v` to the bit (-0 included); `v - NaN` is NaN, which the
                // min and max pass over.
                let value: Quad = std::array::from_fn(|lane| axes[axis][lane] - spoiled[lane]);
                low[axis] = std::array::from_fn(|lane| lower(value[lane], low[axis][lane]));
                high[axis] = std::array::from_fn(|lane| higher(value[lane], high[axis][lane]));
            }
        }
        (self.low, self.high, self.finite) = (low, high, finite);
    }

    fn finish(&self, mut bounds: XyzBounds) -> XyzBounds {
        bounds.finite += self
            .finite
            .iter()
            .map(|&count| count as usize)
            .sum::<usize>();
        for axis in 0..3 {
            bounds.low[axis] = self.low[axis].iter().copied().fold(bounds.low[axis], lower);
            bounds.high[axis] = self.high[axis]
                .iter()
                .copied()
                .fold(bounds.high[axis], higher);
        }
        bounds
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn coordinate() -> impl Strategy<Value = f32> {
        prop_oneof![
            8 => -5.0f32..5.0,
            1 => Just(-0.0),
            1 => Just(f32::MAX),
            1 => Just(f32::MIN),
            1 => Just(f32::MIN_POSITIVE / 4.0),
            1 => Just(f32::NAN),
            1 => Just(f32::INFINITY),
            1 => Just(f32::NEG_INFINITY),
        ]
    }

    proptest! {
        /// Any points, any padding before and after `x y z`: what a point-by-point loop
        /// counts.
        #[test]
        fn a_row_counts_and_bounds_as_point_by_point(
            points in proptest::collection::vec([coordinate(), coordinate(), coordinate()], 0..23),
            before in 0usize..3,
            after in prop_oneof![Just(0usize), Just(1), Just(2), Just(5)],
        ) {
            // Steps 12, 16 and 32 go four points at a time, the others point by point.
            let (x_at, point_step) = (before * 4, before * 4 + 12 + after * 4);
            let mut row = Vec::new();
            let mut expected = XyzBounds::default();
            for position in &points {
                row.extend(std::iter::repeat_n(0xAB, x_at));
                for value in position {
                    row.extend(value.to_le_bytes());
                }
                row.extend(std::iter::repeat_n(0xCD, after * 4));
                expected.add(*position);
            }
            let mut counted = XyzBounds::default();
            counted.add_row(&row, point_step, x_at);
            prop_assert_eq!(counted.finite, expected.finite);
            prop_assert_eq!(counted.bounds(), expected.bounds());
        }
    }
}
