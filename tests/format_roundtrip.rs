//! Write -> read equality on random clouds with NaNs and colours, for every encoding written.

use proptest::prelude::*;
use pushdrag::formats::bag::{FrameToWrite, read_bag, write_bag};
use pushdrag::formats::pcd::{PcdEncoding, read_pcd, write_pcd};
use pushdrag::formats::ply::{read_ply, write_ply};
use pushdrag::model::Cloud;

fn coordinate() -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => -1000.0f32..1000.0,
        1 => Just(f32::NAN),
        1 => prop::num::f32::NORMAL | prop::num::f32::SUBNORMAL | prop::num::f32::ZERO,
    ]
}

fn cloud_strategy() -> impl Strategy<Value = Cloud> {
    (1usize..40, 1usize..6, any::<bool>(), any::<bool>()).prop_flat_map(
        |(width, height, coloured, organized)| {
            let points = width * height;
            (
                prop::collection::vec(prop::array::uniform3(coordinate()), points),
                prop::collection::vec(prop::array::uniform3(any::<u8>()), points),
            )
                .prop_map(move |(positions, colours)| Cloud {
                    positions,
                    colours: coloured.then_some(colours),
                    organized: (organized && height > 1).then_some((width as u32, height as u32)),
                    ..Cloud::default()
                })
        },
    )
}

/// Bitwise equality of positions (every NaN the writer sees is the canonical one).
fn same_positions(read: &[[f32; 3]], written: &[[f32; 3]]) -> bool {
    read.len() == written.len()
        && read.iter().zip(written).all(|(a, b)| {
            (0..3).all(|axis| {
                a[axis].to_bits() == b[axis].to_bits() || (a[axis].is_nan() && b[axis].is_nan())
            })
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn pcd_round_trips_in_every_encoding(cloud in cloud_strategy()) {
        for encoding in [PcdEncoding::Ascii, PcdEncoding::Binary, PcdEncoding::BinaryCompressed] {
            let file = read_pcd(&write_pcd(&cloud, encoding)).map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert!(same_positions(&file.cloud.positions, &cloud.positions), "{:?}", encoding);
            prop_assert_eq!(&file.cloud.colours, &cloud.colours);
            prop_assert_eq!(file.cloud.organized, cloud.organized);
            prop_assert_eq!(file.encoding.as_str(), encoding.as_str());
        }
    }

    #[test]
    fn ply_round_trips(cloud in cloud_strategy()) {
        let file = read_ply(&write_ply(&cloud)).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(same_positions(&file.cloud.positions, &cloud.positions));
        prop_assert_eq!(&file.cloud.colours, &cloud.colours);
        prop_assert_eq!(file.cloud.organized, cloud.organized);
    }

    #[test]
    fn mcap_round_trips(cloud in cloud_strategy(), stamp in 0u64..2_147_483_648_000_000_000) {
        // ROS 2 stamps hold seconds in an int32: up to 2038.
        let cloud = Cloud { frame_id: "camera".to_owned(), timestamp_ns: Some(stamp), ..cloud };
        let frames = [FrameToWrite { cloud: &cloud, detections: &[] }];
        let bytes = write_bag(&frames, "/points", "/detections").map_err(|e| TestCaseError::fail(e.to_string()))?;
        let bag = read_bag(&bytes, None).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(bag.frames.len(), 1);
        let read = &bag.frames[0].cloud;
        prop_assert!(same_positions(&read.positions, &cloud.positions));
        prop_assert_eq!(&read.colours, &cloud.colours);
        prop_assert_eq!(read.organized, cloud.organized);
        prop_assert_eq!(read.timestamp_ns, Some(stamp));
        prop_assert_eq!(&read.frame_id, "camera");
    }
}
