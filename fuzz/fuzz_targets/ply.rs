//! PLY reader: never panics; a file that parses round-trips through the writer.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use pushdrag::formats::ply::{read_ply, write_ply};

fuzz_target!(|data: &[u8]| {
    if let Ok(file) = read_ply(data) {
        let again = read_ply(&write_ply(&file.cloud)).expect("own output reads");
        common::assert_same_cloud(&again.cloud, &file.cloud);
    }
});
