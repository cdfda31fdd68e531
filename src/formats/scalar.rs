//! Scalar value types shared by PCD fields, PLY properties and PointCloud2 fields.

/// A numeric type as stored in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Scalar {
    pub fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }

    /// The value at the start of `bytes` as f64; `bytes` must hold at least [`Scalar::size`].
    #[inline]
    pub fn read_f64(self, bytes: &[u8], big_endian: bool) -> f64 {
        macro_rules! read {
            ($ty:ty) => {{
                let mut raw = [0u8; std::mem::size_of::<$ty>()];
                raw.copy_from_slice(&bytes[..std::mem::size_of::<$ty>()]);
                if big_endian {
                    <$ty>::from_be_bytes(raw)
                } else {
                    <$ty>::from_le_bytes(raw)
                }
            }};
        }
        match self {
            Scalar::I8 => f64::from(read!(i8)),
            Scalar::U8 => f64::from(read!(u8)),
            Scalar::I16 => f64::from(read!(i16)),
            Scalar::U16 => f64::from(read!(u16)),
            Scalar::I32 => f64::from(read!(i32)),
            Scalar::U32 => f64::from(read!(u32)),
            Scalar::I64 => read!(i64) as f64,
            Scalar::U64 => read!(u64) as f64,
            Scalar::F32 => f64::from(read!(f32)),
            Scalar::F64 => read!(f64),
        }
    }

    /// The value as f32 (the fast path for the usual f32 coordinates).
    #[inline]
    pub fn read_f32(self, bytes: &[u8], big_endian: bool) -> f32 {
        if self == Scalar::F32 {
            let raw = [bytes[0], bytes[1], bytes[2], bytes[3]];
            if big_endian {
                f32::from_be_bytes(raw)
            } else {
                f32::from_le_bytes(raw)
            }
        } else {
            self.read_f64(bytes, big_endian) as f32
        }
    }

    /// The low 32 bits of the value's bit pattern (packed `rgb` is stored as F4, U4 or I4).
    #[inline]
    pub fn read_bits(self, bytes: &[u8], big_endian: bool) -> u32 {
        let size = self.size().min(4);
        let mut raw = [0u8; 4];
        raw[..size].copy_from_slice(&bytes[..size]);
        if big_endian {
            u32::from_be_bytes(raw) >> (8 * (4 - size))
        } else {
            u32::from_le_bytes(raw)
        }
    }
}

/// Colour channel from a stored value: integers as 0..255, reals as 0..1 (clamped).
pub fn colour_channel(scalar: Scalar, value: f64) -> u8 {
    let scaled = match scalar {
        Scalar::F32 | Scalar::F64 => value * 255.0,
        _ => value,
    };
    if scaled.is_nan() {
        0
    } else {
        scaled.round().clamp(0.0, 255.0) as u8
    }
}
