//! The point cloud every reader produces: positions, optional colours, optional organization.

/// A point cloud: about 15 bytes a point (f32 x3 positions, u8 x3 colours when present).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Cloud {
    /// Positions in the cloud's frame, NaN where a sensor had no depth.
    pub positions: Vec<[f32; 3]>,
    /// One colour per position, when the source had colour.
    pub colours: Option<Vec<[u8; 3]>>,
    /// `(width, height)` for an organized cloud (row-major, `height` > 1 or a declared image).
    pub organized: Option<(u32, u32)>,
    /// The sensor frame the positions are in (`header.frame_id` in ROS), empty when unknown.
    pub frame_id: String,
    /// Acquisition time in nanoseconds since the Unix epoch, when known.
    pub timestamp_ns: Option<u64>,
}

impl Cloud {
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Points whose x, y and z are all finite.
    pub fn finite_count(&self) -> usize {
        self.positions
            .iter()
            .filter(|p| p.iter().all(|v| v.is_finite()))
            .count()
    }

    /// `(min, max)` over the finite points, `None` when there is none.
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let mut finite = self
            .positions
            .iter()
            .filter(|p| p.iter().all(|v| v.is_finite()));
        let first = *finite.next()?;
        Some(finite.fold((first, first), |(mut low, mut high), p| {
            for axis in 0..3 {
                low[axis] = low[axis].min(p[axis]);
                high[axis] = high[axis].max(p[axis]);
            }
            (low, high)
        }))
    }

    /// `(width, height)`: the organization, or `(points, 1)` for an unorganized cloud.
    pub fn dimensions(&self) -> (u64, u64) {
        match self.organized {
            Some((width, height)) => (u64::from(width), u64::from(height)),
            None => (self.positions.len() as u64, 1),
        }
    }
}

/// Packs 8-bit r, g, b into the 32-bit `0x00RRGGBB` layout PCL and ROS use for `rgb`.
pub fn pack_rgb(colour: [u8; 3]) -> u32 {
    (u32::from(colour[0]) << 16) | (u32::from(colour[1]) << 8) | u32::from(colour[2])
}

/// The inverse of [`pack_rgb`] (an alpha byte in the top 8 bits is ignored).
pub fn unpack_rgb(packed: u32) -> [u8; 3] {
    [(packed >> 16) as u8, (packed >> 8) as u8, packed as u8]
}
