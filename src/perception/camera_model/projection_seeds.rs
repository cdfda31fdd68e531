//! A fast projection through a lens whose formula runs from the pixel to the ray (`Inverse
//! Brown Conrady`): projecting means solving that polynomial, so a table of its solutions on a
//! grid of rays 2 pixels apart seeds the answer, and the formula itself checks it. In `f64`
//! (one ray at a time) the seed takes one Newton step first; in `f32` (four rays at a time)
//! the seed is taken when it passes the check, as it does but near a few table nodes, and
//! else takes one secant step. Where the check still fails the full iteration of
//! [`CameraModel::distort`] answers, so no point ever takes the table's word alone.

use super::{CameraModel, Distortion, brown_conrady};
use wide::{CmpGe, CmpLt, f32x4};

/// Rays apart between the grid's nodes, in pixels of the camera's focal length: close enough
/// that a seed blended from four nodes passes the check for nearly every ray (measured: all
/// but 96 of 361,813 for the wider camera of `benches/camera.rs`). A 1280 x 720 camera's table
/// is then about 240,000 nodes of 48 bytes (the `f64` node and its `f32` cell).
const NODE_SPACING_PX: f64 = 2.0;
/// The most nodes a grid has along one axis (a lens whose rays spread far gets coarser nodes,
/// never a larger table).
const MOST_NODES_PER_AXIS: usize = 1024;
/// How close (in normalized image units) the formula must bring the answer back to the ray:
/// about 1e-7 pixels, far below what can move a point to its neighbour pixel.
const ACCEPTED_RESIDUAL: f64 = 1e-10;

/// The distorted normalized points of a grid of rays covering every ray the camera's image
/// (and a margin of pixels around it) sees, for one Inverse Brown Conrady lens.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectionSeeds {
    k: [f64; 3],
    p: [f64; 2],
    /// The ray of node (0, 0).
    first_ray: [f64; 2],
    /// Nodes per unit of ray, along x and y.
    nodes_per_ray: [f64; 2],
    columns: usize,
    rows: usize,
    /// Each node's distorted normalized point, row-major; NaN where the iteration failed.
    nodes: Vec<[f64; 2]>,
    /// The same table for four rays at a time, in `f32`.
    pub lanes: LaneSeeds,
}

/// A [`ProjectionSeeds`] in `f32`, for four rays at a time. Each cell between four nodes is
/// one record, so a ray's seed takes one read: the bilinear map of the cell (per axis, the
/// top-left node and the three differences that blend it), whose slope also serves as the
/// inverse Jacobian of one secant step. The step's answer is checked by the formula itself,
/// as in [`ProjectionSeeds::distorted`].
#[derive(Clone, Debug, PartialEq)]
pub struct LaneSeeds {
    k: [f32; 3],
    p: [f32; 2],
    first_ray: [f32; 2],
    nodes_per_ray: [f32; 2],
    /// The last column and row numbers a cell can start at, and cells per row.
    last_column: f32,
    last_row: f32,
    cells_per_row: usize,
    /// Per cell, row-major: `[x0, x along, x down, x across; y0, y along, y down, y across]`,
    /// where the seed at `(a, b)` within the cell is `x0 + along a + down b + across a b`.
    cells: Vec<[[f32; 4]; 2]>,
    /// How close the formula must bring an answer back to its ray (normalized units): 2.5e-4
    /// pixel of the camera's longer focal length, but never below [`RESIDUAL_FLOOR`] (a few
    /// times `f32`'s rounding of the formula), far below what moves a point to its neighbour
    /// pixel.
    accepted_residual: f32,
}

