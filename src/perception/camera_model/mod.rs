//! Camera models: how a camera maps a point in its optical frame (x right, y down, z forward)
//! to a pixel, and a pixel back to its ray. A ray is the undistorted normalized point
//! `(x, y)`: depth `z` along the optical axis puts the point at `(x z, y z, z)`.
//!
//! The models are those `sensor_msgs/CameraInfo` names: `plumb_bob` (k1 k2 p1 p2 k3) and
//! `rational_polynomial` (k1 k2 p1 p2 k3 k4 k5 k6) as OpenCV defines them, `equidistant`
//! (k1..k4, OpenCV's fisheye, Kannala-Brandt), and librealsense's names: `Brown Conrady` is
//! plumb_bob, `Inverse Brown Conrady` has the same formula applied the other way (from the
//! distorted pixel to the ray, as early librealsense deprojects it). A pixel's ray is found by
//! iteration where the formula runs from ray to pixel, as `cv::undistortPoints` does, then
//! refined by Newton steps; [`RayTable`] does that once per camera and checks every pixel.

mod projection_seeds;
mod ray_table;

use super::deproject::Intrinsics;
pub use projection_seeds::{ProjectionSeeds, Seeded};
pub use ray_table::RayTable;
use thiserror::Error;

/// A lens's distortion, with its coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distortion {
    /// A pinhole: no coefficients, or all zero.
    None,
    /// OpenCV's radial-tangential model, from ray to pixel; `rational` adds the denominator
    /// `1 + k4 r^2 + k5 r^4 + k6 r^6`.
    RadialTangential {
        k: [f64; 6],
        p: [f64; 2],
        rational: bool,
    },
    /// OpenCV's fisheye model: `theta_d = theta (1 + k1 theta^2 + ... + k4 theta^8)`, seen
    /// up to `widest_theta` off the axis (90 degrees, or less where `theta_d` stops growing).
    Equidistant { k: [f64; 4], widest_theta: f64 },
    /// The radial-tangential formula (k1 k2 p1 p2 k3) from the distorted pixel to the ray.
    InverseBrownConrady { k: [f64; 3], p: [f64; 2] },
}

/// A camera: its pinhole intrinsics `K` (for images of `width` x `height`) and its lens's
/// distortion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraModel {
    pub pinhole: Intrinsics,
    pub distortion: Distortion,
}

/// Why a camera model cannot be used.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum CameraModelError {
    #[error("unknown distortion model `{name}` (known: {})", KNOWN_MODELS.join(", "))]
    UnknownModel { name: String },
    #[error("distortion model `{name}` takes {expected} coefficients, camera_info has {found}")]
    CoefficientCount {
        name: String,
        expected: &'static str,
        found: usize,
    },
    #[error("camera_info's intrinsics are not usable: {what}")]
    BadIntrinsics { what: String },
    #[error(
        "distortion model `{name}` cannot be inverted to sub-pixel accuracy over the image: at \
         pixel ({u}, {v}) the ray found reprojects {error_px:.3} px away"
    )]
    NotInvertible {
        name: String,
        u: u32,
        v: u32,
        error_px: f64,
    },
}

/// The model names `camera_info` may give.
pub const KNOWN_MODELS: [&str; 6] = [
    "plumb_bob",
    "rational_polynomial",
    "equidistant",
    "Brown Conrady",
    "Inverse Brown Conrady",
    "none",
];

/// How far (in pixels) a ray may reproject from its pixel.
pub const INVERSION_TOLERANCE_PX: f64 = 0.01;
/// The largest image a ray table is made for (as many pixels as an image decoder takes).
pub const MOST_PIXELS: u64 = 2048 * 1536;

/// `name`, lower case, spaces and dashes as underscores.
fn normalized(name: &str) -> String {
    name.trim().to_ascii_lowercase().replace([' ', '-'], "_")
}

