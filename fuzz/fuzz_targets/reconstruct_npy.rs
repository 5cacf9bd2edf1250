#![no_main]
//! Fuzz target: any NPY the reader accepts (kept small) must reconstruct to a valid solid or
//! give an error — never panic, and never an invalid mesh.
use libfuzzer_sys::fuzz_target;
use orgmesh::{reconstruct, Mode, ReconstructError, ReconstructOptions, Scan, ScanMeta};

fuzz_target!(|data: &[u8]| {
    let Ok(m) = orgmesh::io::read_npy_bytes(data) else { return };
    if m.rows * m.cols > 4096 {
        return;
    }
    let Ok(scan) = Scan::new(m.rows, m.cols, m.data, ScanMeta::default()) else { return };
    for mode in [Mode::Object, Mode::Scene] {
        match reconstruct(&scan, &ReconstructOptions { mode, ..Default::default() }) {
            Ok(rec) => assert!(rec.report.is_solid()),
            Err(ReconstructError::Invalid(r)) => panic!("invalid solid: {r:?}"),
            Err(_) => {}
        }
    }
});