impl LaneSeeds {
    /// The cells of a table of `columns` x `rows` `nodes` (row-major).
    fn new(
        seeds: (&[f64; 3], &[f64; 2], [f64; 2], [f64; 2]),
        (columns, rows): (usize, usize),
        nodes: &[[f64; 2]],
        longer_focal_length: f64,
    ) -> LaneSeeds {
        let (k, p, first_ray, nodes_per_ray) = seeds;
        let node = |column: usize, row: usize| {
            nodes
                .get(row * columns + column)
                .copied()
                .unwrap_or([f64::NAN; 2])
        };
        let mut cells = Vec::with_capacity((columns - 1) * (rows - 1));
        for row in 0..rows - 1 {
            for column in 0..columns - 1 {
                let (top_left, top_right) = (node(column, row), node(column + 1, row));
                let (bottom_left, bottom_right) =
                    (node(column, row + 1), node(column + 1, row + 1));
                let axis = |a: usize| {
                    [
                        top_left[a],
                        top_right[a] - top_left[a],
                        bottom_left[a] - top_left[a],
                        bottom_right[a] - bottom_left[a] - top_right[a] + top_left[a],
                    ]
                };
                let ([x0, x1, x2, x3], [y0, y1, y2, y3]) = (axis(0), axis(1));
                cells.push([[x0, x1, x2, x3], [y0, y1, y2, y3]].map(|half| half.map(|c| c as f32)));
            }
        }
        LaneSeeds {
            k: k.map(|c| c as f32),
            p: p.map(|c| c as f32),
            first_ray: first_ray.map(|c| c as f32),
            nodes_per_ray: nodes_per_ray.map(|c| c as f32),
            last_column: (columns - 1) as f32,
            last_row: (rows - 1) as f32,
            cells_per_row: columns - 1,
            cells,
            accepted_residual: (2.5e-4 / longer_focal_length).max(RESIDUAL_FLOOR) as f32,
        }
    }
}

/// The Inverse Brown Conrady formula (radial k1 k2 k3, tangential p1 p2) at the distorted
/// normalized point `(x, y)`: the ray, and the formula's Jacobian (symmetric: `[d_ray_x/dx,
/// d_ray_x/dy = d_ray_y/dx, d_ray_y/dy]`).
fn ray_and_slope(k: &[f64; 3], p: &[f64; 2], [x, y]: [f64; 2]) -> ([f64; 2], [f64; 3]) {
    let r2 = x * x + y * y;
    let radial = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[2]));
    let radial_slope = k[0] + r2 * (2.0 * k[1] + 3.0 * r2 * k[2]);
    let ray = [
        x * radial + 2.0 * p[0] * x * y + p[1] * (r2 + 2.0 * x * x),
        y * radial + p[0] * (r2 + 2.0 * y * y) + 2.0 * p[1] * x * y,
    ];
    let cross = 2.0 * x * y * radial_slope + 2.0 * p[0] * x + 2.0 * p[1] * y;
    let slope = [
        radial + 2.0 * x * x * radial_slope + 2.0 * p[0] * y + 6.0 * p[1] * x,
        cross,
        radial + 2.0 * y * y * radial_slope + 6.0 * p[0] * y + 2.0 * p[1] * x,
    ];
    (ray, slope)
}

/// What [`ProjectionSeeds::distorted`] found for a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Seeded {
    /// The distorted normalized point, checked.
    Point([f64; 2]),
    /// The ray lies past every ray the image and its margin see: its pixel is outside.
    Outside,
    /// The table cannot answer: ask [`CameraModel::distort`].
    Unknown,
}

