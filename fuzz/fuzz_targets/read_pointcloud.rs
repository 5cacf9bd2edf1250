#![no_main]
//! Fuzz target: the point-cloud readers (PLY vertices, XYZ/PTS, PCD) and the binning must
//! return Ok or Err for any input, never panic.
use libfuzzer_sys::fuzz_target;
use orgmesh::io::pointcloud::{bin_points, read_cloud_bytes, BinOptions, CloudFormat};

fuzz_target!(|data: &[u8]| {
    for f in [CloudFormat::Ply, CloudFormat::Xyz, CloudFormat::Pcd] {
        if let Ok(cloud) = read_cloud_bytes(data, f) {
            // Bounded grid so a hostile cloud cannot make the fuzzer allocate gigabytes.
            let _ = bin_points(&cloud, &BinOptions { max_samples: 1 << 16, ..BinOptions::default() });
        }
    }
});
