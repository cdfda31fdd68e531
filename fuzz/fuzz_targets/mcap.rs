//! MCAP bag reader: never panics; the frames of a bag that parses round-trip through the
//! ROS 2 bag writer.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use pushdrag::formats::bag::{FrameToWrite, read_bag, write_bag};

fuzz_target!(|data: &[u8]| {
    if let Ok(bag) = read_bag(data, None) {
        let frames: Vec<FrameToWrite<'_>> = bag
            .frames
            .iter()
            .map(|frame| FrameToWrite {
                cloud: &frame.cloud,
                detections: &frame.detections,
            })
            .collect();
        let bytes = write_bag(&frames, "/points", "/detections").expect("writes");
        let again = read_bag(&bytes, None).expect("own output reads");
        assert_eq!(again.frames.len(), bag.frames.len());
        for (read, written) in again.frames.iter().zip(&bag.frames) {
            common::assert_same_cloud(&read.cloud, &written.cloud);
        }
    }
});
