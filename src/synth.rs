//! Analytic test scans with known volumes: surfaces of revolution, an off-axis ellipsoid, a
//! lobed vase, and the built-in demo scan. Used by the demo, the tests, the benchmarks and
//! the fixture generator.

use crate::scan::{ClosureSpec, Scan, ScanMeta};

/// A full-turn or sector scan of `r(θ, z)` with `rows` rows from `z0` to `z1`.
pub fn sample(rows: usize, cols: usize, z0: f64, z1: f64, sector_deg: Option<f64>, f: impl Fn(f64, f64) -> f64) -> Scan {
    let z_step = (z1 - z0) / (rows - 1) as f64;
    let (theta_step, closure) = match sector_deg {
        None => (360.0 / cols as f64, ClosureSpec::Full),
        Some(span) => (span / (cols - 1) as f64, ClosureSpec::Sector),
    };
    let meta = ScanMeta { theta_step_deg: Some(theta_step), z_step, z0, closure, ..ScanMeta::default() };
    Scan::from_fn(rows, cols, meta, |i, j| {
        let theta = (j as f64 * theta_step).to_radians();
        f(theta, z0 + i as f64 * z_step)
    })
    .expect("synthetic scans are well-formed")
}

/// Exact volume of the polyhedral solid of a surface of revolution `r(z)` sampled at `rows`
/// heights (object mode): a stack of frusta of regular polygons (or of sector polygons).
/// `A = (n/2) r² sin(2π/n)` for a full turn of `n` columns, `((C−1)/2) r² sin Δθ` for a sector.
pub fn revolution_volume(rows: usize, cols: usize, z0: f64, z1: f64, sector_deg: Option<f64>, r: impl Fn(f64) -> f64) -> f64 {
    let h = (z1 - z0) / (rows - 1) as f64;
    let k = match sector_deg {
        None => 0.5 * cols as f64 * (2.0 * std::f64::consts::PI / cols as f64).sin(),
        Some(span) => 0.5 * (cols - 1) as f64 * (span.to_radians() / (cols - 1) as f64).sin(),
    };
    (0..rows - 1)
        .map(|i| {
            let (a1, a2) = (k * r(z0 + i as f64 * h).powi(2), k * r(z0 + (i + 1) as f64 * h).powi(2));
            h / 3.0 * (a1 + a2 + (a1 * a2).sqrt())
        })
        .sum()
}

/// An ellipsoid `(x−cx)²/a² + y²/b² + z²/c² = 1` whose interior contains the axis segment
/// scanned; returns the radius along the ray of angle `θ` at height `z`.
pub fn ellipsoid_radius(a: f64, b: f64, c: f64, cx: f64, theta: f64, z: f64) -> f64 {
    let (ct, st) = (theta.cos(), theta.sin());
    let q = 1.0 - z * z / (c * c);
    let qa = ct * ct / (a * a) + st * st / (b * b);
    let qb = -2.0 * cx * ct / (a * a);
    let qc = cx * cx / (a * a) - q;
    (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa)
}

/// Volume of the same ellipsoid between heights `z0` and `z1`: every horizontal section is an
/// ellipse of area `π a b (1 − z²/c²)`, whatever the offset `cx`.
pub fn ellipsoid_slab_volume(a: f64, b: f64, c: f64, z0: f64, z1: f64) -> f64 {
    let f = |z: f64| z - z * z * z / (3.0 * c * c);
    std::f64::consts::PI * a * b * (f(z1) - f(z0))
}

/// A vase with `lobes` lobes: `r = (r0 + amp·sin(π z / h)) · (1 + eps·cos(lobes·θ))`, `z ∈ [0, h]`.
pub fn vase_radius(r0: f64, amp: f64, h: f64, eps: f64, lobes: f64, theta: f64, z: f64) -> f64 {
    (r0 + amp * (std::f64::consts::PI * z / h).sin()) * (1.0 + eps * (lobes * theta).cos())
}

/// Analytic volume of the full vase: `π (1 + eps²/2) ∫₀ʰ (r0 + amp sin(πz/h))² dz`
/// (valid for integer `lobes ≥ 1`).
pub fn vase_volume(r0: f64, amp: f64, h: f64, eps: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let integral = r0 * r0 * h + 4.0 * r0 * amp * h / pi + amp * amp * h / 2.0;
    pi * (1.0 + eps * eps / 2.0) * integral
}

