#![no_main]
//! Fuzz target: the npy reader must return Ok or Err for any input, never panic or hang.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = orgmesh::io::npy::read_npy_bytes(data);
    let _ = orgmesh::io::npy::read_npy_rgb_bytes(data);
});
