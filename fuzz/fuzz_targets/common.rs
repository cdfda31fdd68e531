//! What every fuzz target checks when its input parses: written back and read again, the
//! cloud is unchanged.

use pushdrag::model::Cloud;

pub fn assert_same_cloud(read: &Cloud, written: &Cloud) {
    assert_eq!(read.positions.len(), written.positions.len());
    for (a, b) in read.positions.iter().zip(&written.positions) {
        for axis in 0..3 {
            assert!(
                a[axis].to_bits() == b[axis].to_bits() || (a[axis].is_nan() && b[axis].is_nan()),
                "{a:?} != {b:?}"
            );
        }
    }
    assert_eq!(read.colours, written.colours);
    assert_eq!(read.organized, written.organized);
}
