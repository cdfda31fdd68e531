//! Synthetic strawberry scenes seen by a virtual RealSense D435: an organized 848 x 480 cloud
//! in the camera's optical frame (x right, y down, z forward), ray-cast against simple shapes,
//! NaN where no surface is hit (or beyond 0.8 m), depth noise growing with range, and flying
//! pixels that mix foreground and background depth at silhouettes, coloured like the
//! background (the paper's smeared table points). Every point keeps a [`Label`] saying what it
//! belongs to, for tests.
//!
//! Deterministic: the same scenario and seed give the same cloud, bit for bit.

use crate::model::{BlockName, Cloud, Layer, Params, TargetBox};
use crate::perception::extrinsics::roi_from_camera_pose;
use crate::planner::{DragStrategy, HorizontalStrategy, VerticalStrategy};

mod rig;
mod scenario;

use crate::roi::Roi;
use nalgebra::{Isometry3, Point3, Vector3};
pub use rig::{RIG_DISTORTIONS, Rig, RigError, SynthCamera, depth_rays, render_colour};
pub use scenario::{Decision, Scenario};

pub const WIDTH: usize = 848;
pub const HEIGHT: usize = 480;
const FOCAL_PX: f64 = 425.0;
const CENTER_U: f64 = 424.0;
const CENTER_V: f64 = 240.0;
const MAX_RANGE: f64 = 0.8;

/// The virtual camera's pinhole: what its `camera_info` says.
pub fn intrinsics() -> crate::perception::deproject::Intrinsics {
    crate::perception::deproject::Intrinsics {
        fx: FOCAL_PX,
        fy: FOCAL_PX,
        cx: CENTER_U,
        cy: CENTER_V,
        width: WIDTH as u32,
        height: HEIGHT as u32,
    }
}

/// What a point belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Label {
    Nothing = 0,
    TargetBerry = 1,
    RipeBerry = 2,
    UnripeBerry = 3,
    Leaf = 4,
    Calyx = 5,
    Table = 6,
    Tube = 7,
    /// A flying pixel: depth mixed between two surfaces, coloured like the farther one.
    FlyingTable = 8,
    FlyingOther = 9,
}

/// A surface of the scene, in the RoI frame.
#[derive(Clone, Debug)]
enum Shape {
    Ellipsoid {
        center: Point3<f64>,
        radii: Vector3<f64>,
    },
    /// A flat disc (a leaf) facing `normal`.
    Disc {
        center: Point3<f64>,
        normal: Vector3<f64>,
        radius: f64,
    },
    /// A cylinder along x (the irrigation tube).
    CylinderX {
        center: Point3<f64>,
        radius: f64,
        half_length: f64,
    },
    /// An axis-aligned box (the table's edge).
    Slab { min: Point3<f64>, max: Point3<f64> },
}

#[derive(Clone, Debug)]
struct Object {
    shape: Shape,
    colour: [u8; 3],
    /// Colour variation (seeds on berries, veins on leaves), 0..1.
    texture: f64,
    label: Label,
}

/// A scene: objects, the camera, and the targets with the decisions the scenario intends.
#[derive(Clone, Debug)]
pub struct Scene {
    objects: Vec<Object>,
    pub roi_from_camera: Isometry3<f64>,
    /// The camera's pose in the RoI frame: translation, and roll, pitch, yaw in radians.
    pub camera_pose: ([f64; 3], [f64; 3]),
    pub targets: Vec<(String, TargetBox)>,
    /// `(target id, decision)`: the strategies the scenario is built for.
    pub expected: Vec<(String, Decision)>,
    pub description: &'static str,
}

impl Scene {
    /// The true boxes of the ripe berries (targets and others), for tests of the detector.
    pub fn ripe_berry_boxes(&self) -> Vec<TargetBox> {
        self.objects
            .iter()
            .filter(|o| matches!(o.label, Label::TargetBerry | Label::RipeBerry))
            .filter_map(|o| match &o.shape {
                Shape::Ellipsoid { center, radii } => TargetBox::new(
                    [center.x, center.y, center.z],
                    [2.0 * radii.x, 2.0 * radii.y, 2.0 * radii.z],
                )
                .ok(),
                _ => None,
            })
            .collect()
    }
}

