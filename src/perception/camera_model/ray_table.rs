//! A camera's ray table: every pixel's ray worked out once per camera_info and checked by
//! projecting it back, kept as two contiguous arrays (the rays' `x` and `y`) so a frame's
//! deprojection reads them in a loop the compiler vectorizes.

use super::{CameraModel, CameraModelError, INVERSION_TOLERANCE_PX};

/// Every pixel's ray of one camera, worked out once and reused for every frame: row-major,
/// the rays' `x` in one array and their `y` in another (NaN in both where a pixel has no
/// ray).
#[derive(Clone, Debug, PartialEq)]
pub struct RayTable {
    pub width: u32,
    pub height: u32,
    pub x: Vec<f32>,
    pub y: Vec<f32>,
}

impl RayTable {
    /// The rays of every pixel of `model`'s image, each checked: projected back it must land
    /// within [`INVERSION_TOLERANCE_PX`] of its pixel, else the model is refused, naming the
    /// worst pixel.
    pub fn new(model: &CameraModel) -> Result<RayTable, CameraModelError> {
        let (width, height) = (model.pinhole.width, model.pinhole.height);
        let pixels = width as usize * height as usize;
        let (mut x, mut y) = (Vec::with_capacity(pixels), Vec::with_capacity(pixels));
        let mut push_ray = |ray: [f32; 2]| {
            x.push(ray[0]);
            y.push(ray[1]);
        };
        let mut worst: Option<(u32, u32, f64)> = None;
        for v in 0..height {
            for u in 0..width {
                let pixel = [f64::from(u), f64::from(v)];
                if model.beyond_view(pixel) {
                    // A fisheye's corners past its image circle: no ray, no point.
                    push_ray([f32::NAN, f32::NAN]);
                    continue;
                }
                let error_px = match model.ray(pixel) {
                    // A ray on a folded branch of the model (where the distortion turns
                    // back) reprojects well but is not what the lens saw.
                    Some(ray) if !model.unfolded_at(ray) => {
                        push_ray([f32::NAN, f32::NAN]);
                        f64::INFINITY
                    }
                    Some(ray) => {
                        push_ray([ray[0] as f32, ray[1] as f32]);
                        match model.project([ray[0], ray[1], 1.0]) {
                            Some(back) => (back[0] - pixel[0]).hypot(back[1] - pixel[1]),
                            None => f64::INFINITY,
                        }
                    }
                    None => {
                        push_ray([f32::NAN, f32::NAN]);
                        f64::INFINITY
                    }
                };
                let error_px = if error_px.is_nan() {
                    f64::INFINITY
                } else {
                    error_px
                };
                if worst.is_none_or(|(_, _, e)| error_px > e) {
                    worst = Some((u, v, error_px));
                }
            }
        }
        if let Some((u, v, error_px)) = worst
            && error_px > INVERSION_TOLERANCE_PX
        {
            return Err(CameraModelError::NotInvertible {
                name: model.distortion.name().to_owned(),
                u,
                v,
                error_px,
            });
        }
        Ok(RayTable {
            width,
            height,
            x,
            y,
        })
    }

    /// The ray of pixel `(u, v)`.
    pub fn ray(&self, u: u32, v: u32) -> Option<[f32; 2]> {
        if u >= self.width || v >= self.height {
            return None;
        }
        let at = v as usize * self.width as usize + u as usize;
        Some([*self.x.get(at)?, *self.y.get(at)?])
    }

    /// How many pixels (and rays) the table has.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether the table has no pixels (never, for a table [`RayTable::new`] made).
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}