impl Distortion {
    /// The distortion `camera_info` names `name` with coefficients `d`. An empty name with
    /// all-zero (or no) coefficients is a pinhole.
    pub fn from_camera_info(name: &str, d: &[f64]) -> Result<Distortion, CameraModelError> {
        let coefficient = |at: usize| d.get(at).copied().unwrap_or(0.0);
        let count_error = |expected: &'static str| CameraModelError::CoefficientCount {
            name: name.to_owned(),
            expected,
            found: d.len(),
        };
        if d.iter().any(|c| !c.is_finite()) {
            return Err(CameraModelError::BadIntrinsics {
                what: format!("distortion coefficients {d:?} are not all finite"),
            });
        }
        let all_zero = d.iter().all(|&c| c == 0.0);
        let distortion = match normalized(name).as_str() {
            "" | "none" if all_zero => Distortion::None,
            "" | "none" => return Err(CameraModelError::UnknownModel { name: name.into() }),
            "plumb_bob" | "brown_conrady" | "radtan" => {
                if !matches!(d.len(), 0 | 4 | 5) {
                    return Err(count_error("4 or 5"));
                }
                Distortion::RadialTangential {
                    k: [
                        coefficient(0),
                        coefficient(1),
                        coefficient(4),
                        0.0,
                        0.0,
                        0.0,
                    ],
                    p: [coefficient(2), coefficient(3)],
                    rational: false,
                }
            }
            "rational_polynomial" => {
                if !matches!(d.len(), 0 | 4 | 5 | 8) {
                    return Err(count_error("4, 5 or 8"));
                }
                Distortion::RadialTangential {
                    k: [
                        coefficient(0),
                        coefficient(1),
                        coefficient(4),
                        coefficient(5),
                        coefficient(6),
                        coefficient(7),
                    ],
                    p: [coefficient(2), coefficient(3)],
                    rational: true,
                }
            }
            "equidistant" | "fisheye" | "kannala_brandt" | "kannala_brandt4" => {
                if !matches!(d.len(), 0 | 4) {
                    return Err(count_error("4"));
                }
                let k = [
                    coefficient(0),
                    coefficient(1),
                    coefficient(2),
                    coefficient(3),
                ];
                Distortion::Equidistant {
                    k,
                    widest_theta: widest_theta(&k),
                }
            }
            "inverse_brown_conrady" => {
                if !matches!(d.len(), 0 | 4 | 5) {
                    return Err(count_error("4 or 5"));
                }
                Distortion::InverseBrownConrady {
                    k: [coefficient(0), coefficient(1), coefficient(4)],
                    p: [coefficient(2), coefficient(3)],
                }
            }
            _ => return Err(CameraModelError::UnknownModel { name: name.into() }),
        };
        // A model with all-zero coefficients is a pinhole (equidistant is not: its zero
        // coefficients still bend rays, theta against tan theta).
        Ok(match distortion {
            Distortion::RadialTangential { .. } | Distortion::InverseBrownConrady { .. }
                if all_zero =>
            {
                Distortion::None
            }
            other => other,
        })
    }

    /// The name used in messages.
    pub fn name(&self) -> &'static str {
        match self {
            Distortion::None => "none",
            Distortion::RadialTangential {
                rational: false, ..
            } => "plumb_bob",
            Distortion::RadialTangential { rational: true, .. } => "rational_polynomial",
            Distortion::Equidistant { .. } => "equidistant",
            Distortion::InverseBrownConrady { .. } => "Inverse Brown Conrady",
        }
    }
}

/// The radial-tangential formula of OpenCV: `(x, y)` to its distorted point, or `None` where
/// the rational denominator vanishes.
#[inline]
pub(crate) fn radial_tangential(k: &[f64; 6], p: &[f64; 2], [x, y]: [f64; 2]) -> Option<[f64; 2]> {
    let r2 = x * x + y * y;
    let (numerator, denominator) = radial_terms(k, r2);
    if denominator.abs() < 1e-12 {
        return None;
    }
    let radial = numerator / denominator;
    let [delta_x, delta_y] = tangential(p, [x, y], r2);
    Some([x * radial + delta_x, y * radial + delta_y])
}

