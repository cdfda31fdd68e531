//! Reading a D435-sized cloud (407,040 points with rgb) from memory: binary PCD, binary PLY
//! and binary_compressed PCD, next to a plain copy of the same bytes.

mod common;

use common::d435_sized_coloured_cloud;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pushdrag::formats::pcd::{PcdEncoding, read_pcd, write_pcd};
use pushdrag::formats::ply::{read_ply, write_ply};
use std::hint::black_box;

fn formats(c: &mut Criterion) {
    let cloud = d435_sized_coloured_cloud();
    let pcd_binary = write_pcd(&cloud, PcdEncoding::Binary);
    let pcd_compressed = write_pcd(&cloud, PcdEncoding::BinaryCompressed);
    let ply_binary = write_ply(&cloud);
    let decompressed_bytes = (cloud.len() * 16) as u64;

    let mut group = c.benchmark_group("read_407040_points");
    group.throughput(Throughput::Bytes(pcd_binary.len() as u64));
    group.bench_function("memcpy_pcd_binary_bytes", |b| {
        b.iter(|| black_box(&pcd_binary).to_vec())
    });
    group.bench_function("pcd_binary", |b| {
        b.iter(|| read_pcd(black_box(&pcd_binary)).map(|f| f.cloud.len()))
    });
    group.throughput(Throughput::Bytes(ply_binary.len() as u64));
    group.bench_function("memcpy_ply_binary_bytes", |b| {
        b.iter(|| black_box(&ply_binary).to_vec())
    });
    group.bench_function("ply_binary", |b| {
        b.iter(|| read_ply(black_box(&ply_binary)).map(|f| f.cloud.len()))
    });
    // Throughput of binary_compressed is counted in decompressed bytes.
    group.throughput(Throughput::Bytes(decompressed_bytes));
    group.bench_function("pcd_binary_compressed", |b| {
        b.iter(|| read_pcd(black_box(&pcd_compressed)).map(|f| f.cloud.len()))
    });
    group.finish();
}

criterion_group!(benches, formats);
criterion_main!(benches);
