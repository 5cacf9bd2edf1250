#![no_main]
//! Fuzz target: the PNG and TIFF range-image readers must return Ok or Err, never panic.
use libfuzzer_sys::fuzz_target;
use orgmesh::io::depth::{read_depth_bytes, DepthOptions, ImageFormat};

fuzz_target!(|data: &[u8]| {
    for f in [ImageFormat::Png, ImageFormat::Tiff] {
        let _ = read_depth_bytes(data, f, &DepthOptions::default());
    }
});
