//! The projection loops of colour registration: a colour camera's lens applied to the points
//! of a depth cloud four at a time in `f32` (`wide`'s SSE2 lanes), and one at a time in `f64`
//! for the points the lanes leave and the lenses they do not take.

use super::deproject::ColourImage;
use super::registration::{ColourCamera, NO_COLOUR};
use crate::model::Cloud;
use wide::{CmpGe, CmpGt, CmpLt, f32x4, i32x4};

/// The tangential shift of the camera model's `radial_tangential`, in `f32`.
#[inline(always)]
pub(super) fn tangential_f32(p: &[f32x4; 2], x: f32x4, y: f32x4, r2: f32x4) -> (f32x4, f32x4) {
    let two_xy = (x + x) * y;
    (
        p[0] * two_xy + p[1] * (r2 + (x + x) * x),
        p[0] * (r2 + (y + y) * y) + p[1] * two_xy,
    )
}

/// Points worked at once by [`colour_in_lanes`]: one SSE2 register of `f32`.
const LANES: usize = 4;

/// A pixel number that says: this point's projection is to be solved alone, in `f64`.
const UNSOLVED: i32 = -2;

/// The colour camera as the `f32` loop reads it, each number in every lane.
#[derive(Clone, Copy)]
struct LaneCamera {
    /// `colour_from_depth`'s rotation, row-major, and its translation.
    r: [[f32x4; 3]; 3],
    t: [f32x4; 3],
    fx: f32x4,
    fy: f32x4,
    cx: f32x4,
    cy: f32x4,
    /// The pixels u and v that round into the image: -1/2 <= u < width - 1/2.
    lowest: f32x4,
    past_column: f32x4,
    past_row: f32x4,
    row_length: f32x4,
}

impl LaneCamera {
    /// The loop's copy of `colour`, or `None` when its image has too many pixels for their
    /// numbers to be exact in `f32` (never an image pushdrag decodes).
    fn new(colour: &ColourCamera<'_>) -> Option<LaneCamera> {
        let image = colour.image;
        let pixels = u64::from(image.width) * u64::from(image.height);
        if pixels >= 1 << 23 || image.rgb.len() as u64 != pixels {
            return None;
        }
        let rotation = colour.colour_from_depth.rotation.to_rotation_matrix();
        let m = rotation.matrix();
        let v = colour.colour_from_depth.translation.vector;
        let pinhole = colour.lens.model.pinhole;
        let lanes = |number: f64| f32x4::splat(number as f32);
        Some(LaneCamera {
            r: [0, 1, 2].map(|row| [0, 1, 2].map(|column| lanes(m[(row, column)]))),
            t: [lanes(v.x), lanes(v.y), lanes(v.z)],
            fx: lanes(pinhole.fx),
            fy: lanes(pinhole.fy),
            cx: lanes(pinhole.cx),
            cy: lanes(pinhole.cy),
            lowest: lanes(-0.5),
            past_column: lanes(f64::from(image.width) - 0.5),
            past_row: lanes(f64::from(image.height) - 0.5),
            row_length: lanes(f64::from(image.width)),
        })
    }

    /// The number of the pixel each of `points` lands on (the nearest one), -1 for none.
    #[inline(always)]
    fn pixels(
        &self,
        points: &[[f32; 3]; LANES],
        distort: &impl Fn(f32x4, f32x4) -> (f32x4, f32x4, f32x4),
    ) -> [i32; LANES] {
        let [p0, p1, p2, p3] = points;
        let coordinate = |axis: usize| f32x4::from([p0[axis], p1[axis], p2[axis], p3[axis]]);
        let (x, y, z) = (coordinate(0), coordinate(1), coordinate(2));
        let (r, t) = (&self.r, &self.t);
        let x_in_colour = r[0][0] * x + r[0][1] * y + r[0][2] * z + t[0];
        let y_in_colour = r[1][0] * x + r[1][1] * y + r[1][2] * z + t[1];
        let z_in_colour = r[2][0] * x + r[2][1] * y + r[2][2] * z + t[2];
        let inverse_z = f32x4::ONE / z_in_colour;
        let (xd, yd, unsolved) = distort(x_in_colour * inverse_z, y_in_colour * inverse_z);
        let (u, v) = (self.fx * xd + self.cx, self.fy * yd + self.cy);
        // NaN fails every comparison; behind the camera is no pixel either.
        let inside = z_in_colour.cmp_gt(f32x4::ZERO)
            & u.cmp_ge(self.lowest)
            & v.cmp_ge(self.lowest)
            & u.cmp_lt(self.past_column)
            & v.cmp_lt(self.past_row);
        // Inside, the nearest column and row (a tie, 1e-7 of all points, goes to the even
        // one), and the pixel's number, exact in f32 below 2^24.
        let column = f32x4::from_i32x4(u.fast_round_int());
        let row = f32x4::from_i32x4(v.fast_round_int());
        let number = (row * self.row_length + column).fast_round_int();
        // All ones where inside: the number there, -1 elsewhere, and [`UNSOLVED`] where the
        // point is to be solved alone.
        let inside: i32x4 = bytemuck::cast(inside);
        let unsolved: i32x4 = bytemuck::cast(unsolved & z_in_colour.cmp_gt(f32x4::ZERO));
        unsolved
            .blend(i32x4::splat(UNSOLVED), number | !inside)
            .to_array()
    }
}

