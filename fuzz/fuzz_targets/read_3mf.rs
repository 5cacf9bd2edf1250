#![no_main]
//! Fuzz target: the 3MF reader (zip, relationships, model XML) must return Ok or Err for any
//! input, never panic, hang or allocate past the read limits.
use libfuzzer_sys::fuzz_target;
use orgmesh::io::MeshFormat;

fuzz_target!(|data: &[u8]| {
    let _ = orgmesh::io::read_mesh_bytes(data, MeshFormat::ThreeMf);
    let _ = MeshFormat::sniff(data);
});