/// The Brown-Conrady formula of OpenCV without the rational denominator (radial k1 k2 k3,
/// tangential p1 p2): `(x, y)` to its distorted point. The same as [`radial_tangential`] with
/// k4 = k5 = k6 = 0, to the last bit.
#[inline]
pub(crate) fn brown_conrady(k: &[f64; 3], p: &[f64; 2], [x, y]: [f64; 2]) -> [f64; 2] {
    let r2 = x * x + y * y;
    let radial = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[2]));
    let [delta_x, delta_y] = tangential(p, [x, y], r2);
    [x * radial + delta_x, y * radial + delta_y]
}

/// The radial factor's numerator `1 + k1 r^2 + k2 r^4 + k3 r^6` and denominator
/// `1 + k4 r^2 + k5 r^4 + k6 r^6` at `r2` = r^2.
#[inline]
fn radial_terms(k: &[f64; 6], r2: f64) -> (f64, f64) {
    (
        1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[2])),
        1.0 + r2 * (k[3] + r2 * (k[4] + r2 * k[5])),
    )
}

/// The tangential shift `(2 p1 x y + p2 (r^2 + 2 x^2), p1 (r^2 + 2 y^2) + 2 p2 x y)`.
#[inline]
fn tangential(p: &[f64; 2], [x, y]: [f64; 2], r2: f64) -> [f64; 2] {
    [
        2.0 * p[0] * x * y + p[1] * (r2 + 2.0 * x * x),
        p[0] * (r2 + 2.0 * y * y) + 2.0 * p[1] * x * y,
    ]
}

/// The fisheye formula: an undistorted normalized point to its distorted one (`None` past
/// 90 degrees off the axis, which this model cannot see).
fn equidistant(k: &[f64; 4], [x, y]: [f64; 2]) -> Option<[f64; 2]> {
    let r = (x * x + y * y).sqrt();
    if r < 1e-12 {
        return Some([x, y]);
    }
    let scale = fisheye_theta_d(k, r.atan()) / r;
    Some([x * scale, y * scale])
}

/// The fisheye model's `theta_d` of `theta`.
fn fisheye_theta_d(k: &[f64; 4], theta: f64) -> f64 {
    let theta2 = theta * theta;
    theta * (1.0 + theta2 * (k[0] + theta2 * (k[1] + theta2 * (k[2] + theta2 * k[3]))))
}

/// `d theta_d / d theta`.
fn fisheye_slope(k: &[f64; 4], theta: f64) -> f64 {
    let theta2 = theta * theta;
    1.0 + theta2
        * (3.0 * k[0] + theta2 * (5.0 * k[1] + theta2 * (7.0 * k[2] + 9.0 * theta2 * k[3])))
}

/// How far off the axis the fisheye model maps rays one to one: 90 degrees, or the first
/// angle where `theta_d` stops growing.
fn widest_theta(k: &[f64; 4]) -> f64 {
    const STEPS: u32 = 4096;
    let right_angle = std::f64::consts::FRAC_PI_2;
    (1..STEPS)
        .map(|step| right_angle * f64::from(step) / f64::from(STEPS))
        .find(|&theta| fisheye_slope(k, theta) <= 0.0)
        .unwrap_or(right_angle * (1.0 - 1.0 / f64::from(STEPS)))
}

