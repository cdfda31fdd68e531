//! Shared types of every layer: block names, layers, the target box, block counts, parameters,
//! point clouds.
//!
//! All geometry is in metres in the RoI frame: `x` to the robot's right, `y` away from the
//! robot towards the table ("rear"), `z` up.

mod cloud;
pub mod lanes;
mod params;

pub use cloud::{Cloud, pack_rgb, unpack_rgb};
pub use params::{
    PARAM_SPECS, ParamError, ParamGroup, ParamKey, ParamKind, ParamSpec, ParamValue, Params,
};

use nalgebra::{Point3, Vector3};
use std::fmt;
use std::str::FromStr;

/// Metres as millimetres rounded to 0.1 mm, without a negative zero (for display).
pub fn millimetres(metres: f64) -> f64 {
    (metres * 10_000.0).round() / 10.0 + 0.0
}

/// Millimetres with one decimal, as text without the unit (`12.5`).
pub fn millimetres_text(metres: f64) -> String {
    format!("{:.1}", millimetres(metres))
}

/// Column of a block in a layer's 3x3 grid, along x.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Column {
    /// Left, towards −x.
    L,
    /// Centre.
    C,
    /// Right, towards +x.
    R,
}

/// Row of a block in a layer's 3x3 grid, along y.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Row {
    /// Front, towards −y (the robot's side).
    F,
    /// Centre.
    C,
    /// Rear, towards +y (the table's side).
    R,
}

impl Column {
    /// −1, 0 or +1: the block's step along x from the centre column.
    pub fn step(self) -> i8 {
        match self {
            Column::L => -1,
            Column::C => 0,
            Column::R => 1,
        }
    }
    fn letter(self) -> char {
        match self {
            Column::L => 'L',
            Column::C => 'C',
            Column::R => 'R',
        }
    }
}

impl Row {
    /// −1, 0 or +1: the block's step along y from the centre row.
    pub fn step(self) -> i8 {
        match self {
            Row::F => -1,
            Row::C => 0,
            Row::R => 1,
        }
    }
    fn letter(self) -> char {
        match self {
            Row::F => 'F',
            Row::C => 'C',
            Row::R => 'R',
        }
    }
}

/// A block of a layer, named `{column}_{row}` (`L_F` … `R_R`, the central one `C_C`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BlockName {
    pub column: Column,
    pub row: Row,
}

impl BlockName {
    pub const L_F: BlockName = BlockName::new(Column::L, Row::F);
    pub const C_F: BlockName = BlockName::new(Column::C, Row::F);
    pub const R_F: BlockName = BlockName::new(Column::R, Row::F);
    pub const L_C: BlockName = BlockName::new(Column::L, Row::C);
    pub const C_C: BlockName = BlockName::new(Column::C, Row::C);
    pub const R_C: BlockName = BlockName::new(Column::R, Row::C);
    pub const L_R: BlockName = BlockName::new(Column::L, Row::R);
    pub const C_R: BlockName = BlockName::new(Column::C, Row::R);
    pub const R_R: BlockName = BlockName::new(Column::R, Row::R);

    /// The nine blocks in the output order of the `plan` contract (row by row, front first);
    /// `ALL[b.index()] == b`.
    pub const ALL: [BlockName; 9] = [
        Self::L_F,
        Self::C_F,
        Self::R_F,
        Self::L_C,
        Self::C_C,
        Self::R_C,
        Self::L_R,
        Self::C_R,
        Self::R_R,
    ];

    /// The eight non-central blocks in ring order, closing back to `C_F`.
    pub const RING: [BlockName; 8] = [
        Self::C_F,
        Self::R_F,
        Self::R_C,
        Self::R_R,
        Self::C_R,
        Self::L_R,
        Self::L_C,
        Self::L_F,
    ];

    /// The open chain the drag direction is chosen from (the rear row, by the table, is skipped).
    pub const DRAG_CHAIN: [BlockName; 5] = [Self::L_C, Self::L_F, Self::C_F, Self::R_F, Self::R_C];

    pub const fn new(column: Column, row: Row) -> Self {
        BlockName { column, row }
    }

    /// Position in [`BlockName::ALL`].
    pub fn index(self) -> usize {
        let column = (self.column.step() + 1) as usize;
        let row = (self.row.step() + 1) as usize;
        row * 3 + column
    }
}

impl fmt::Display for BlockName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}_{}", self.column.letter(), self.row.letter())
    }
}

/// A string that is not one of the nine block names.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown block `{0}` (blocks are L_F, C_F, R_F, L_C, C_C, R_C, L_R, C_R, R_R)")]
pub struct UnknownBlock(pub String);

impl FromStr for BlockName {
    type Err = UnknownBlock;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        BlockName::ALL
            .into_iter()
            .find(|block| block.to_string() == text)
            .ok_or_else(|| UnknownBlock(text.to_owned()))
    }
}

/// One of the four layers of the region of interest, numbered top to bottom.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Layer {
    /// Layer 1, above the fruit: the drag stage looks here.
    Above,
    /// Layer 2, the fruit's upper half.
    Upper,
    /// Layer 3, the fruit's lower half.
    Lower,
    /// Layer 4, below the fruit: the horizontal push looks here.
    Below,
}

impl Layer {
    /// Layers 1..4 in order.
    pub const ALL: [Layer; 4] = [Layer::Above, Layer::Upper, Layer::Lower, Layer::Below];

    /// 1 to 4, as in the paper.
    pub fn number(self) -> u8 {
        self.index() as u8 + 1
    }

