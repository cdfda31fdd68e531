//! Lane-wise minimum and maximum for the SIMD-shaped loops of the counting kernels and the
//! bag summaries: written so that the compiler emits one `minps`/`maxps` lane each.

/// `value` when it is below `low`, else `low`: one `minps` lane, which keeps `low` for NaN.
#[inline(always)]
pub fn lower(value: f32, low: f32) -> f32 {
    if value < low { value } else { low }
}

/// `value` when it is above `high`, else `high`: one `maxps` lane, which keeps `high` for NaN.
#[inline(always)]
pub fn higher(value: f32, high: f32) -> f32 {
    if value > high { value } else { high }
}