/// [`register_colours`](super::registration::register_colours) through `distort`, the colour lens's map from a ray to its distorted
/// normalized point (and which lanes it could not solve), in `f32` and [`LANES`] points at a
/// time; through `exact`, in `f64`, for the points it could not solve and for an image too
/// large for the loop.
pub(super) fn colour_in_lanes(
    cloud_in_depth: &Cloud,
    colour: &ColourCamera<'_>,
    distort: impl Fn(f32x4, f32x4) -> (f32x4, f32x4, f32x4),
    exact: impl Fn([f64; 2]) -> [f64; 2],
) -> (Vec<[u8; 3]>, usize) {
    let alone = PointCamera::new(colour);
    let Some(camera) = LaneCamera::new(colour) else {
        return colour_through(cloud_in_depth, &alone, exact);
    };
    let rgb = &colour.image.rgb;
    let positions = &cloud_in_depth.positions;
    let mut colours = vec![NO_COLOUR; positions.len()];
    let mut seen = 0usize;
    let alone_exact = &|point: &[f32; 3]| alone.colour_of(point, &exact);
    let mut chunks = positions.chunks_exact(LANES);
    let mut out_chunks = colours.chunks_exact_mut(LANES);
    for (chunk, out) in (&mut chunks).zip(&mut out_chunks) {
        if let Ok(points) = <&[[f32; 3]; LANES]>::try_from(chunk) {
            seen += gather(
                chunk,
                &camera.pixels(points, &distort),
                out,
                rgb,
                alone_exact,
            );
        }
    }
    let rest = chunks.remainder();
    let mut points = [[f32::NAN; 3]; LANES];
    points[..rest.len()].copy_from_slice(rest);
    seen += gather(
        rest,
        &camera.pixels(&points, &distort)[..rest.len()],
        out_chunks.into_remainder(),
        rgb,
        alone_exact,
    );
    (colours, seen)
}

/// Colours `out` from the pixels `pixels` its `points` land on, through `alone` for those to
/// be solved alone; returns how many have a colour.
#[inline(always)]
fn gather(
    points: &[[f32; 3]],
    pixels: &[i32],
    out: &mut [[u8; 3]],
    rgb: &[[u8; 3]],
    alone: &dyn Fn(&[f32; 3]) -> Option<[u8; 3]>,
) -> usize {
    let mut seen = 0;
    for ((colour, &pixel), point) in out.iter_mut().zip(pixels).zip(points) {
        let found = match usize::try_from(pixel) {
            Ok(at) => rgb.get(at).copied(),
            Err(_) if pixel == UNSOLVED => alone(point),
            Err(_) => None,
        };
        if let Some(found) = found {
            *colour = found;
            seen += 1;
        }
    }
    seen
}

/// The colour camera as a point is projected alone, in `f64`.
pub(super) struct PointCamera<'a> {
    image: &'a ColourImage,
    /// `colour_from_depth`'s rotation, row-major, and its translation.
    r: [[f64; 3]; 3],
    t: [f64; 3],
    fx: f64,
    fy: f64,
    /// The centre plus one half: the nearest pixel to u is floor(u + 1/2).
    cx: f64,
    cy: f64,
}

impl PointCamera<'_> {
    pub(super) fn new<'a>(colour: &ColourCamera<'a>) -> PointCamera<'a> {
        let rotation = colour.colour_from_depth.rotation.to_rotation_matrix();
        let m = rotation.matrix();
        let v = colour.colour_from_depth.translation.vector;
        let pinhole = colour.lens.model.pinhole;
        PointCamera {
            image: colour.image,
            r: [0, 1, 2].map(|row| [0, 1, 2].map(|column| m[(row, column)])),
            t: [v.x, v.y, v.z],
            fx: pinhole.fx,
            fy: pinhole.fy,
            cx: pinhole.cx + 0.5,
            cy: pinhole.cy + 0.5,
        }
    }

    /// The colour of `point` through `distort`: `None` outside the image, behind the camera
    /// or without depth.
    #[inline]
    fn colour_of(
        &self,
        point: &[f32; 3],
        distort: &impl Fn([f64; 2]) -> [f64; 2],
    ) -> Option<[u8; 3]> {
        let [x, y, z] = point.map(f64::from);
        let (r, t) = (&self.r, &self.t);
        let in_colour = [
            r[0][0] * x + r[0][1] * y + r[0][2] * z + t[0],
            r[1][0] * x + r[1][1] * y + r[1][2] * z + t[1],
            r[2][0] * x + r[2][1] * y + r[2][2] * z + t[2],
        ];
        // Behind the camera, or no depth (NaN): a NaN ray, which lands on no pixel.
        let inverse_z = if in_colour[2] > 0.0 {
            1.0 / in_colour[2]
        } else {
            f64::NAN
        };
        let [xd, yd] = distort([in_colour[0] * inverse_z, in_colour[1] * inverse_z]);
        let (column, row) = (self.fx * xd + self.cx, self.fy * yd + self.cy);
        // NaN fails every comparison; past the checks, truncation is the floor.
        let (width, height) = (f64::from(self.image.width), f64::from(self.image.height));
        if column >= 0.0 && row >= 0.0 && column < width && row < height {
            let at = row as usize * self.image.width as usize + column as usize;
            return self.image.rgb.get(at).copied();
        }
        None
    }
}

/// [`register_colours`](super::registration::register_colours) through `distort`, the colour lens's map from a ray to its distorted
/// normalized point, point by point in `f64`.
pub(super) fn colour_through(
    cloud_in_depth: &Cloud,
    camera: &PointCamera<'_>,
    distort: impl Fn([f64; 2]) -> [f64; 2],
) -> (Vec<[u8; 3]>, usize) {
    let mut seen = 0usize;
    let colours = (cloud_in_depth.positions.iter())
        .map(|point| {
            camera.colour_of(point, &distort).map_or(NO_COLOUR, |rgb| {
                seen += 1;
                rgb
            })
        })
        .collect();
    (colours, seen)
}