/// The built-in demo scan: a five-lobed vase 120 mm tall on a 96 × 256 grid, with the kind of
/// defects real scans have — a dropout band where the laser was occluded, a few spikes, an
/// all-void top row — and a colour per sample.
pub fn demo_scan() -> Scan {
    let (rows, cols, h) = (96usize, 256usize, 120.0);
    let mut scan = sample(rows, cols, 0.0, h, None, |t, z| vase_radius(30.0, 12.0, h, 0.08, 5.0, t, z));
    let mut radii = scan.radii().to_vec();
    for i in 0..rows {
        for j in 0..cols {
            let k = i * cols + j;
            if i == rows - 1 || ((40..52).contains(&i) && (100..130).contains(&j)) {
                radii[k] = f64::NAN;
            }
            if (i * 7 + j * 13) % 997 == 0 {
                radii[k] *= 1.15;
            }
        }
    }
    let meta = scan.meta.clone();
    scan = Scan::new(rows, cols, radii, meta).expect("demo scan shape");
    let rgb = (0..rows * cols)
        .map(|k| {
            let (i, j) = (k / cols, k % cols);
            [(80 + i * 150 / rows) as u8, (60 + j * 120 / cols) as u8, 140]
        })
        .collect();
    scan.with_rgb(rows, cols, rgb).expect("demo colour shape")
}

/// A closed solid of revolution about the `z` axis: the profile `(r, z)` runs from a point on
/// the axis (`r = 0`) to another point on the axis, counter-clockwise seen from `+y` looking
/// at the `(r, z)` half-plane with `z` up (so from the bottom pole outward first), with `n`
/// segments around. The ends become fans to a pole vertex; the faces point outward.
pub fn revolved(profile: &[(f64, f64)], n: usize) -> crate::mesh::PolyMesh {
    use crate::mesh::{FaceTag, PolyList, PolyMesh};
    assert!(profile.len() >= 3 && n >= 3, "a profile of 3 or more points, 3 or more segments");
    let (first, last) = (profile[0], profile[profile.len() - 1]);
    assert!(first.0 == 0.0 && last.0 == 0.0, "the profile starts and ends on the axis");
    let mid = &profile[1..profile.len() - 1];
    let mut positions = vec![[0.0, 0.0, first.1]];
    for &(r, z) in mid {
        for k in 0..n {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            positions.push([r * t.cos(), r * t.sin(), z]);
        }
    }
    positions.push([0.0, 0.0, last.1]);
    let top = (positions.len() - 1) as u32;
    let ring = |m: usize, k: usize| (1 + m * n + k % n) as u32;
    let mut faces = PolyList::new();
    for k in 0..n {
        faces.push(&[0, ring(0, k + 1), ring(0, k)]);
    }
    for m in 0..mid.len() - 1 {
        for k in 0..n {
            faces.push(&[ring(m, k), ring(m, k + 1), ring(m + 1, k + 1)]);
            faces.push(&[ring(m, k), ring(m + 1, k + 1), ring(m + 1, k)]);
        }
    }
    let l = mid.len() - 1;
    for k in 0..n {
        faces.push(&[top, ring(l, k), ring(l, k + 1)]);
    }
    let tags = vec![FaceTag::Sheet; faces.len()];
    PolyMesh { positions, colors: None, faces, tags }
}

/// A torus about the `z` axis through `center`: ring radius `big`, tube radius `small`, `n`
/// segments around the ring and `m` around the tube; outward triangles.
pub fn torus(center: [f64; 3], big: f64, small: f64, n: usize, m: usize) -> crate::mesh::PolyMesh {
    use crate::mesh::{FaceTag, PolyList, PolyMesh};
    assert!(n >= 3 && m >= 3 && small > 0.0 && big > small);
    let mut positions = Vec::with_capacity(n * m);
    for a in 0..n {
        let u = std::f64::consts::TAU * a as f64 / n as f64;
        for b in 0..m {
            let v = std::f64::consts::TAU * b as f64 / m as f64;
            let r = big + small * v.cos();
            positions.push([center[0] + r * u.cos(), center[1] + r * u.sin(), center[2] + small * v.sin()]);
        }
    }
    let id = |a: usize, b: usize| ((a % n) * m + b % m) as u32;
    let mut faces = PolyList::new();
    for a in 0..n {
        for b in 0..m {
            faces.push(&[id(a, b), id(a + 1, b), id(a + 1, b + 1)]);
            faces.push(&[id(a, b), id(a + 1, b + 1), id(a, b + 1)]);
        }
    }
    let tags = vec![FaceTag::Sheet; faces.len()];
    PolyMesh { positions, colors: None, faces, tags }
}

/// The mesh with every position turned by the rotation taking `z` to `x`
/// (`(x, y, z) → (z, y, −x)`), e.g. a torus whose hole looks along `x`.
pub fn z_to_x(mut m: crate::mesh::PolyMesh) -> crate::mesh::PolyMesh {
    for p in &mut m.positions {
        *p = [p[2], p[1], -p[0]];
    }
    m
}