impl ProjectionSeeds {
    /// The table of `model`, when it is an Inverse Brown Conrady lens (`None` for any other).
    pub fn new(model: &CameraModel) -> Option<ProjectionSeeds> {
        let Distortion::InverseBrownConrady { k, p } = model.distortion else {
            return None;
        };
        let pinhole = model.pinhole;
        let (width, height) = (i64::from(pinhole.width), i64::from(pinhole.height));
        // Every ray of the pixels from -1 to the size (a pixel's neighbourhood of half a
        // pixel, and a margin) bounds what the image sees; widened by the largest step
        // between neighbours, for the rays between the samples.
        let ray_at = |u: i64, v: i64| {
            brown_conrady(
                &k,
                &p,
                [
                    (u as f64 - pinhole.cx) / pinhole.fx,
                    (v as f64 - pinhole.cy) / pinhole.fy,
                ],
            )
        };
        let (mut low, mut high) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut widest_step = 0.0f64;
        for v in -1..=height {
            let mut previous = ray_at(-1, v);
            for u in -1..=width {
                let ray = ray_at(u, v);
                let below = ray_at(u, v + 1);
                for axis in 0..2 {
                    low[axis] = low[axis].min(ray[axis]);
                    high[axis] = high[axis].max(ray[axis]);
                    widest_step = widest_step
                        .max((ray[axis] - previous[axis]).abs())
                        .max((below[axis] - ray[axis]).abs());
                }
                previous = ray;
            }
        }
        if !(low.iter().chain(&high).all(|c| c.is_finite()) && widest_step.is_finite()) {
            return None;
        }
        let margin = 2.0 * widest_step;
        let first_ray = [low[0] - margin, low[1] - margin];
        let extent = [
            high[0] + margin - first_ray[0],
            high[1] + margin - first_ray[1],
        ];
        let spacing = [
            (NODE_SPACING_PX / pinhole.fx).max(extent[0] / (MOST_NODES_PER_AXIS - 2) as f64),
            (NODE_SPACING_PX / pinhole.fy).max(extent[1] / (MOST_NODES_PER_AXIS - 2) as f64),
        ];
        let columns = (extent[0] / spacing[0]).ceil() as usize + 2;
        let rows = (extent[1] / spacing[1]).ceil() as usize + 2;
        let mut nodes = Vec::with_capacity(columns * rows);
        for row in 0..rows {
            for column in 0..columns {
                let ray = [
                    first_ray[0] + column as f64 * spacing[0],
                    first_ray[1] + row as f64 * spacing[1],
                ];
                nodes.push(model.distort(ray).unwrap_or([f64::NAN; 2]));
            }
        }
        let nodes_per_ray = [1.0 / spacing[0], 1.0 / spacing[1]];
        let lanes = LaneSeeds::new(
            (&k, &p, first_ray, nodes_per_ray),
            (columns, rows),
            &nodes,
            pinhole.fx.max(pinhole.fy),
        );
        Some(ProjectionSeeds {
            k,
            p,
            first_ray,
            nodes_per_ray,
            columns,
            rows,
            nodes,
            lanes,
        })
    }

    /// The distorted normalized point whose ray is `ray`: seeded by the table, one Newton
    /// step, then checked.
    #[inline]
    pub fn distorted(&self, ray: [f64; 2]) -> Seeded {
        let at_x = (ray[0] - self.first_ray[0]) * self.nodes_per_ray[0];
        let at_y = (ray[1] - self.first_ray[1]) * self.nodes_per_ray[1];
        if !(at_x >= 0.0
            && at_y >= 0.0
            && at_x < (self.columns - 1) as f64
            && at_y < (self.rows - 1) as f64)
        {
            return if ray[0].is_finite() && ray[1].is_finite() {
                Seeded::Outside
            } else {
                Seeded::Unknown
            };
        }
        let (column, row) = (at_x as usize, at_y as usize);
        let (along_x, along_y) = (at_x - column as f64, at_y - row as f64);
        let at = row * self.columns + column;
        let (Some(&top_left), Some(&top_right), Some(&bottom_left), Some(&bottom_right)) = (
            self.nodes.get(at),
            self.nodes.get(at + 1),
            self.nodes.get(at + self.columns),
            self.nodes.get(at + self.columns + 1),
        ) else {
            return Seeded::Unknown;
        };
        let blend = |axis: usize| {
            let top = top_left[axis] + (top_right[axis] - top_left[axis]) * along_x;
            let bottom = bottom_left[axis] + (bottom_right[axis] - bottom_left[axis]) * along_x;
            top + (bottom - top) * along_y
        };
        let seed = [blend(0), blend(1)];
        let (value, [a, b, d]) = ray_and_slope(&self.k, &self.p, seed);
        let residual = [value[0] - ray[0], value[1] - ray[1]];
        let determinant = a * d - b * b;
        let point = [
            seed[0] - (d * residual[0] - b * residual[1]) / determinant,
            seed[1] - (a * residual[1] - b * residual[0]) / determinant,
        ];
        let back = brown_conrady(&self.k, &self.p, point);
        // NaN (a node the iteration missed, a flat Jacobian) fails this too.
        if (back[0] - ray[0]).abs() < ACCEPTED_RESIDUAL
            && (back[1] - ray[1]).abs() < ACCEPTED_RESIDUAL
        {
            Seeded::Point(point)
        } else {
            Seeded::Unknown
        }
    }

