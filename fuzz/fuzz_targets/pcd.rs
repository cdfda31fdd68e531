//! PCD reader: never panics; a file that parses round-trips through every encoding.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use pushdrag::formats::pcd::{PcdEncoding, read_pcd, write_pcd};

fuzz_target!(|data: &[u8]| {
    if let Ok(file) = read_pcd(data) {
        for encoding in [
            PcdEncoding::Ascii,
            PcdEncoding::Binary,
            PcdEncoding::BinaryCompressed,
        ] {
            let again = read_pcd(&write_pcd(&file.cloud, encoding)).expect("own output reads");
            common::assert_same_cloud(&again.cloud, &file.cloud);
        }
    }
});