/// The rendered scene.
pub struct Rendered {
    /// Organized 848 x 480, in the camera's optical frame.
    pub cloud_in_camera: Cloud,
    pub labels: Vec<Label>,
}

/// A small deterministic generator (xorshift64*).
struct Random(u64);

impl Random {
    fn new(seed: u64) -> Random {
        Random(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal (Box-Muller).
    fn normal(&mut self) -> f64 {
        let u = self.unit().max(1e-12);
        let v = self.unit();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

const RIPE: [u8; 3] = [200, 28, 38];
const UNRIPE_GREEN: [u8; 3] = [150, 190, 90];
const LEAF: [u8; 3] = [55, 135, 45];
const CALYX: [u8; 3] = [70, 150, 50];
const SILVER: [u8; 3] = [200, 202, 208];
const BLACK: [u8; 3] = [18, 18, 20];

fn berry(center: Point3<f64>, colour: [u8; 3], label: Label) -> Object {
    Object {
        shape: Shape::Ellipsoid {
            center,
            radii: Vector3::new(0.015, 0.015, 0.02),
        },
        colour,
        texture: 0.12,
        label,
    }
}

/// A leaf filling most of a block: above the fruit it lies almost flat (the canopy the
/// gripper lifts the berry into, tilted a little towards the camera); elsewhere it faces the
/// camera.
fn leaf_in(roi: &Roi, layer: Layer, block: BlockName) -> Object {
    let b = roi.block(layer, block);
    let height = b.max.z - b.min.z;
    let (normal, radius) = if layer == Layer::Above {
        (Vector3::new(0.0, -0.3, 1.0), 0.45 * roi.block_width.x)
    } else {
        (
            Vector3::new(0.0, -1.0, 0.4),
            (0.4 * height).min(0.45 * roi.block_width.x),
        )
    };
    Object {
        shape: Shape::Disc {
            center: b.center(),
            normal: normal.normalize(),
            radius,
        },
        colour: LEAF,
        texture: 0.15,
        label: Label::Leaf,
    }
}

/// The silver table's edge rising behind the berries at `table_y`, and a black irrigation tube
/// in front of it.
fn table_and_tube(table_y: f64) -> Vec<Object> {
    vec![
        Object {
            shape: Shape::Slab {
                min: Point3::new(-0.16, table_y, -0.16),
                max: Point3::new(0.16, table_y + 0.05, 0.08),
            },
            colour: SILVER,
            texture: 0.03,
            label: Label::Table,
        },
        Object {
            shape: Shape::CylinderX {
                center: Point3::new(0.0, table_y - 0.01, 0.01),
                radius: 0.008,
                half_length: 0.16,
            },
            colour: BLACK,
            texture: 0.05,
            label: Label::Tube,
        },
    ]
}

/// The scene of a scenario, or `None` for an unknown name.
pub fn scene(scenario: Scenario) -> Scene {
    use {DragStrategy as D, HorizontalStrategy as H, VerticalStrategy as V};
    let params = Params::default();
    // The target box bounds the berry (30 x 30 x 40 mm) with 2 mm to spare on each side, as a
    // detector's box would, so that depth noise on its surface stays inside.
    let target = TargetBox {
        center: Point3::origin(),
        size: Vector3::new(0.034, 0.034, 0.044),
    };
    let roi = Roi::new(target, &params);
    // The camera: 25 cm in front of the fruit and 10 cm below it, looking up at it.
    let elevation = (0.10f64).atan2(0.25);
    let camera_pose = (
        [0.0, -0.25, -0.10],
        [-std::f64::consts::FRAC_PI_2 + elevation, 0.0, 0.0],
    );
    let [roll, pitch, yaw] = camera_pose.1;
    let roi_from_camera = roi_from_camera_pose(camera_pose.0, roll, pitch, yaw);
    let target_berry = || {
        let mut objects = vec![berry(Point3::origin(), RIPE, Label::TargetBerry)];
        objects.push(Object {
            shape: Shape::Disc {
                center: Point3::new(0.0, 0.0, 0.0185),
                normal: Vector3::z(),
                radius: 0.009,
            },
            colour: CALYX,
            texture: 0.1,
            label: Label::Calyx,
        });
        objects
    };
    let mut objects = target_berry();
    let mut targets = vec![("1".to_owned(), target)];
    let mut more_expected: Vec<(String, Decision)> = Vec::new();
    let (expected, description): (Decision, &'static str) = match scenario {
        Scenario::IsolatedBerry => (
            Decision::new(H::None, V::Straight, D::None),
            "one ripe berry, nothing around it",
        ),
        Scenario::Fig4aSinglePush => {
            for block in [BlockName::R_F, BlockName::R_C, BlockName::R_R] {
                objects.push(leaf_in(&roi, Layer::Below, block));
            }
            (
                Decision::new(H::Single, V::Straight, D::None),
                "paper Fig. 4(a): leaves under the right side, five free blocks below",
            )
        }
        Scenario::Fig8aDrag => {
            for block in [
                BlockName::C_C,
                BlockName::L_C,
                BlockName::L_F,
                BlockName::C_F,
            ] {
                objects.push(leaf_in(&roi, Layer::Above, block));
            }
            (
                Decision::new(H::None, V::Straight, D::Drag),
                "paper Fig. 8(a): a leaf above the fruit and to its front-left",
            )
        }
        Scenario::Fig8bZigzag => {
            for block in BlockName::ALL {
                if block != BlockName::L_R && block != BlockName::C_R && block != BlockName::C_C {
                    objects.push(leaf_in(&roi, Layer::Below, block));
                }
            }
            // Beside the fruit rather than in front of it, so that the camera still sees it.
            for (layer, block) in [
                (Layer::Upper, BlockName::L_C),
                (Layer::Upper, BlockName::L_F),
                (Layer::Lower, BlockName::R_C),
            ] {
                let b = roi.block(layer, block);
                objects.push(berry(b.center(), UNRIPE_GREEN, Label::UnripeBerry));
            }
            (
                Decision::new(H::Zigzag, V::Zigzag, D::None),
                "paper Fig. 8(b): crowded below but for the left-rear, unripe berries beside",
            )
        }
        Scenario::DenseCluster => {
            for block in BlockName::RING {
                objects.push(leaf_in(&roi, Layer::Below, block));
            }
            for block in [
                BlockName::C_C,
                BlockName::L_C,
                BlockName::L_F,
                BlockName::C_F,
                BlockName::R_F,
                BlockName::R_C,
            ] {
                objects.push(leaf_in(&roi, Layer::Above, block));
            }
            (
                Decision::new(H::Zigzag, V::Straight, D::Drag),
                "leaves all round below and above: the front-entry and C_F fallbacks",
            )
        }
        Scenario::SmearedTable => {
            objects.extend(table_and_tube(0.045));
            (
                Decision::new(H::None, V::Straight, D::None),
                "a berry just in front of the silver table: flying pixels smear table points \
                 into its blocks, which the HSI filter removes",
            )
        }
        Scenario::TwoTargets => {
            let second = TargetBox {
                center: Point3::new(0.07, 0.01, 0.005),
                size: target.size,
            };
            objects.push(berry(second.center, RIPE, Label::TargetBerry));
            objects.push(leaf_in(
                &Roi::new(second, &params),
                Layer::Above,
                BlockName::C_C,
            ));
            targets.push(("2".to_owned(), second));
            // Each berry lies in the other's central layers (zig-zag rise); the first, lower
            // berry's bottom also reaches into the second's layer 4 (single push from the
            // right).
            more_expected.push(("2".to_owned(), Decision::new(H::Single, V::Zigzag, D::Drag)));
            (
                Decision::new(H::None, V::Zigzag, D::None),
                "two ripe berries side by side, a leaf above the second",
            )
        }
    };
    let mut expectations = vec![("1".to_owned(), expected)];
    expectations.extend(more_expected);
    if scenario != Scenario::SmearedTable {
        objects.extend(table_and_tube(0.15));
    }
    Scene {
        objects,
        roi_from_camera,
        camera_pose,
        targets,
        expected: expectations,
        description,
    }
}

/// The real roots of `a t² + b t + c = 0` (`a` > 0), or `None`.
fn quadratic_roots(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    let discriminant = b * b - 4.0 * a * c;
    (discriminant >= 0.0).then(|| {
        let root = discriminant.sqrt();
        ((-b - root) / (2.0 * a), (-b + root) / (2.0 * a))
    })
}

/// The nearest hit of a ray (origin, unit direction) with a shape: distance along the ray.
fn intersect(shape: &Shape, origin: &Point3<f64>, direction: &Vector3<f64>) -> Option<f64> {
    let nearest_positive = |a: f64, b: f64| {
        let (near, far) = if a < b { (a, b) } else { (b, a) };
        if near > 1e-6 {
            Some(near)
        } else if far > 1e-6 {
            Some(far)
        } else {
            None
        }
    };
    match shape {
        Shape::Ellipsoid { center, radii } => {
            let o = (origin - center).component_div(radii);
            let d = direction.component_div(radii);
            let (a, b, c) = (d.dot(&d), 2.0 * o.dot(&d), o.dot(&o) - 1.0);
            let (t1, t2) = quadratic_roots(a, b, c)?;
            nearest_positive(t1, t2)
        }
        Shape::Disc {
            center,
            normal,
            radius,
        } => {
            let facing = direction.dot(normal);
            if facing.abs() < 1e-9 {
                return None;
            }
            let t = (center - origin).dot(normal) / facing;
            let hit = origin + direction * t;
            (t > 1e-6 && (hit - center).norm() <= *radius).then_some(t)
        }
        Shape::CylinderX {
            center,
            radius,
            half_length,
        } => {
            let (oy, oz) = (origin.y - center.y, origin.z - center.z);
            let (dy, dz) = (direction.y, direction.z);
            let a = dy * dy + dz * dz;
            if a < 1e-12 {
                return None;
            }
            let (b, c) = (
                2.0 * (oy * dy + oz * dz),
                oy * oy + oz * oz - radius * radius,
            );
            let (t1, t2) = quadratic_roots(a, b, c)?;
            let t = nearest_positive(t1, t2)?;
            ((origin.x + direction.x * t - center.x).abs() <= *half_length).then_some(t)
        }
        Shape::Slab { min, max } => {
            let mut t_near = f64::NEG_INFINITY;
            let mut t_far = f64::INFINITY;
            for axis in 0..3 {
                if direction[axis].abs() < 1e-12 {
                    if origin[axis] < min[axis] || origin[axis] > max[axis] {
                        return None;
                    }
                    continue;
                }
                let t1 = (min[axis] - origin[axis]) / direction[axis];
                let t2 = (max[axis] - origin[axis]) / direction[axis];
                t_near = t_near.max(t1.min(t2));
                t_far = t_far.min(t1.max(t2));
            }
            (t_near <= t_far).then(|| nearest_positive(t_near, t_far))?
        }
    }
}

/// Renders a scene with a seed: ray casting, noise, flying pixels.
pub fn render(scene: &Scene, seed: u64) -> Rendered {
    render_through(scene, seed, &|u, v| {
        [
            (u as f64 - CENTER_U) / FOCAL_PX,
            (v as f64 - CENTER_V) / FOCAL_PX,
        ]
    })
}

/// [`render`] through a lens: `ray_of(u, v)` is pixel `(u, v)`'s ray `(x, y)` (NaN where the
/// lens sees nothing), for an image of [`WIDTH`] x [`HEIGHT`].
pub fn render_through(
    scene: &Scene,
    seed: u64,
    ray_of: &dyn Fn(usize, usize) -> [f64; 2],
) -> Rendered {
    let mut random = Random::new(seed);
    let camera_in_roi = scene.roi_from_camera.translation.vector;
    let origin = Point3::from(camera_in_roi);
    let mut depth = vec![f64::NAN; WIDTH * HEIGHT];
    let mut colours = vec![[0u8; 3]; WIDTH * HEIGHT];
    let mut labels = vec![Label::Nothing; WIDTH * HEIGHT];
    // Pass 1: the nearest surface of every pixel, its camera depth and colour.
    for v in 0..HEIGHT {
        for u in 0..WIDTH {
            let [ray_x, ray_y] = ray_of(u, v);
            if !(ray_x.is_finite() && ray_y.is_finite()) {
                continue;
            }
            let ray_in_camera = Vector3::new(ray_x, ray_y, 1.0);
            let direction = (scene.roi_from_camera.rotation * ray_in_camera).normalize();
            let hit = scene
                .objects
                .iter()
                .filter_map(|object| {
                    intersect(&object.shape, &origin, &direction).map(|t| (t, object))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let index = v * WIDTH + u;
            if let Some((t, object)) = hit {
                let camera_depth = t * ray_in_camera.z / ray_in_camera.norm();
                if camera_depth <= MAX_RANGE {
                    depth[index] = camera_depth;
                    let shade = 1.0 + object.texture * (2.0 * random.unit() - 1.0);
                    colours[index] = object
                        .colour
                        .map(|c| (f64::from(c) * shade).round().clamp(0.0, 255.0) as u8);
                    labels[index] = object.label;
                }
            }
        }
    }
    // Pass 2: flying pixels at silhouettes: the farther pixel of a jump takes a depth
    // between the two surfaces, keeping its own colour.
    let mut flying = depth.clone();
    let mut flying_labels = labels.clone();
    for v in 0..HEIGHT {
        for u in 0..WIDTH {
            let index = v * WIDTH + u;
            for neighbour in [
                (u + 1 < WIDTH).then(|| index + 1),
                (v + 1 < HEIGHT).then(|| index + WIDTH),
            ]
            .into_iter()
            .flatten()
            {
                let (a, b) = (depth[index], depth[neighbour]);
                if !(a.is_finite() && b.is_finite()) || (a - b).abs() < 0.03 {
                    continue;
                }
                if random.unit() < 0.6 {
                    let (near, far_index) = if a < b { (a, neighbour) } else { (b, index) };
                    let far = depth[far_index];
                    flying[far_index] = near + (0.1 + 0.8 * random.unit()) * (far - near);
                    flying_labels[far_index] = if labels[far_index] == Label::Table {
                        Label::FlyingTable
                    } else {
                        Label::FlyingOther
                    };
                }
            }
        }
    }
    // Pass 3: depth noise growing with range, and the points in the optical frame.
    let positions = (0..WIDTH * HEIGHT)
        .map(|index| {
            let z = flying[index];
            if !z.is_finite() {
                return [f32::NAN; 3];
            }
            let sigma = 0.0006 * (z / 0.3).powi(2);
            let z = z + sigma * random.normal();
            let [ray_x, ray_y] = ray_of(index % WIDTH, index / WIDTH);
            [(ray_x * z) as f32, (ray_y * z) as f32, z as f32]
        })
        .collect();
    Rendered {
        cloud_in_camera: Cloud {
            positions,
            colours: Some(colours),
            organized: Some((WIDTH as u32, HEIGHT as u32)),
            frame_id: "camera_depth_optical_frame".to_owned(),
            timestamp_ns: None,
        },
        labels: flying_labels,
    }
}