/// Solves `forward(x) = target` for `x`, starting at `start`: a few Newton steps with a
/// numerical Jacobian, stopping once the residual is below 1e-12. `None` when the Jacobian
/// is singular or the forward map fails on the way.
fn newton(
    forward: impl Fn([f64; 2]) -> Option<[f64; 2]>,
    target: [f64; 2],
    start: [f64; 2],
) -> Option<[f64; 2]> {
    let mut point = start;
    for _ in 0..20 {
        let value = forward(point)?;
        let residual = [value[0] - target[0], value[1] - target[1]];
        if residual[0].abs() < 1e-12 && residual[1].abs() < 1e-12 {
            return Some(point);
        }
        let step = 1e-7;
        let along_x = forward([point[0] + step, point[1]])?;
        let along_y = forward([point[0], point[1] + step])?;
        let jacobian = [
            [
                (along_x[0] - value[0]) / step,
                (along_y[0] - value[0]) / step,
            ],
            [
                (along_x[1] - value[1]) / step,
                (along_y[1] - value[1]) / step,
            ],
        ];
        let determinant = jacobian[0][0] * jacobian[1][1] - jacobian[0][1] * jacobian[1][0];
        if determinant.abs() < 1e-15 || !determinant.is_finite() {
            return None;
        }
        point = [
            point[0] - (jacobian[1][1] * residual[0] - jacobian[0][1] * residual[1]) / determinant,
            point[1] - (jacobian[0][0] * residual[1] - jacobian[1][0] * residual[0]) / determinant,
        ];
    }
    Some(point)
}

/// The fixed-point iteration of `cv::undistortPoints` for the radial-tangential model: a
/// good start for Newton's method.
fn undistort_iteration(k: &[f64; 6], p: &[f64; 2], distorted: [f64; 2]) -> [f64; 2] {
    let [x0, y0] = distorted;
    let (mut x, mut y) = (x0, y0);
    for _ in 0..10 {
        let r2 = x * x + y * y;
        let (numerator, denominator) = radial_terms(k, r2);
        let inverse_radial = denominator / numerator;
        if !inverse_radial.is_finite() || inverse_radial < 0.0 {
            return [x0, y0];
        }
        let [delta_x, delta_y] = tangential(p, [x, y], r2);
        x = (x0 - delta_x) * inverse_radial;
        y = (y0 - delta_y) * inverse_radial;
    }
    [x, y]
}

impl CameraModel {
    /// The model of a camera_info: `k` row-major `[fx 0 cx; 0 fy cy; 0 0 1]`, `name` and `d`
    /// its distortion.
    pub fn from_camera_info(
        name: &str,
        d: &[f64],
        k: &[f64; 9],
        width: u32,
        height: u32,
    ) -> Result<CameraModel, CameraModelError> {
        let (fx, fy, cx, cy) = (k[0], k[4], k[2], k[5]);
        let focal = |f: f64| f.is_finite() && f > 0.0;
        if !focal(fx) || !focal(fy) || !cx.is_finite() || !cy.is_finite() {
            return Err(CameraModelError::BadIntrinsics {
                what: format!("fx {fx}, fy {fy}, cx {cx}, cy {cy}"),
            });
        }
        if width == 0 || height == 0 || u64::from(width) * u64::from(height) > MOST_PIXELS {
            return Err(CameraModelError::BadIntrinsics {
                what: format!("an image of {width}x{height} pixels (at most {MOST_PIXELS})"),
            });
        }
        Ok(CameraModel {
            pinhole: Intrinsics {
                fx,
                fy,
                cx,
                cy,
                width,
                height,
            },
            distortion: Distortion::from_camera_info(name, d)?,
        })
    }

    /// The distorted normalized point of a ray (`None` where the model cannot map it): the
    /// pixel is `(fx xd + cx, fy yd + cy)`.
    pub fn distort(&self, ray: [f64; 2]) -> Option<[f64; 2]> {
        match &self.distortion {
            Distortion::None => Some(ray),
            Distortion::RadialTangential { k, p, .. } => radial_tangential(k, p, ray),
            Distortion::Equidistant { k, widest_theta } => equidistant(k, ray)
                .filter(|_| (ray[0] * ray[0] + ray[1] * ray[1]).sqrt().atan() < *widest_theta),
            Distortion::InverseBrownConrady { k, p } => {
                let k = [k[0], k[1], k[2], 0.0, 0.0, 0.0];
                let start = undistort_iteration(&k, p, ray);
                newton(|x| radial_tangential(&k, p, x), ray, start)
            }
        }
    }