    /// How many nodes the table has.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the table has no nodes (never, for a table [`ProjectionSeeds::new`] made).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}

/// The least residual [`LaneSeeds`] asks for: about three times `f32`'s rounding of the
/// formula near the image's corners (1e-7 at rays of length 0.7). A long focal length's
/// 2.5e-4 pixel would ask for less (1.8e-7 at 1400 pixels) and send rays to `f64` on
/// rounding alone; at 2500 pixels the floor is 5e-4 pixel.
const RESIDUAL_FLOOR: f64 = 2e-7;

/// The record of a cell the table does not have.
const NO_RECORD: [[f32; 4]; 2] = [[f32::NAN; 4]; 2];

/// The Inverse Brown Conrady formula for four distorted normalized points in `f32`: their
/// rays.
#[inline(always)]
fn rays_of(k: &[f32x4; 3], p: &[f32x4; 2], x: f32x4, y: f32x4) -> [f32x4; 2] {
    let r2 = x * x + y * y;
    let radial = f32x4::ONE + r2 * (k[0] + r2 * (k[1] + r2 * k[2]));
    let two_x = x + x;
    let two_xy = two_x * y;
    [
        x * radial + p[0] * two_xy + p[1] * (r2 + two_x * x),
        y * radial + p[0] * (r2 + (y + y) * y) + p[1] * two_xy,
    ]
}

impl LaneSeeds {
    /// [`ProjectionSeeds::distorted`] for the four rays `(x, y)`, in `f32`: each one's
    /// distorted normalized point (NaN where its pixel is outside), and all ones in the lanes
    /// whose answer failed its check, which are to be solved alone.
    #[inline(always)]
    pub fn distorted(&self, x: f32x4, y: f32x4) -> (f32x4, f32x4, f32x4) {
        let per_ray = self.nodes_per_ray.map(f32x4::splat);
        let at_x = (x - f32x4::splat(self.first_ray[0])) * per_ray[0];
        let at_y = (y - f32x4::splat(self.first_ray[1])) * per_ray[1];
        // NaN fails every comparison: a lane without a ray is outside.
        let in_table = at_x.cmp_ge(f32x4::ZERO)
            & at_y.cmp_ge(f32x4::ZERO)
            & at_x.cmp_lt(f32x4::splat(self.last_column))
            & at_y.cmp_lt(f32x4::splat(self.last_row));
        let nan = f32x4::splat(f32::NAN);
        if !in_table.any() {
            // Common: a depth camera sees wider than the colour one.
            return (nan, nan, f32x4::ZERO);
        }
        // Outside lanes read cell (0, 0); their answer is dropped.
        let at_x = in_table.blend(at_x, f32x4::ZERO);
        let at_y = in_table.blend(at_y, f32x4::ZERO);
        let column = f32x4::from_i32x4(at_x.fast_trunc_int());
        let row = f32x4::from_i32x4(at_y.fast_trunc_int());
        let (a, b) = (at_x - column, at_y - row);
        // Below 2^20 cells, a cell's number is exact in f32.
        let cell = (row * f32x4::splat(self.cells_per_row as f32) + column).fast_trunc_int();
        let [first, second, third, fourth] = cell.to_array();
        let record = |cell: i32| (self.cells.get(cell as usize).copied()).unwrap_or(NO_RECORD);
        let (first, second, third, fourth) =
            (record(first), record(second), record(third), record(fourth));
        let [x0, x_along, x_down, x_across] = f32x4::transpose([
            f32x4::from(first[0]),
            f32x4::from(second[0]),
            f32x4::from(third[0]),
            f32x4::from(fourth[0]),
        ]);
        let [y0, y_along, y_down, y_across] = f32x4::transpose([
            f32x4::from(first[1]),
            f32x4::from(second[1]),
            f32x4::from(third[1]),
            f32x4::from(fourth[1]),
        ]);
        let seed_x = x0 + x_along * a + (x_down + x_across * a) * b;
        let seed_y = y0 + y_along * a + (y_down + y_across * a) * b;
        // The seed map's slope (per unit of ray) stands for the inverse of the formula's.
        let slope = [
            [
                (x_along + x_across * b) * per_ray[0],
                (x_down + x_across * a) * per_ray[1],
            ],
            [
                (y_along + y_across * b) * per_ray[0],
                (y_down + y_across * a) * per_ray[1],
            ],
        ];
        let k = self.k.map(f32x4::splat);
        let p = self.p.map(f32x4::splat);
        let [ray_x, ray_y] = rays_of(&k, &p, seed_x, seed_y);
        let residual = [ray_x - x, ray_y - y];
        // NaN (a node the iteration missed) fails every check.
        let accepted = f32x4::splat(self.accepted_residual);
        let seed_solved =
            in_table & residual[0].abs().cmp_lt(accepted) & residual[1].abs().cmp_lt(accepted);
        if (in_table & !seed_solved).none() {
            // Common: the seed itself passes the check.
            return (
                seed_solved.blend(seed_x, nan),
                seed_solved.blend(seed_y, nan),
                f32x4::ZERO,
            );
        }
        let point_x = seed_x - (slope[0][0] * residual[0] + slope[0][1] * residual[1]);
        let point_y = seed_y - (slope[1][0] * residual[0] + slope[1][1] * residual[1]);
        let [back_x, back_y] = rays_of(&k, &p, point_x, point_y);
        let step_solved =
            in_table & (back_x - x).abs().cmp_lt(accepted) & (back_y - y).abs().cmp_lt(accepted);
        let (point_x, point_y) = (
            seed_solved.blend(seed_x, point_x),
            seed_solved.blend(seed_y, point_y),
        );
        let solved = seed_solved | step_solved;
        (
            solved.blend(point_x, nan),
            solved.blend(point_y, nan),
            in_table & !solved,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seeds() -> ProjectionSeeds {
        let k = [300.0, 0.0, 159.3, 0.0, 301.0, 119.6, 0.0, 0.0, 1.0];
        let d = [-0.055, 0.065, -0.0009, 0.0004, -0.021];
        let model = CameraModel::from_camera_info("Inverse Brown Conrady", &d, &k, 320, 240)
            .expect("model");
        ProjectionSeeds::new(&model).expect("an Inverse Brown Conrady table")
    }

    /// The cell a ray falls in.
    fn cell_of(lanes: &LaneSeeds, ray: [f32; 2]) -> usize {
        let at_x = (ray[0] - lanes.first_ray[0]) * lanes.nodes_per_ray[0];
        let at_y = (ray[1] - lanes.first_ray[1]) * lanes.nodes_per_ray[1];
        at_y as usize * lanes.cells_per_row + at_x as usize
    }

    fn four(ray: [f32; 2]) -> (f32x4, f32x4) {
        (f32x4::splat(ray[0]), f32x4::splat(ray[1]))
    }

    /// The four-ray answer is the one-ray answer in `f64`, to `f32`'s precision, whether the
    /// seed passes, a secant step mends a worse seed, or the lane is left to be solved alone.
    #[test]
    fn each_way_through_the_lanes_answers_as_the_f64_table() {
        let mut seeds = seeds();
        let ray = [0.21f32, -0.17];
        let Seeded::Point(expected) = seeds.distorted(ray.map(f64::from)) else {
            panic!("the f64 table solves a ray in the image");
        };
        let close = |x: f32x4, y: f32x4| {
            let (x, y) = (x.to_array(), y.to_array());
            (0..4).all(|lane| {
                (f64::from(x[lane]) - expected[0]).abs() < 1e-6
                    && (f64::from(y[lane]) - expected[1]).abs() < 1e-6
            })
        };
        // 1. The seed passes as it is.
        let (x, y, unsolved) = seeds.lanes.distorted(four(ray).0, four(ray).1);
        assert!(close(x, y) && unsolved.none());
        // 2. A cell 0.2 pixel off fails the seed's check; one secant step mends it.
        let cell = cell_of(&seeds.lanes, ray);
        seeds.lanes.cells[cell][0][0] += 0.2 / 300.0;
        let (x, y, unsolved) = seeds.lanes.distorted(four(ray).0, four(ray).1);
        assert!(close(x, y) && unsolved.none());
        // 3. A cell lost (NaN) leaves the lanes to be solved alone, with no answer of theirs.
        seeds.lanes.cells[cell] = NO_RECORD;
        let (x, y, unsolved) = seeds.lanes.distorted(four(ray).0, four(ray).1);
        assert!(unsolved.all());
        assert!(x.is_nan().all() && y.is_nan().all());
        // 4. A ray far past the table has no pixel and nothing to solve.
        let (x, _, unsolved) = seeds
            .lanes
            .distorted(four([9.0, 9.0]).0, four([9.0, 9.0]).1);
        assert!(x.is_nan().all() && unsolved.none());
    }
}
