//! The z-buffer rasteriser: triangles to a visibility buffer (depth and triangle id per
//! pixel), polygon edges to a depth-tested line mask.
//!
//! Own code, not a crate: what a render needs here is a few hundred lines (edge functions with
//! a fill rule, perspective-correct depth, a depth-tested line pass), while the maintained
//! rasterisers are GPU abstractions (wgpu, which needs a device and an adapter that CI
//! machines lack) or 2-D vector renderers (tiny-skia: no depth buffer). A visibility buffer
//! also makes the work parallel without locks: each pixel holds one `AtomicU64` packing the
//! depth's `f32` bits (positive floats order like their bits) above the triangle id, and
//! `fetch_min` keeps the nearest triangle, ties to the lowest id, whatever order threads run
//! in. Shading then runs once per visible pixel.

use super::camera::Camera;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};

/// An empty pixel of the visibility buffer.
pub(crate) const EMPTY: u64 = u64::MAX;

/// Screen-space vertices: picture `x`, `y` in pixels and depth along the view direction.
pub(crate) type Screen = [f64; 3];

#[inline]
fn edge(a: Screen, b: Screen, px: f64, py: f64) -> f64 {
    (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])
}

/// Whether an edge owns the pixel centres exactly on it: one of the two directions of every
/// edge does, so triangles sharing an edge cover each centre on it once (no cracks, no
/// double coverage).
#[inline]
fn owns(a: Screen, b: Screen) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    dy < 0.0 || (dy == 0.0 && dx > 0.0)
}

/// Barycentric weights of pixel centre `(px, py)` in the triangle `s` (screen space), or
/// `None` outside it (by the fill rule) or for a degenerate triangle.
#[inline]
pub(crate) fn weights(s: [Screen; 3], px: f64, py: f64) -> Option<[f64; 3]> {
    let (mut a, mut b, c) = (s[0], s[1], s[2]);
    let mut area = edge(a, b, c[0], c[1]);
    let swapped = area < 0.0;
    if swapped {
        std::mem::swap(&mut a, &mut b);
        area = -area;
    }
    if area.is_nan() || area <= 0.0 {
        return None;
    }
    let w0 = edge(b, c, px, py);
    let w1 = edge(c, a, px, py);
    let w2 = edge(a, b, px, py);
    let inside = |w: f64, p: Screen, q: Screen| w > 0.0 || (w == 0.0 && owns(p, q));
    if !(inside(w0, b, c) && inside(w1, c, a) && inside(w2, a, b)) {
        return None;
    }
    let l = [w0 / area, w1 / area, w2 / area];
    Some(if swapped { [l[1], l[0], l[2]] } else { l })
}

/// Depth at weights `l` of a triangle with vertex depths `z`: `1/z` is linear in screen space
/// under perspective, `z` itself under an orthographic projection.
#[inline]
pub(crate) fn depth_at(l: [f64; 3], z: [f64; 3], perspective: bool) -> f64 {
    if perspective {
        1.0 / (l[0] / z[0] + l[1] / z[1] + l[2] / z[2])
    } else {
        l[0] * z[0] + l[1] * z[1] + l[2] * z[2]
    }
}

/// A vertex in front of the eye with a finite picture position.
#[inline]
fn usable(v: Screen) -> bool {
    v[2] > 0.0 && v[0].is_finite() && v[1].is_finite()
}

