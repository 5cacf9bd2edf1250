//! Views and cameras: where the eye sits, where it looks, and how points reach pixels.
//!
//! A view names a direction from the model's centre to the eye as an azimuth (degrees about
//! `+z`, counter-clockwise seen from `+z`, 0 on `+x`: the scan's own `θ`, so `--view 187,0`
//! looks at the samples of column angle 187°) and an elevation (degrees above the `xy` plane).
//! The named views are the CAD conventions with `z` up: `front` looks from `−y`, `back` from
//! `+y`, `right` from `+x`, `left` from `−x`, `top` from `+z` and `bottom` from `−z`.

use super::RenderError;

/// Where the eye sits relative to the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum View {
    /// From `−y` (azimuth 270°, elevation 0).
    Front,
    /// From `+y` (azimuth 90°).
    Back,
    /// From `−x` (azimuth 180°).
    Left,
    /// From `+x` (azimuth 0°).
    Right,
    /// From `+z`, `+y` up in the picture.
    Top,
    /// From `−z`, `+y` up in the picture.
    Bottom,
    /// From azimuth and elevation in degrees (elevation in `[−90, 90]`).
    Angles {
        /// Degrees about `+z` from `+x`, counter-clockwise seen from `+z` (the scan's `θ`).
        azimuth_deg: f64,
        /// Degrees above the `xy` plane.
        elevation_deg: f64,
    },
}

impl View {
    /// The view named `front|back|left|right|top|bottom` or given as `AZ,EL` degrees.
    pub fn parse(text: &str) -> Result<View, RenderError> {
        let t = text.trim();
        let named = match t.to_ascii_lowercase().as_str() {
            "front" => Some(View::Front),
            "back" => Some(View::Back),
            "left" => Some(View::Left),
            "right" => Some(View::Right),
            "top" => Some(View::Top),
            "bottom" => Some(View::Bottom),
            _ => None,
        };
        if let Some(v) = named {
            return Ok(v);
        }
        let bad = || RenderError::BadView { text: text.to_string() };
        let (a, e) = t.split_once(',').ok_or_else(bad)?;
        let (az, el): (f64, f64) = (a.trim().parse().map_err(|_| bad())?, e.trim().parse().map_err(|_| bad())?);
        if !az.is_finite() || !el.is_finite() || el.abs() > 90.0 {
            return Err(bad());
        }
        Ok(View::Angles { azimuth_deg: az, elevation_deg: el })
    }

    /// Views separated by commas: `front,left,back`; an `AZ,EL` pair is written `AZ,EL`
    /// too, so a list mixes names and pairs by taking two numbers at a time
    /// (`front,30,20,back`).
    pub fn parse_list(text: &str) -> Result<Vec<View>, RenderError> {
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let mut views = Vec::new();
        let mut k = 0;
        while k < parts.len() {
            if parts[k].parse::<f64>().is_ok() {
                let Some(el) = parts.get(k + 1) else { return Err(RenderError::BadView { text: text.to_string() }) };
                views.push(View::parse(&format!("{},{}", parts[k], el)).map_err(|_| RenderError::BadView { text: text.to_string() })?);
                k += 2;
            } else {
                views.push(View::parse(parts[k])?);
                k += 1;
            }
        }
        if views.is_empty() {
            return Err(RenderError::BadView { text: text.to_string() });
        }
        Ok(views)
    }

    /// `(azimuth, elevation)` in degrees.
    pub fn angles(&self) -> (f64, f64) {
        match *self {
            View::Front => (270.0, 0.0),
            View::Back => (90.0, 0.0),
            View::Left => (180.0, 0.0),
            View::Right => (0.0, 0.0),
            View::Top => (270.0, 90.0),
            View::Bottom => (270.0, -90.0),
            View::Angles { azimuth_deg, elevation_deg } => (azimuth_deg, elevation_deg),
        }
    }

    /// A label for contact sheets: the name, or `AZ 30 EL 20`.
    pub fn label(&self) -> String {
        match *self {
            View::Front => "front".into(),
            View::Back => "back".into(),
            View::Left => "left".into(),
            View::Right => "right".into(),
            View::Top => "top".into(),
            View::Bottom => "bottom".into(),
            View::Angles { azimuth_deg, elevation_deg } => format!("az {azimuth_deg} el {elevation_deg}"),
        }
    }
}

/// How points are projected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// A pin-hole camera. The angle of view sets how far away the eye sits: the box's
    /// circumscribed sphere just fills it (30° puts the eye about 1.9 box diagonals from the
    /// centre, a mild perspective); the framing then zooms to fit the box corners.
    Perspective {
        /// Full angle of view, degrees in `(0, 170)`.
        fov_deg: f64,
    },
    /// Parallel rays along the view direction.
    Orthographic,
}

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Smallest coordinates.
    pub min: [f64; 3],
    /// Largest coordinates.
    pub max: [f64; 3],
}