    /// The ray of a distorted normalized point (`None` where the model cannot invert it).
    fn undistort(&self, distorted: [f64; 2]) -> Option<[f64; 2]> {
        match &self.distortion {
            Distortion::None => Some(distorted),
            Distortion::RadialTangential { k, p, .. } => {
                let start = undistort_iteration(k, p, distorted);
                newton(|x| radial_tangential(k, p, x), distorted, start)
            }
            Distortion::Equidistant { k, widest_theta } => {
                let theta_d = (distorted[0] * distorted[0] + distorted[1] * distorted[1]).sqrt();
                if theta_d < 1e-12 {
                    return Some(distorted);
                }
                // theta_d grows with theta on [0, widest_theta]: bisection, then Newton.
                if theta_d >= fisheye_theta_d(k, *widest_theta) {
                    return None;
                }
                let (mut low, mut high) = (0.0, *widest_theta);
                for _ in 0..60 {
                    let middle = 0.5 * (low + high);
                    if fisheye_theta_d(k, middle) < theta_d {
                        low = middle;
                    } else {
                        high = middle;
                    }
                }
                let mut theta = 0.5 * (low + high);
                for _ in 0..3 {
                    let slope = fisheye_slope(k, theta);
                    if slope <= 0.0 {
                        break;
                    }
                    theta -= (fisheye_theta_d(k, theta) - theta_d) / slope;
                }
                if !(0.0..std::f64::consts::FRAC_PI_2).contains(&theta) {
                    return None;
                }
                let scale = theta.tan() / theta_d;
                Some([distorted[0] * scale, distorted[1] * scale])
            }
            Distortion::InverseBrownConrady { k, p } => {
                radial_tangential(&[k[0], k[1], k[2], 0.0, 0.0, 0.0], p, distorted)
            }
        }
    }

    /// Whether pixel `(u, v)` lies past what the lens sees: for the fisheye model, farther
    /// off the axis than a ray at 90 degrees reaches (the black corners outside its image
    /// circle). Such a pixel has no ray and is no error.
    pub fn beyond_view(&self, pixel: [f64; 2]) -> bool {
        let Distortion::Equidistant { k, widest_theta } = &self.distortion else {
            return false;
        };
        let widest = fisheye_theta_d(k, *widest_theta);
        let Intrinsics { fx, fy, cx, cy, .. } = self.pinhole;
        let x = (pixel[0] - cx) / fx;
        let y = (pixel[1] - cy) / fy;
        (x * x + y * y).sqrt() >= widest
    }

    /// Whether the model keeps its orientation at `ray` (its Jacobian's determinant is
    /// positive): past a fold, neighbouring rays land on pixels in the other order.
    fn unfolded_at(&self, ray: [f64; 2]) -> bool {
        let step = 1e-6;
        let (Some(at), Some(along_x), Some(along_y)) = (
            self.distort(ray),
            self.distort([ray[0] + step, ray[1]]),
            self.distort([ray[0], ray[1] + step]),
        ) else {
            return false;
        };
        let determinant = (along_x[0] - at[0]) * (along_y[1] - at[1])
            - (along_y[0] - at[0]) * (along_x[1] - at[1]);
        determinant > 0.0
    }

    /// The pixel `(u, v)` a point in the camera's optical frame falls on; `None` behind the
    /// camera or where the model cannot map it.
    pub fn project(&self, point_in_camera: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y, z] = point_in_camera;
        if z.is_nan() || z <= 0.0 {
            return None;
        }
        let [xd, yd] = self.distort([x / z, y / z])?;
        let Intrinsics { fx, fy, cx, cy, .. } = self.pinhole;
        let pixel = [fx * xd + cx, fy * yd + cy];
        pixel.iter().all(|c| c.is_finite()).then_some(pixel)
    }

    /// The ray `(x, y)` of pixel `(u, v)`.
    pub fn ray(&self, pixel: [f64; 2]) -> Option<[f64; 2]> {
        let Intrinsics { fx, fy, cx, cy, .. } = self.pinhole;
        let distorted = [(pixel[0] - cx) / fx, (pixel[1] - cy) / fy];
        self.undistort(distorted)
            .filter(|ray| ray.iter().all(|c| c.is_finite()))
    }
}

#[cfg(test)]
mod tests;