/// The visibility buffer of `tris` over `screen` vertices on a `w × h` picture: per pixel
/// `(depth f32 bits) << 32 | triangle`, or [`EMPTY`]. Triangles with a vertex at or behind
/// the eye (depth ≤ 0) or not finite are skipped: the framing keeps every model in front.
pub(crate) fn visibility(screen: &[Screen], tris: &[[u32; 3]], w: usize, h: usize, perspective: bool) -> Vec<u64> {
    let buf: Vec<AtomicU64> = (0..w * h).into_par_iter().map(|_| AtomicU64::new(EMPTY)).collect();
    tris.par_chunks(4096).enumerate().for_each(|(chunk, ts)| {
        for (k, t) in ts.iter().enumerate() {
            let id = (chunk * 4096 + k) as u64;
            let s = [screen[t[0] as usize], screen[t[1] as usize], screen[t[2] as usize]];
            if !s.iter().all(|&v| usable(v)) {
                continue;
            }
            let (x0, x1) = (s[0][0].min(s[1][0]).min(s[2][0]), s[0][0].max(s[1][0]).max(s[2][0]));
            let (y0, y1) = (s[0][1].min(s[1][1]).min(s[2][1]), s[0][1].max(s[1][1]).max(s[2][1]));
            // Pixel i covers [i, i+1); its centre is i + 0.5.
            let (i0, i1) = ((x0 - 0.5).ceil().max(0.0), (x1 - 0.5).floor().min(w as f64 - 1.0));
            let (j0, j1) = ((y0 - 0.5).ceil().max(0.0), (y1 - 0.5).floor().min(h as f64 - 1.0));
            if i0 > i1 || j0 > j1 {
                continue;
            }
            let z = [s[0][2], s[1][2], s[2][2]];
            for py in j0 as usize..=j1 as usize {
                for px in i0 as usize..=i1 as usize {
                    let Some(l) = weights(s, px as f64 + 0.5, py as f64 + 0.5) else { continue };
                    let d = depth_at(l, z, perspective) as f32;
                    if d.is_nan() || d <= 0.0 {
                        continue;
                    }
                    let key = (u64::from(d.to_bits()) << 32) | id;
                    buf[py * w + px].fetch_min(key, Ordering::Relaxed);
                }
            }
        }
    });
    buf.into_iter().map(AtomicU64::into_inner).collect()
}

/// The depth stored in a visibility key.
#[inline]
pub(crate) fn key_depth(key: u64) -> f64 {
    f64::from(f32::from_bits((key >> 32) as u32))
}

/// Draws the segments `edges` (vertex pairs) into a `w × h` mask, each pixel a square brush of
/// `width` pixels, where the segment is not behind the visible surface by more than
/// `tolerance_px` pixel footprints (a segment on the surface is at its depth up to the
/// facets' slopes; one behind it is a model's thickness away). Returns the mask and the
/// number of segments with at least one pixel drawn.
pub(crate) fn edge_mask(screen: &[Screen], edges: &[[u32; 2]], vis: &[u64], cam: &Camera, (w, h): (usize, usize), width: usize, tolerance_px: f64) -> (Vec<u8>, usize) {
    let perspective = matches!(cam.projection, super::camera::Projection::Perspective { .. });
    let mask: Vec<AtomicU8> = (0..w * h).into_par_iter().map(|_| AtomicU8::new(0)).collect();
    let half = (width as isize - 1) / 2;
    let drawn: usize = edges
        .par_iter()
        .map(|e| {
            let (a, b) = (screen[e[0] as usize], screen[e[1] as usize]);
            if !usable(a) || !usable(b) {
                return 0;
            }
            // Liang–Barsky clip to the picture.
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            for (p, q) in [(-dx, a[0]), (dx, w as f64 - a[0]), (-dy, a[1]), (dy, h as f64 - a[1])] {
                if p == 0.0 {
                    if q < 0.0 {
                        return 0;
                    }
                } else {
                    let r = q / p;
                    if p < 0.0 {
                        t0 = t0.max(r);
                    } else {
                        t1 = t1.min(r);
                    }
                }
            }
            if t0 > t1 {
                return 0;
            }
            let len = ((t1 - t0) * dx.abs().max(dy.abs())).ceil().max(1.0);
            let steps = len as usize;
            let mut any = false;
            for k in 0..=steps {
                let t = t0 + (t1 - t0) * k as f64 / steps as f64;
                let (x, y) = (a[0] + t * dx, a[1] + t * dy);
                let z = if perspective { 1.0 / ((1.0 - t) / a[2] + t / b[2]) } else { (1.0 - t) * a[2] + t * b[2] };
                let (px, py) = (x.floor() as isize, y.floor() as isize);
                if px < 0 || py < 0 || px >= w as isize || py >= h as isize {
                    continue;
                }
                let key = vis[py as usize * w + px as usize];
                let visible = key == EMPTY || z <= key_depth(key) + tolerance_px * cam.pixel_size(z);
                if !visible {
                    continue;
                }
                any = true;
                for oy in -half..=(width as isize - 1 - half) {
                    for ox in -half..=(width as isize - 1 - half) {
                        let (qx, qy) = (px + ox, py + oy);
                        if qx >= 0 && qy >= 0 && qx < w as isize && qy < h as isize {
                            mask[qy as usize * w + qx as usize].store(1, Ordering::Relaxed);
                        }
                    }
                }
            }
            usize::from(any)
        })
        .sum();
    (mask.into_iter().map(AtomicU8::into_inner).collect(), drawn)
}
