//! What a float32 format (STL, binary or ASCII) keeps of a solid.
//!
//! STL stores every coordinate as an IEEE float32. A solid far from the origin (a row at
//! z = 1e7 with 0.1 steps) or beyond float32's range (z = 1e38) is not the same solid once
//! rounded: rows merge, coordinates become infinite. A writer must not report success for a
//! file that no longer is what it reports, so the float32 image of a mesh is checked here —
//! used vertices that become one point, non-finite coordinates, and the signed volume of the
//! rounded mesh against the double-precision one — and, when that fails, the mesh can be
//! re-centred along the axis (the offset recorded and announced by the caller).

use crate::mesh::PolyMesh;

/// Options of the float32 check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Float32Options {
    /// Largest relative change of the signed volume that rounding may cause. Rounding moves a
    /// vertex by at most 2⁻²⁴ of its largest coordinate, which changes the volume of a
    /// well-placed solid by ~1e-7 (fran_cut: 2.7e-8); beyond 1e-5 (the default) the rounding
    /// has changed the shape.
    pub volume_tolerance: f64,
}

impl Default for Float32Options {
    fn default() -> Self {
        Float32Options { volume_tolerance: 1e-5 }
    }
}

/// The float32 image of a mesh compared with the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Float32Report {
    /// Used vertices whose float32 coordinates are not finite.
    pub non_finite: usize,
    /// Used vertices at distinct double positions that share a float32 position with another.
    pub merged: usize,
    /// Signed volume of the mesh (fan triangulation, doubles).
    pub volume: f64,
    /// Signed volume of the rounded mesh.
    pub volume_f32: f64,
}

impl Float32Report {
    /// Relative volume change `|V32 − V| / |V|`.
    pub fn volume_change(&self) -> f64 {
        if self.volume == 0.0 {
            if self.volume_f32 == 0.0 { 0.0 } else { f64::INFINITY }
        } else {
            ((self.volume_f32 - self.volume) / self.volume).abs()
        }
    }
    /// The rounded mesh is the same solid: nothing merged, nothing infinite, volume kept.
    pub fn faithful(&self, opts: &Float32Options) -> bool {
        self.non_finite == 0 && self.merged == 0 && self.volume_change() <= opts.volume_tolerance
    }
}

fn round(p: [f64; 3], offset: [f64; 3]) -> [f32; 3] {
    [(p[0] - offset[0]) as f32, (p[1] - offset[1]) as f32, (p[2] - offset[2]) as f32]
}

fn signed_volume(mesh: &PolyMesh, pos: impl Fn(usize) -> [f64; 3]) -> f64 {
    let mut v = 0.0;
    for f in mesh.faces.iter() {
        let a = pos(f[0] as usize);
        for k in 1..f.len().saturating_sub(1) {
            let (b, c) = (pos(f[k] as usize), pos(f[k + 1] as usize));
            v += a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
        }
    }
    v / 6.0
}

/// Checks what storing `mesh − offset` in float32 keeps.
pub fn check_float32(mesh: &PolyMesh, offset: [f64; 3]) -> Float32Report {
    let mut used = vec![false; mesh.positions.len()];
    for f in mesh.faces.iter() {
        for &v in f {
            used[v as usize] = true;
        }
    }
    let mut keys: Vec<([u32; 3], u32)> = Vec::new();
    let mut non_finite = 0;
    for (k, &p) in mesh.positions.iter().enumerate() {
        if !used[k] {
            continue;
        }
        let q = round(p, offset);
        if q.iter().any(|x| !x.is_finite()) {
            non_finite += 1;
        }
        // +0 and −0 are one point.
        keys.push((q.map(|x| if x == 0.0 { 0 } else { x.to_bits() }), k as u32));
    }
    keys.sort_unstable();
    let merged = keys.windows(2).filter(|w| w[0].0 == w[1].0 && mesh.positions[w[0].1 as usize] != mesh.positions[w[1].1 as usize]).count();
    let shifted = |k: usize| {
        let p = mesh.positions[k];
        [p[0] - offset[0], p[1] - offset[1], p[2] - offset[2]]
    };
    let volume = signed_volume(mesh, shifted);
    let volume_f32 = signed_volume(mesh, |k| round(mesh.positions[k], offset).map(f64::from));
    Float32Report { non_finite, merged, volume, volume_f32 }
}

