//! A built-in ripe-strawberry detector for clouds without external detections: an HSI mask
//! of red, saturated points, Euclidean clustering over a voxel hash grid, and one axis-aligned
//! box per cluster. Ids are stable: clusters are numbered by their position.

use super::hsi::hsi_from_rgb;
use crate::model::{Cloud, TargetBox};
use std::collections::HashMap;

/// A 3D detection, as a detector publishes it (a `vision_msgs/Detection3D`): a box
/// (`center`, `orientation`, `size`) in its header's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    pub id: String,
    pub class_id: String,
    pub score: f64,
    pub center: [f64; 3],
    /// The box's rotation as a quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    pub size: [f64; 3],
    /// The frame the box is in (the detection's header, else the array's).
    pub frame_id: String,
}

/// No rotation, as a quaternion `[x, y, z, w]`.
pub const IDENTITY_ORIENTATION: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

/// The detector's thresholds.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectParams {
    /// Ripe red: hue at or above this (degrees) or at or below `hue_high`.
    pub hue_low: f32,
    pub hue_high: f32,
    pub min_saturation: f32,
    pub min_intensity: f32,
    /// Points closer than this join one cluster (metres).
    pub cluster_radius: f32,
    /// Clusters with fewer points are noise.
    pub min_cluster_points: usize,
    /// The camera sees a berry's front only: extend each box away from the camera (+y in
    /// the RoI frame) until it is as deep as it is wide, as a berry is round.
    pub complete_depth: bool,
}

impl Default for DetectParams {
    fn default() -> Self {
        DetectParams {
            hue_low: 330.0,
            hue_high: 20.0,
            min_saturation: 0.45,
            min_intensity: 0.10,
            cluster_radius: 0.004,
            min_cluster_points: 40,
            complete_depth: true,
        }
    }
}

/// A detected ripe berry.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectedBerry {
    pub id: String,
    pub target: TargetBox,
    pub points: usize,
}

/// The ripeness test of a [`DetectParams`], its hue bounds also as bounds on the hue's
/// cosine: the hue is the arccos of that cosine (or 360 degrees less it), so comparing
/// cosines decides it without the arccos, but within [`COSINE_BAND`] of a bound, where the
/// hue is computed as [`hsi_from_rgb`] computes it.
struct RipeTest<'a> {
    params: &'a DetectParams,
    /// The cosines of the angles a hue is compared with, for a colour with blue at most green
    /// (hue = angle) and with more blue (hue = 360 - angle): `[hue_low, hue_high]` and
    /// `[360 - hue_low, 360 - hue_high]`, in degrees.
    cosines: [f64; 4],
}

/// How near (in cosine) to a bound a colour's hue is computed in full: 1e-5 in cosine is at
/// least 5.7e-4 degrees of hue, far more than `f32`'s rounding of the hue.
const COSINE_BAND: f64 = 1e-5;

impl RipeTest<'_> {
    fn new(params: &DetectParams) -> RipeTest<'_> {
        let cosine = |degrees: f32| f64::from(degrees).to_radians().cos();
        RipeTest {
            params,
            cosines: [
                cosine(params.hue_low),
                cosine(params.hue_high),
                cosine(360.0 - params.hue_low),
                cosine(360.0 - params.hue_high),
            ],
        }
    }

    fn is_ripe(&self, rgb: [u8; 3]) -> bool {
        let params = self.params;
        // Intensity and saturation first, computed as `hsi_from_rgb` computes them: they are
        // cheap, and most pixels (the dark background, the grey table) fail one.
        let [r, g, b] = rgb.map(|c| f32::from(c) / 255.0);
        let intensity = (r + g + b) / 3.0;
        if intensity < params.min_intensity {
            return false;
        }
        let saturation = if intensity > 0.0 {
            1.0 - r.min(g).min(b) / intensity
        } else {
            0.0
        };
        if saturation < params.min_saturation {
            return false;
        }
        // The hue's cosine, as `hsi_from_rgb` computes it.
        let denominator = ((r - g) * (r - g) + (r - b) * (g - b)).sqrt();
        if denominator <= f32::EPSILON {
            return 0.0 >= params.hue_low || 0.0 <= params.hue_high;
        }
        let cosine = f64::from((((r - g) + (r - b)) / 2.0 / denominator).clamp(-1.0, 1.0));
        if self
            .cosines
            .iter()
            .any(|bound| (cosine - bound).abs() < COSINE_BAND)
        {
            let hue = hsi_from_rgb(rgb).hue;
            return hue >= params.hue_low || hue <= params.hue_high;
        }
        // An angle of 0..180 degrees at least `degrees` has a cosine at most its cosine.
        let at_least =
            |degrees: f32, bound: f64| degrees <= 0.0 || (degrees <= 180.0 && cosine < bound);
        let at_most =
            |degrees: f32, bound: f64| degrees >= 180.0 || (degrees >= 0.0 && cosine > bound);
        let [low, high, low_past, high_past] = self.cosines;
        if b <= g {
            at_least(params.hue_low, low) || at_most(params.hue_high, high)
        } else {
            // hue = 360 - angle: at least hue_low when the angle is at most 360 - hue_low.
            at_most(360.0 - params.hue_low, low_past)
                || at_least(360.0 - params.hue_high, high_past)
        }
    }
}

