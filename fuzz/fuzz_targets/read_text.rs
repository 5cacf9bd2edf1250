#![no_main]
//! Fuzz target: the text reader must return Ok or Err for any input, never panic or hang.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = orgmesh::io::text::parse_text_bytes(data);
});
