#![no_main]
//! Fuzz target: the Cyberware reader must return Ok or Err for any input (both window
//! settings), never panic, hang or allocate beyond what the data can hold.
use libfuzzer_sys::fuzz_target;
use orgmesh::io::cyberware::{read_cyberware_bytes, CyberwareOptions};

fuzz_target!(|data: &[u8]| {
    for window in [false, true] {
        let _ = read_cyberware_bytes(data, &CyberwareOptions { window });
    }
});