#[cfg(test)]
fn is_ripe(params: &DetectParams, rgb: [u8; 3]) -> bool {
    RipeTest::new(params).is_ripe(rgb)
}

/// The ripe berries of a coloured cloud (none without colour), in a stable order.
pub fn detect_ripe(cloud: &Cloud, params: &DetectParams) -> Vec<DetectedBerry> {
    let Some(colours) = &cloud.colours else {
        return Vec::new();
    };
    let test = RipeTest::new(params);
    let ripe: Vec<[f32; 3]> = cloud
        .positions
        .iter()
        .zip(colours)
        .filter(|(p, c)| p.iter().all(|v| v.is_finite()) && test.is_ripe(**c))
        .map(|(p, _)| *p)
        .collect();
    let radius = params.cluster_radius.max(1e-6);
    let cell_of = |p: &[f32; 3]| p.map(|v| (v / radius).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (index, p) in ripe.iter().enumerate() {
        grid.entry(cell_of(p)).or_default().push(index);
    }
    // Breadth-first search over neighbours within `radius`, looking only in the 27 cells
    // around each point.
    let mut cluster_of = vec![usize::MAX; ripe.len()];
    let mut clusters: Vec<Vec<usize>> = Vec::new();
    let radius_squared = radius * radius;
    for seed in 0..ripe.len() {
        if cluster_of[seed] != usize::MAX {
            continue;
        }
        let id = clusters.len();
        cluster_of[seed] = id;
        let mut members = vec![seed];
        let mut next = 0;
        while next < members.len() {
            let point = ripe[members[next]];
            next += 1;
            let [cx, cy, cz] = cell_of(&point);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(candidates) = grid.get(&[cx + dx, cy + dy, cz + dz]) else {
                            continue;
                        };
                        for &candidate in candidates {
                            if cluster_of[candidate] != usize::MAX {
                                continue;
                            }
                            let q = ripe[candidate];
                            let distance_squared =
                                (0..3).map(|a| (q[a] - point[a]).powi(2)).sum::<f32>();
                            if distance_squared <= radius_squared {
                                cluster_of[candidate] = id;
                                members.push(candidate);
                            }
                        }
                    }
                }
            }
        }
        clusters.push(members);
    }
    let mut berries: Vec<(TargetBox, usize)> = clusters
        .iter()
        .filter(|members| members.len() >= params.min_cluster_points)
        .filter_map(|members| {
            let mut low = [f64::INFINITY; 3];
            let mut high = [f64::NEG_INFINITY; 3];
            for &index in members {
                for axis in 0..3 {
                    let value = f64::from(ripe[index][axis]);
                    low[axis] = low[axis].min(value);
                    high[axis] = high[axis].max(value);
                }
            }
            if params.complete_depth {
                let width = high[0] - low[0];
                high[1] = high[1].max(low[1] + width);
            }
            let center = std::array::from_fn(|a| (low[a] + high[a]) / 2.0);
            let size = std::array::from_fn(|a| (high[a] - low[a]).max(1e-4));
            TargetBox::new(center, size)
                .ok()
                .map(|t| (t, members.len()))
        })
        .collect();
    // Stable ids: numbered left to right, then front to back, then bottom to top.
    berries.sort_by(|(a, _), (b, _)| {
        let key = |t: &TargetBox| [t.center.x, t.center.y, t.center.z];
        key(a)
            .partial_cmp(&key(b))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    berries
        .into_iter()
        .enumerate()
        .map(|(index, (target, points))| DetectedBerry {
            id: format!("berry-{}", index + 1),
            target,
            points,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The short cut (no arccos but near a bound) agrees with the HSI definition on every
    /// colour for the default thresholds, and on a lattice of colours (steps of 3, with each
    /// channel's extremes) for other hue bounds, wrapping past 0 degrees or not.
    #[test]
    fn ripeness_is_the_hsi_rule_on_every_colour() {
        let agrees = |params: &DetectParams, [r, g, b]: [u8; 3]| {
            let colour = hsi_from_rgb([r, g, b]);
            let by_definition = (colour.hue >= params.hue_low || colour.hue <= params.hue_high)
                && colour.saturation >= params.min_saturation
                && colour.intensity >= params.min_intensity;
            assert_eq!(
                is_ripe(params, [r, g, b]),
                by_definition,
                "{r} {g} {b} {params:?}"
            );
        };
        let params = DetectParams::default();
        for r in 0..=255 {
            for g in 0..=255 {
                for b in 0..=255 {
                    agrees(&params, [r, g, b]);
                }
            }
        }
        let levels: Vec<u8> = (0..=255).step_by(3).chain([254, 255]).collect();
        for (hue_low, hue_high) in [(300.0, 60.0), (350.0, 5.0), (200.0, 100.0), (400.0, -1.0)] {
            let params = DetectParams {
                hue_low,
                hue_high,
                min_saturation: 0.2,
                ..DetectParams::default()
            };
            for &r in &levels {
                for &g in &levels {
                    for &b in &levels {
                        agrees(&params, [r, g, b]);
                    }
                }
            }
        }
    }

    /// A berry-sized blob of `count` points around `center`, on a 2 mm lattice.
    fn blob(center: [f32; 3], colour: [u8; 3], side: usize) -> (Vec<[f32; 3]>, Vec<[u8; 3]>) {
        let mut positions = Vec::new();
        for i in 0..side {
            for j in 0..side {
                for k in 0..side {
                    let offset = |n: usize| (n as f32 - side as f32 / 2.0) * 0.002;
                    positions.push([
                        center[0] + offset(i),
                        center[1] + offset(j),
                        center[2] + offset(k),
                    ]);
                }
            }
        }
        let colours = vec![colour; positions.len()];
        (positions, colours)
    }

    #[test]
    fn finds_ripe_berries_and_ignores_green_ones() {
        let mut cloud = Cloud {
            colours: Some(Vec::new()),
            ..Cloud::default()
        };
        for (center, colour) in [
            ([0.05, 0.0, 0.0], [210, 25, 40]),
            ([-0.05, 0.0, 0.0], [200, 30, 30]),
            ([0.0, 0.0, 0.08], [90, 170, 60]),
        ] {
            let (positions, colours) = blob(center, colour, 10);
            cloud.positions.extend(positions);
            if let Some(all) = cloud.colours.as_mut() {
                all.extend(colours);
            }
        }
        cloud.positions.push([f32::NAN; 3]);
        if let Some(all) = cloud.colours.as_mut() {
            all.push([220, 20, 30]);
        }
        let berries = detect_ripe(&cloud, &DetectParams::default());
        assert_eq!(berries.len(), 2);
        assert_eq!(berries[0].id, "berry-1");
        assert!(berries[0].target.center.x < 0.0 && berries[1].target.center.x > 0.0);
        assert_eq!(berries[0].points, 1000);
        assert!((berries[1].target.size.x - 0.018).abs() < 1e-6);
        assert!(
            (berries[1].target.size.y - 0.018).abs() < 1e-6,
            "a cube of points stays a cube"
        );
        assert!(
            detect_ripe(
                &Cloud {
                    positions: cloud.positions.clone(),
                    ..Cloud::default()
                },
                &DetectParams::default()
            )
            .is_empty()
        );
    }
}
