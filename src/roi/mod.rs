//! The region of interest around a target: 4 layers x 9 blocks, and occupancy counting of a
//! point cloud in one pass over the points (for one target or several).

mod counting;

pub use counting::{count_points, count_points_for_targets};

use crate::model::{BlockName, Layer, Params, TargetBox};
use nalgebra::{Point3, Vector2};

/// One of the 36 blocks: a cuboid `[min, max)` on each axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Block {
    pub layer: Layer,
    pub name: BlockName,
    pub min: Point3<f64>,
    pub max: Point3<f64>,
    /// The block's vector: from its centre to the centre of `C_C`, in x/y.
    pub vector: Vector2<f64>,
}

impl Block {
    pub fn center(&self) -> Point3<f64> {
        nalgebra::center(&self.min, &self.max)
    }

    /// Half-open containment, the rule the counters use.
    pub fn contains(&self, point: &Point3<f64>) -> bool {
        crate::model::within_half_open(&self.min, &self.max, point)
    }
}

/// The 36 blocks of one target.
#[derive(Clone, Debug, PartialEq)]
pub struct Roi {
    pub target: TargetBox,
    /// Block width along x and y: the fruit's footprint plus `block_margin` on each side.
    pub block_width: Vector2<f64>,
    /// Block boundaries along x, ascending: `[L.min, C.min, R.min, R.max]`.
    x_edges: [f64; 4],
    /// Block boundaries along y, ascending: `[F.min, C.min, R.min, R.max]`.
    y_edges: [f64; 4],
    /// Layer boundaries along z, ascending:
    /// `[bottom - layer4_height, bottom, centre, top, top + layer1_height]`.
    z_edges: [f64; 5],
}

impl Roi {
    pub fn new(target: TargetBox, params: &Params) -> Roi {
        let center = target.center;
        let block_width = Vector2::new(
            target.size.x + 2.0 * params.block_margin,
            target.size.y + 2.0 * params.block_margin,
        );
        let edges = |center: f64, width: f64| {
            [
                center - 1.5 * width,
                center - 0.5 * width,
                center + 0.5 * width,
                center + 1.5 * width,
            ]
        };
        Roi {
            target,
            block_width,
            x_edges: edges(center.x, block_width.x),
            y_edges: edges(center.y, block_width.y),
            z_edges: [
                target.bottom() - params.layer4_height,
                target.bottom(),
                center.z,
                target.top(),
                target.top() + params.layer1_height,
            ],
        }
    }

    /// `[min, max)` heights of a layer.
    pub fn layer_extent(&self, layer: Layer) -> (f64, f64) {
        let upper_edge = 4 - layer.index();
        (self.z_edges[upper_edge - 1], self.z_edges[upper_edge])
    }

    /// The height of stage 1's horizontal push: the middle of layer 4.
    pub fn push_height(&self) -> f64 {
        let (low, high) = self.layer_extent(Layer::Below);
        (low + high) / 2.0
    }

    pub fn block(&self, layer: Layer, name: BlockName) -> Block {
        let column = (name.column.step() + 1) as usize;
        let row = (name.row.step() + 1) as usize;
        let (z_min, z_max) = self.layer_extent(layer);
        Block {
            layer,
            name,
            min: Point3::new(self.x_edges[column], self.y_edges[row], z_min),
            max: Point3::new(self.x_edges[column + 1], self.y_edges[row + 1], z_max),
            vector: Vector2::new(
                -f64::from(name.column.step()) * self.block_width.x,
                -f64::from(name.row.step()) * self.block_width.y,
            ),
        }
    }