/// The offset along z that centres the used vertices' height range on 0 (the axis stays at
/// x = y = 0, so only the height moves), rounded to a float32 value so it reads back exactly.
pub fn centring_offset(mesh: &PolyMesh) -> [f64; 3] {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for f in mesh.faces.iter() {
        for &v in f {
            let z = mesh.positions[v as usize][2];
            lo = lo.min(z);
            hi = hi.max(z);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return [0.0; 3];
    }
    [0.0, 0.0, f64::from((0.5 * lo + 0.5 * hi) as f32)]
}

/// Moves every position by `−offset`.
pub fn shift(mesh: &mut PolyMesh, offset: [f64; 3]) {
    for p in &mut mesh.positions {
        *p = [p[0] - offset[0], p[1] - offset[1], p[2] - offset[2]];
    }
}

/// A mesh re-centred for a float32 file: the offset subtracted from every position and the
/// check that made it necessary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shifted {
    /// Subtracted from every position (only z moves).
    pub offset: [f64; 3],
    /// The float32 image before the shift.
    pub before: Float32Report,
}

impl Shifted {
    /// The warning a writer gives (after the file name), heights in `units`.
    pub fn warning(&self, units: &str) -> String {
        format!(
            "STL stores float32, which cannot hold these heights ({} vertices would merge, volume change {:.1e}); heights are stored shifted by {} {units} (stored z = z − {}), recorded as stl_offset in the report",
            self.before.merged,
            self.before.volume_change(),
            crate::scan::Num(-self.offset[2]),
            crate::scan::Num(self.offset[2])
        )
    }
}

/// A solid that float32 cannot hold even re-centred (the image after re-centring).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("STL stores float32 coordinates, which cannot hold this solid even re-centred ({} vertices merge, {} coordinates overflow, volume changes by {:.1e}): write .ply, .obj or .off (doubles) instead", .0.merged, .0.non_finite, .0.volume_change())]
pub struct NotFloat32(pub Float32Report);

/// Places a mesh for STL: unchanged when float32 holds it, else shifted along the axis when
/// that makes it hold (the shift is applied to `mesh` and returned), else refused.
pub fn place_for_stl(mesh: &mut PolyMesh, opts: &Float32Options) -> Result<Option<Shifted>, NotFloat32> {
    let before = check_float32(mesh, [0.0; 3]);
    if before.faithful(opts) {
        return Ok(None);
    }
    let offset = centring_offset(mesh);
    let after = check_float32(mesh, offset);
    if offset != [0.0; 3] && after.faithful(opts) {
        shift(mesh, offset);
        return Ok(Some(Shifted { offset, before }));
    }
    Err(NotFloat32(after))
}

/// For formats that hold doubles exactly (3MF's decimal text) but whose common readers keep
/// float32 (lib3mf, most slicers): the warning (after the file name) when float32 cannot hold
/// the mesh, else `None`. The file is still written, exact.
pub fn float32_reader_warning(mesh: &PolyMesh, opts: &Float32Options) -> Option<String> {
    let r = check_float32(mesh, [0.0; 3]);
    (!r.faithful(opts)).then(|| {
        format!(
            "3MF holds these coordinates exactly, but readers that keep float32 (lib3mf, most slicers) will see {} vertices merge, {} coordinates overflow and the volume change by {:.1e}",
            r.merged,
            r.non_finite,
            r.volume_change()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra(z: f64, h: f64) -> PolyMesh {
        let mut m = PolyMesh { positions: vec![[0.0, 0.0, z], [1.0, 0.0, z], [0.0, 1.0, z], [0.0, 0.0, z + h]], ..Default::default() };
        for f in [[0u32, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]] {
            m.faces.push(&f);
        }
        m
    }

    #[test]
    fn a_well_placed_solid_is_kept() {
        let r = check_float32(&tetra(0.0, 1.0), [0.0; 3]);
        assert!(r.faithful(&Float32Options::default()), "{r:?}");
        assert!((r.volume - 1.0 / 6.0).abs() < 1e-15);
    }

    #[test]
    fn far_rows_merge_and_recentring_restores_them() {
        let m = tetra(1e7, 0.1);
        let r = check_float32(&m, [0.0; 3]);
        assert!(!r.faithful(&Float32Options::default()), "{r:?}");
        let off = centring_offset(&m);
        let r = check_float32(&m, off);
        assert!(r.faithful(&Float32Options::default()), "{r:?}");
        assert!((r.volume - 0.1 / 6.0).abs() < 1e-9, "{r:?}");
    }

    #[test]
    fn beyond_float32_range_is_non_finite() {
        let r = check_float32(&tetra(0.0, 1e39), [0.0; 3]);
        assert_eq!(r.non_finite, 1);
        assert!(!r.faithful(&Float32Options::default()));
    }
}
