//! Volume identities of the per-ray Booleans on two real scans of one grid:
//! `cargo run --release --example interval_identities -- A B` (any scans `reconstruct` reads,
//! same grid). Prints each result's grade and volume and the two identities' defects.

use orgmesh::geometry::CylFrame;
use orgmesh::io::import::ImportOptions;
use orgmesh::io::scan_file::{read_scan_with, MetaPatch};
use orgmesh::solid::{IntervalSolid, SolidOptions};
use orgmesh::{analyze, reconstruct, ReconstructOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [a, b] = args.as_slice() else {
        eprintln!("usage: interval_identities A B");
        std::process::exit(2);
    };
    let read = |p: &str| read_scan_with(std::path::Path::new(p), None, &MetaPatch::default(), &ImportOptions::default()).map(|(s, _)| s);
    let (sa, sb) = (read(a)?, read(b)?);
    let opts = ReconstructOptions::default();
    let (ra, rb) = (reconstruct(&sa, &opts)?, reconstruct(&sb, &opts)?);
    let g = ra.placement.grid;
    let frame = CylFrame::new(&ra.placement);
    let ia = IntervalSolid::object(g, ra.intervals().outer)?;
    let ib = IntervalSolid::object(g, rb.intervals().outer)?;
    let vol = |s: &IntervalSolid, name: &str| -> Result<f64, Box<dyn std::error::Error>> {
        let m = s.assemble(&ra.topology, &frame, None, &SolidOptions::default())?;
        let r = analyze(&m);
        println!("{name:>6}: {:?}, {} components, {} faces, volume {:.6}", r.condition, r.components, r.faces, r.volume);
        Ok(r.volume)
    };
    let (va, vb) = (vol(&ia, "A")?, vol(&ib, "B")?);
    let d = vol(&ia.difference(&ib)?, "A − B")?;
    let i = vol(&ia.intersection(&ib)?, "A ∩ B")?;
    let u = vol(&ia.union(&ib)?, "A ∪ B")?;
    let crossing = ra.intervals().outer.iter().zip(rb.intervals().outer).filter(|(x, y)| x != y).count();
    println!("samples where the radii differ: {crossing} of {}", g.samples());
    println!("vol(A − B) + vol(A ∩ B) − vol(A) = {:.3e} (relative {:.3e})", d + i - va, (d + i - va) / va);
    println!("vol(A ∪ B) + vol(A ∩ B) − vol(A) − vol(B) = {:.3e} (relative {:.3e})", u + i - va - vb, (u + i - va - vb) / va.max(vb));
    Ok(())
}