impl Bounds {
    /// The box of `points` (finite ones only), or `None` when there is none.
    pub fn of(points: &[[f64; 3]]) -> Option<Bounds> {
        let mut b = Bounds { min: [f64::INFINITY; 3], max: [f64::NEG_INFINITY; 3] };
        for p in points.iter().filter(|p| p.iter().all(|x| x.is_finite())) {
            for ((lo, hi), &x) in b.min.iter_mut().zip(b.max.iter_mut()).zip(p) {
                *lo = lo.min(x);
                *hi = hi.max(x);
            }
        }
        (b.min[0] <= b.max[0]).then_some(b)
    }
    /// Centre.
    pub fn centre(&self) -> [f64; 3] {
        [0, 1, 2].map(|k| 0.5 * (self.min[k] + self.max[k]))
    }
    /// Length of the diagonal.
    pub fn diagonal(&self) -> f64 {
        (0..3).map(|k| (self.max[k] - self.min[k]).powi(2)).sum::<f64>().sqrt()
    }
    fn corners(&self) -> [[f64; 3]; 8] {
        std::array::from_fn(|c| [0, 1, 2].map(|k| if c >> k & 1 == 1 { self.max[k] } else { self.min[k] }))
    }
}

/// A camera: eye, orthonormal basis and the projection onto a `width × height` image with
/// pixel `(0, 0)` at the top left and pixel centres at half-integers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position (perspective); for orthographic cameras, a point on the plane the depth
    /// is measured from (in front of the whole box).
    pub eye: [f64; 3],
    /// Unit view direction.
    pub forward: [f64; 3],
    /// Unit direction of growing picture `x`.
    pub right: [f64; 3],
    /// Unit direction of shrinking picture `y` (up in the picture).
    pub up: [f64; 3],
    /// Projection used.
    pub projection: Projection,
    /// Pixels per unit: focal length in pixels (perspective) or scale (orthographic).
    pub scale: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

impl Camera {
    /// The camera that frames `bounds` from `view`: it looks at the box centre, from where the
    /// box's circumscribed sphere fills the angle of view (perspective), zoomed so the projected box corners fill the image less a `margin` fraction on each
    /// side, then magnified by `zoom` (1 frames the whole box).
    pub fn framing(bounds: &Bounds, view: &View, projection: Projection, width: u32, height: u32, margin: f64, zoom: f64) -> Camera {
        let (az, el) = view.angles();
        let (az, el) = (az.to_radians(), el.to_radians());
        let towards_eye = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
        let forward = towards_eye.map(|x| -x);
        // z up, except looking straight down or up, where +y is up in the picture.
        let up_hint = if el.cos() < 1e-9 { [0.0, 1.0, 0.0] } else { [0.0, 0.0, 1.0] };
        let right = normalize(cross(forward, up_hint));
        let up = cross(right, forward);
        let c = bounds.centre();
        let diag = bounds.diagonal().max(f64::MIN_POSITIVE);
        let distance = match projection {
            Projection::Perspective { fov_deg } => 0.5 * diag / (0.5 * fov_deg.to_radians()).sin(),
            Projection::Orthographic => diag,
        };
        let eye = [0, 1, 2].map(|k| c[k] + towards_eye[k] * distance);
        let mut cam = Camera { eye, forward, right, up, projection, scale: 1.0, width, height };
        // The scale at which the widest projected corner reaches the usable half-width.
        let (mut ex, mut ey) = (0.0f64, 0.0f64);
        for p in bounds.corners() {
            let q = sub(p, eye);
            let (x, y, z) = (dot(q, right), dot(q, up), dot(q, forward));
            let w = match projection {
                Projection::Perspective { .. } => z.max(f64::MIN_POSITIVE),
                Projection::Orthographic => 1.0,
            };
            ex = ex.max((x / w).abs());
            ey = ey.max((y / w).abs());
        }
        let usable = (1.0 - 2.0 * margin).max(0.05);
        let sx = if ex > 0.0 { 0.5 * width as f64 * usable / ex } else { f64::INFINITY };
        let sy = if ey > 0.0 { 0.5 * height as f64 * usable / ey } else { f64::INFINITY };
        let mut s = sx.min(sy);
        if !s.is_finite() {
            s = match projection {
                Projection::Perspective { fov_deg } => 0.5 * width.min(height) as f64 / (0.5 * fov_deg.to_radians()).tan(),
                Projection::Orthographic => 1.0,
            };
        }
        cam.scale = s * zoom;
        cam
    }

    /// The picture position `(x, y)` in pixels and the depth along the view direction of
    /// point `p`; depth ≤ 0 means behind the eye.
    #[inline]
    pub fn project(&self, p: [f64; 3]) -> [f64; 3] {
        let q = sub(p, self.eye);
        let (x, y, z) = (dot(q, self.right), dot(q, self.up), dot(q, self.forward));
        let w = match self.projection {
            Projection::Perspective { .. } => z,
            Projection::Orthographic => 1.0,
        };
        [0.5 * self.width as f64 + self.scale * x / w, 0.5 * self.height as f64 - self.scale * y / w, z]
    }

    /// The world length one pixel spans at depth `z`.
    pub fn pixel_size(&self, z: f64) -> f64 {
        match self.projection {
            Projection::Perspective { .. } => z / self.scale,
            Projection::Orthographic => 1.0 / self.scale,
        }
    }
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

pub(crate) fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    if n > 0.0 {
        a.map(|x| x / n)
    } else {
        a
    }
}
