//! A fast projection through a lens whose formula runs from the pixel to the ray (`Inverse
//! Brown Conrady`): projecting means solving that polynomial, so a table of its solutions on a
//! coarse grid of rays seeds one Newton step, and the step's answer is checked by the
//! formula itself; where the check fails the full iteration of [`CameraModel::distort`]
//! answers, so no point ever takes the table's word alone.

use super::{CameraModel, Distortion, brown_conrady};

/// Rays apart between the grid's nodes, in pixels of the camera's focal length.
const NODE_SPACING_PX: f64 = 8.0;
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
        Some(ProjectionSeeds {
            k,
            p,
            first_ray,
            nodes_per_ray: [1.0 / spacing[0], 1.0 / spacing[1]],
            columns,
            rows,
            nodes,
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
