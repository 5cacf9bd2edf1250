#![no_main]
//! Fuzz target: the obj reader must return Ok or Err for any input, never panic or hang.
use libfuzzer_sys::fuzz_target;
use orgmesh::io::MeshFormat;

fuzz_target!(|data: &[u8]| {
    let _ = orgmesh::io::read_mesh_bytes(data, MeshFormat::Obj);
});