/// A mushroom: a stem of radius `stem` from `z = 0` to `h`, under a cap of radius `cap` and
/// thickness `t` (an overhang no scan about the `z` axis can see under), `n` segments around.
pub fn mushroom(stem: f64, h: f64, cap: f64, t: f64, n: usize) -> crate::mesh::PolyMesh {
    revolved(&[(0.0, 0.0), (stem, 0.0), (stem, h), (cap, h), (cap, h + t), (0.0, h + t)], n)
}

/// A `(p, q)` torus knot tube: the curve winds `p` times about the `z` axis and `q` times
/// through the hole of a torus of ring radius `big` and tube radius `small`, centred at the
/// origin; the tube around it has radius `tube`, `n` segments along and `m` around; outward
/// triangles. `(2, 3)` is the trefoil: overhangs everywhere, a through-hole no single axis sees.
/// The tube follows the curve's Frenet frame, which closes on itself since a torus knot's
/// curvature never vanishes. The caller keeps `tube` below half the strands' closest approach
/// (check with [`crate::analyze_with`]'s self-intersection test).
pub fn torus_knot(p: u32, q: u32, big: f64, small: f64, tube: f64, n: usize, m: usize) -> crate::mesh::PolyMesh {
    use crate::mesh::{FaceTag, PolyList, PolyMesh};
    use crate::vec3::{cross, norm, sub};
    assert!(n >= 3 && m >= 3 && tube > 0.0 && big > small && small > 0.0);
    let (p, q) = (p as f64, q as f64);
    let c = |t: f64| {
        let r = big + small * (q * t).cos();
        [r * (p * t).cos(), r * (p * t).sin(), small * (q * t).sin()]
    };
    let h = 1e-4;
    let mut positions = Vec::with_capacity(n * m);
    for a in 0..n {
        let t = std::f64::consts::TAU * a as f64 / n as f64;
        let (c0, cm, cp) = (c(t), c(t - h), c(t + h));
        let d1 = sub(cp, cm).map(|x| x / (2.0 * h));
        let d2 = [0, 1, 2].map(|k| (cp[k] - 2.0 * c0[k] + cm[k]) / (h * h));
        let tt = d1.map(|x| x / norm(d1));
        let b = cross(d1, d2);
        let b = b.map(|x| x / norm(b));
        let nn = cross(b, tt);
        for k in 0..m {
            let v = std::f64::consts::TAU * k as f64 / m as f64;
            let (cv, sv) = (v.cos(), v.sin());
            positions.push([0, 1, 2].map(|i| c0[i] + tube * (cv * nn[i] + sv * b[i])));
        }
    }
    let id = |a: usize, k: usize| ((a % n) * m + k % m) as u32;
    let mut faces = PolyList::new();
    for a in 0..n {
        for k in 0..m {
            // (T, N, B) is right-handed and the tube point turns from N to B: this order is
            // outward.
            faces.push(&[id(a, k), id(a, k + 1), id(a + 1, k + 1)]);
            faces.push(&[id(a, k), id(a + 1, k + 1), id(a + 1, k)]);
        }
    }
    let tags = vec![FaceTag::Sheet; faces.len()];
    PolyMesh { positions, colors: None, faces, tags }
}

/// A mug standing on `z = 0`: a cup of outer radius `radius`, height `height`, wall and floor
/// thickness `wall`, open at the top (a cavity only rays from above reach), and a D handle: a
/// ring of radius `handle` and tube radius `grip` in the `x`–`z` plane, centred `0.4·handle`
/// outside the wall at mid-height, so it meets the wall at two places and leaves a through-hole
/// along `y`. `n` segments around. Built by the general Booleans, (cup body ∪ ring) − cavity,
/// so the result is one closed genus-1 solid and the ring's inner half is cut away.
pub fn mug(radius: f64, height: f64, wall: f64, handle: f64, grip: f64, n: usize) -> Result<crate::mesh::PolyMesh, crate::solid::general::BooleanError> {
    use crate::solid::general::{boolean, BooleanOp, BooleanOptions};
    let inner = radius - wall;
    let body = revolved(&[(0.0, 0.0), (radius, 0.0), (radius, height), (0.0, height)], n);
    // The cavity pokes out of the top, so no face of it lies on the body's rim.
    let cavity = revolved(&[(0.0, wall), (inner, wall), (inner, height + wall), (0.0, height + wall)], n);
    // The ring about the y axis: (x, y, z) → (x, −z, y) turns the z-axis torus upright.
    let mut ring = torus([0.0; 3], handle, grip, n, (n / 4).max(8));
    let cx = radius + 0.4 * handle;
    for q in &mut ring.positions {
        *q = [q[0] + cx, -q[2], q[1] + height / 2.0];
    }
    let opts = BooleanOptions::default();
    let outside = boolean(&body, &ring, BooleanOp::Union, &opts)?.mesh;
    Ok(boolean(&outside, &cavity, BooleanOp::Difference, &opts)?.mesh)
}