    /// All 36 blocks, layer 1 to 4, each layer in the order of [`BlockName::ALL`].
    pub fn blocks(&self) -> impl Iterator<Item = Block> + '_ {
        Layer::ALL
            .into_iter()
            .flat_map(move |layer| BlockName::ALL.map(|name| self.block(layer, name)))
    }

    /// The box around all 36 blocks, `[min, max)`.
    pub fn bounds(&self) -> (Point3<f64>, Point3<f64>) {
        (
            Point3::new(self.x_edges[0], self.y_edges[0], self.z_edges[0]),
            Point3::new(self.x_edges[3], self.y_edges[3], self.z_edges[4]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target() -> TargetBox {
        TargetBox::new([0.1, 0.2, 0.3], [0.03, 0.04, 0.05]).expect("valid target")
    }

    #[test]
    fn layers_stack_from_design_extents() {
        let params = Params::default();
        let roi = Roi::new(target(), &params);
        let (top, bottom) = (0.3 + 0.025, 0.3 - 0.025);
        assert_eq!(roi.layer_extent(Layer::Above), (top, top + 0.030));
        assert_eq!(roi.layer_extent(Layer::Upper), (0.3, top));
        assert_eq!(roi.layer_extent(Layer::Lower), (bottom, 0.3));
        assert_eq!(roi.layer_extent(Layer::Below), (bottom - 0.030, bottom));
        assert!((roi.push_height() - (bottom - 0.015)).abs() < 1e-12);
    }

    #[test]
    fn grid_is_centred_with_margin_and_named() {
        let params = Params::default();
        let roi = Roi::new(target(), &params);
        let (w_x, w_y) = (0.03 + 0.01, 0.04 + 0.01);
        assert_eq!(roi.block_width, Vector2::new(w_x, w_y));
        let central = roi.block(Layer::Upper, BlockName::C_C);
        assert!((central.center().x - 0.1).abs() < 1e-12);
        assert!((central.center().y - 0.2).abs() < 1e-12);
        assert!((central.max.x - central.min.x - w_x).abs() < 1e-12);
        let left_front = roi.block(Layer::Upper, BlockName::L_F);
        assert!(left_front.center().x < central.center().x);
        assert!(left_front.center().y < central.center().y);
        let right_rear = roi.block(Layer::Upper, BlockName::R_R);
        assert!(right_rear.center().x > central.center().x);
        assert!(right_rear.center().y > central.center().y);
        // Blocks tile the layer: neighbours share their boundary exactly.
        assert_eq!(
            left_front.max.x,
            roi.block(Layer::Upper, BlockName::C_F).min.x
        );
        assert_eq!(roi.blocks().count(), 36);
    }

    #[test]
    fn vectors_point_from_block_to_centre() {
        let params = Params::default();
        let roi = Roi::new(target(), &params);
        let (w_x, w_y) = (roi.block_width.x, roi.block_width.y);
        assert_eq!(
            roi.block(Layer::Below, BlockName::L_F).vector,
            Vector2::new(w_x, w_y)
        );
        assert_eq!(
            roi.block(Layer::Below, BlockName::R_R).vector,
            Vector2::new(-w_x, -w_y)
        );
        assert_eq!(
            roi.block(Layer::Below, BlockName::R_C).vector,
            Vector2::new(-w_x, 0.0)
        );
        assert_eq!(
            roi.block(Layer::Below, BlockName::C_F).vector,
            Vector2::new(0.0, w_y)
        );
        assert_eq!(
            roi.block(Layer::Below, BlockName::C_C).vector,
            Vector2::zeros()
        );
        for block in roi.blocks() {
            let to_centre = roi.block(block.layer, BlockName::C_C).center() - block.center();
            assert!(
                (to_centre.xy() - block.vector).norm() < 1e-12,
                "{}",
                block.name
            );
        }
    }

    #[test]
    fn counting_is_half_open_skips_nan_and_the_target() {
        // Dyadic geometry, so that every boundary is exact in f32 and f64: blocks 1 m wide,
        // layer edges at z = -0.5, -0.25, 0, 0.25, 0.5.
        let params = Params {
            block_margin: 0.25,
            layer1_height: 0.25,
            layer4_height: 0.25,
            ..Params::default()
        };
        let target = TargetBox::new([0.0, 0.0, 0.0], [0.5, 0.5, 0.5]).expect("target");
        let roi = Roi::new(target, &params);
        let points = [
            [0.5, 0.0, 0.3],  // on the C|R boundary: belongs to R (layer 1 R_C)
            [0.0, 0.0, 0.0],  // the target's own
            [0.3, 0.0, 0.1],  // layer 2 C_C, outside the target
            [0.25, 0.0, 0.1], // on the target's max face: outside it, layer 2 C_C
            [0.0, 0.0, -0.5], // bottom face of layer 4: inside (layer 4 C_C)
            [0.0, 0.0, -0.50001],
            [0.0, 0.0, 0.5], // top face of layer 1: outside
            [1.5, 0.0, 0.0], // far x face of the RoI: outside
            [f32::NAN, 0.0, 0.0],
            [0.0, f32::INFINITY, 0.0],
            [0.0, 0.0, f32::NEG_INFINITY],
        ];
        let counts = count_points(&roi, &points);
        let boundary_block = roi
            .blocks()
            .find(|b| b.contains(&Point3::new(0.5, 0.0, 0.3)))
            .expect("a block holds the boundary point");
        assert_eq!(
            (boundary_block.layer, boundary_block.name),
            (Layer::Above, BlockName::R_C)
        );
        assert_eq!(counts.get(Layer::Above, BlockName::R_C), 1);
        assert_eq!(counts.get(Layer::Upper, BlockName::C_C), 2);
        assert_eq!(counts.get(Layer::Below, BlockName::C_C), 1);
        let total: u32 = counts.counts.iter().flatten().sum();
        assert_eq!(
            total, 4,
            "the target, outside and non-finite points are not counted"
        );
    }

    #[test]
    fn several_targets_count_like_each_alone() {
        let params = Params::default();
        let rois: Vec<Roi> = [[0.0, 0.0, 0.0], [0.05, 0.0, 0.01], [0.5, 0.5, 0.5]]
            .into_iter()
            .map(|center| {
                Roi::new(
                    TargetBox::new(center, [0.03, 0.03, 0.04]).expect("t"),
                    &params,
                )
            })
            .collect();
        let points: Vec<[f32; 3]> = (0..20_000)
            .map(|i| {
                let f = i as f32;
                [
                    ((f * 0.618).fract() - 0.3) * 0.3,
                    ((f * 0.414).fract() - 0.3) * 0.3,
                    ((f * 0.732).fract() - 0.3) * 0.3,
                ]
            })
            .collect();
        let together = count_points_for_targets(&rois, &points);
        for (roi, counts) in rois.iter().zip(&together) {
            assert_eq!(*counts, count_points(roi, &points));
        }
        assert!(together[0].counts.iter().flatten().sum::<u32>() > 0);
        assert!(count_points_for_targets(&[], &points).is_empty());
    }
}