    /// 0 to 3: position in [`Layer::ALL`].
    pub fn index(self) -> usize {
        match self {
            Layer::Above => 0,
            Layer::Upper => 1,
            Layer::Lower => 2,
            Layer::Below => 3,
        }
    }

    pub fn from_number(number: u8) -> Option<Layer> {
        Layer::ALL.get(usize::from(number).checked_sub(1)?).copied()
    }
}

/// The detected target: an axis-aligned box in the RoI frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetBox {
    pub center: Point3<f64>,
    pub size: Vector3<f64>,
}

/// A target box that cannot be planned for.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TargetError {
    #[error("target centre {0:?} is not finite")]
    CenterNotFinite([f64; 3]),
    #[error("target size {0:?} must be finite and greater than 0 on every axis")]
    SizeNotPositive([f64; 3]),
}

impl TargetBox {
    /// A validated target box.
    pub fn new(center: [f64; 3], size: [f64; 3]) -> Result<TargetBox, TargetError> {
        if !center.iter().all(|v| v.is_finite()) {
            return Err(TargetError::CenterNotFinite(center));
        }
        if !size.iter().all(|v| v.is_finite() && *v > 0.0) {
            return Err(TargetError::SizeNotPositive(size));
        }
        Ok(TargetBox {
            center: Point3::from(center),
            size: Vector3::from(size),
        })
    }

    /// Height of the fruit's top face.
    pub fn top(&self) -> f64 {
        self.center.z + self.size.z / 2.0
    }

    /// Height of the fruit's bottom face.
    pub fn bottom(&self) -> f64 {
        self.center.z - self.size.z / 2.0
    }

    pub fn min(&self) -> Point3<f64> {
        self.center - self.size / 2.0
    }

    pub fn max(&self) -> Point3<f64> {
        self.center + self.size / 2.0
    }

    /// Whether the box holds `point`, half-open like the blocks (a point on its max face
    /// lies outside).
    pub fn contains(&self, point: &Point3<f64>) -> bool {
        within_half_open(&self.min(), &self.max(), point)
    }
}

/// Half-open containment `[min, max)` on each axis: the one box test of counting, recording
/// and contacts, so a point belongs to at most one of two boxes that touch.
pub fn within_half_open(min: &Point3<f64>, max: &Point3<f64>, point: &Point3<f64>) -> bool {
    (0..3).all(|axis| point[axis] >= min[axis] && point[axis] < max[axis])
}

/// Points counted in each of the 36 blocks, `[layer.index()][block.index()]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BlockCounts {
    pub counts: [[u32; 9]; 4],
}

impl BlockCounts {
    pub fn get(&self, layer: Layer, block: BlockName) -> u32 {
        self.counts[layer.index()][block.index()]
    }

    pub fn set(&mut self, layer: Layer, block: BlockName, count: u32) {
        self.counts[layer.index()][block.index()] = count;
    }

    /// A block is occupied when it holds at least `min_points` points.
    pub fn is_occupied(&self, layer: Layer, block: BlockName, min_points: u32) -> bool {
        self.get(layer, block) >= min_points
    }

    /// Counts for a pure occupancy pattern: `min_points` for each listed block, 0 elsewhere.
    pub fn from_occupied(occupied: &[(Layer, BlockName)], min_points: u32) -> BlockCounts {
        let mut counts = BlockCounts::default();
        for &(layer, block) in occupied {
            counts.set(layer, block, min_points);
        }
        counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_names_round_trip_and_index_matches_output_order() {
        for (position, block) in BlockName::ALL.into_iter().enumerate() {
            assert_eq!(block.index(), position);
            assert_eq!(block.to_string().parse::<BlockName>(), Ok(block));
        }
        assert_eq!(BlockName::L_F.to_string(), "L_F");
        assert_eq!(BlockName::R_R.to_string(), "R_R");
        assert!("X_Y".parse::<BlockName>().is_err());
        assert!("c_c".parse::<BlockName>().is_err());
    }

    #[test]
    fn ring_and_chain_are_the_design_orders() {
        let ring: Vec<String> = BlockName::RING.iter().map(|b| b.to_string()).collect();
        assert_eq!(
            ring,
            ["C_F", "R_F", "R_C", "R_R", "C_R", "L_R", "L_C", "L_F"]
        );
        let chain: Vec<String> = BlockName::DRAG_CHAIN
            .iter()
            .map(|b| b.to_string())
            .collect();
        assert_eq!(chain, ["L_C", "L_F", "C_F", "R_F", "R_C"]);
    }

    #[test]
    fn layers_number_one_to_four() {
        for (position, layer) in Layer::ALL.into_iter().enumerate() {
            assert_eq!(usize::from(layer.number()), position + 1);
            assert_eq!(Layer::from_number(layer.number()), Some(layer));
        }
        assert_eq!(Layer::from_number(0), None);
        assert_eq!(Layer::from_number(5), None);
    }

    #[test]
    fn target_box_rejects_bad_geometry() {
        assert!(TargetBox::new([0.0; 3], [0.03, 0.03, 0.04]).is_ok());
        assert!(TargetBox::new([f64::NAN, 0.0, 0.0], [0.03, 0.03, 0.04]).is_err());
        assert!(TargetBox::new([0.0; 3], [0.03, 0.0, 0.04]).is_err());
        assert!(TargetBox::new([0.0; 3], [0.03, -0.01, 0.04]).is_err());
        assert!(TargetBox::new([0.0; 3], [0.03, f64::INFINITY, 0.04]).is_err());
    }
}
