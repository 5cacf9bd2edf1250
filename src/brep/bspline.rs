//! B-spline machinery of the smooth export: uniform knot vectors (clamped, and periodic in the
//! angle), basis functions, the separable least-squares fit of a sampled sheet, fast evaluation,
//! knot insertion (to cut a periodic net into clamped pieces), the radial deviation of the
//! surface from the samples and the exact volume of the fitted solid.
//!
//! The sheet is fitted as `S(u, v) = (x(u, v), y(u, v), v)` with `u` the angle in radians and
//! `v` the height: `z` is linear in `v`, which B-splines reproduce exactly (the control heights
//! are the Greville abscissae of the `v` knots), so only `x` and `y` are fitted and every
//! iso-curve `v = const` lies in a horizontal plane — the caps are planar faces bounded exactly
//! by the surface's boundary rows. Evaluation here costs `(p + 1)²` control points per point
//! (truck's sums over the whole net, ~117 µs a call at 403 × 200).

use rayon::prelude::*;

/// Highest degree supported: the basis is computed in fixed arrays of `MAX_DEGREE + 1`.
pub const MAX_DEGREE: usize = 5;

/// A B-spline basis over an open knot vector: clamped (end knots of multiplicity `p + 1`) or
/// periodic (uniform knots extended `p` steps past both ends of the period, with the first `p`
/// control points repeated after the last).
#[derive(Clone, Debug, PartialEq)]
pub struct Basis {
    degree: usize,
    knots: Vec<f64>,
    /// Free control points: `knots.len() − p − 1` when clamped; the period's count when periodic.
    unknowns: usize,
    periodic: bool,
}

impl Basis {
    /// Uniform clamped basis on `[a, b]` with `n ≥ p + 1` control points (`n − p` spans).
    pub fn clamped(degree: usize, a: f64, b: f64, n: usize) -> Basis {
        let spans = n - degree;
        let mut knots = vec![a; degree + 1];
        knots.extend((1..spans).map(|k| a + (b - a) * k as f64 / spans as f64));
        knots.extend(std::iter::repeat_n(b, degree + 1));
        Basis { degree, knots, unknowns: n, periodic: false }
    }
    /// Uniform periodic basis of period `[a, b]` with `n` control points (`n` spans).
    pub fn periodic(degree: usize, a: f64, b: f64, n: usize) -> Basis {
        let h = (b - a) / n as f64;
        let knots = (0..n + 2 * degree + 1).map(|k| a + (k as f64 - degree as f64) * h).collect();
        Basis { degree, knots, unknowns: n, periodic: true }
    }
    /// A clamped basis from its full knot vector (as cut from a periodic one).
    pub fn from_knots(degree: usize, knots: Vec<f64>) -> Basis {
        let unknowns = knots.len() - degree - 1;
        Basis { degree, knots, unknowns, periodic: false }
    }
    /// Degree.
    pub fn degree(&self) -> usize {
        self.degree
    }
    /// The full knot vector.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
    /// Free control points (the period's count when periodic).
    pub fn unknowns(&self) -> usize {
        self.unknowns
    }
    /// Whether the basis is periodic.
    pub fn is_periodic(&self) -> bool {
        self.periodic
    }
    /// Control points the knot vector carries (periodic: `unknowns + p`, the wrapped copies).
    pub fn ctrl_len(&self) -> usize {
        self.knots.len() - self.degree - 1
    }
    /// The parameter domain `[u_p, u_{len − p − 1}]`.
    pub fn domain(&self) -> (f64, f64) {
        (self.knots[self.degree], self.knots[self.knots.len() - self.degree - 1])
    }
    /// The free control point that carries wrapped control point `i`.
    #[inline]
    pub fn unknown(&self, i: usize) -> usize {
        if self.periodic {
            i % self.unknowns
        } else {
            i
        }
    }
    /// Knot span `s` (`u_s ≤ u < u_{s+1}`, clamped to the domain's spans).
    #[inline]
    pub fn span(&self, u: f64) -> usize {
        let p = self.degree;
        let hi = self.ctrl_len() - 1;
        let s = self.knots.partition_point(|&k| k <= u).saturating_sub(1);
        s.clamp(p, hi)
    }
    /// Basis values `N_{s−p..=s}(u)` into `n` and their first derivatives into `d`; returns `s`.
    #[inline]
    pub fn eval(&self, u: f64, n: &mut [f64; MAX_DEGREE + 1], d: Option<&mut [f64; MAX_DEGREE + 1]>) -> usize {
        let p = self.degree;
        let s = self.span(u);
        let k = &self.knots;
        // Cox–de Boor (Piegl & Tiller A2.2), keeping the degree p − 1 row for the derivative.
        let mut left = [0.0; MAX_DEGREE + 1];
        let mut right = [0.0; MAX_DEGREE + 1];
        let mut lower = [0.0; MAX_DEGREE + 1];
        n[0] = 1.0;
        for j in 1..=p {
            left[j] = u - k[s + 1 - j];
            right[j] = k[s + j] - u;
            if j == p {
                lower[..p].copy_from_slice(&n[..p]);
            }
            let mut saved = 0.0;
            for r in 0..j {
                let t = n[r] / (right[r + 1] + left[j - r]);
                n[r] = saved + right[r + 1] * t;
                saved = left[j - r] * t;
            }
            n[j] = saved;
        }
        if let Some(d) = d {
            if p == 0 {
                d[0] = 0.0;
            } else {
                // N'_{i,p} = p N_{i,p−1} / (u_{i+p} − u_i) − p N_{i+1,p−1} / (u_{i+p+1} − u_{i+1}),
                // with lower[r] = N_{s−p+1+r, p−1}.
                for (r, dr) in d.iter_mut().enumerate().take(p + 1) {
                    let i = s - p + r;
                    let a = if r >= 1 { lower[r - 1] / (k[i + p] - k[i]) } else { 0.0 };
                    let b = if r < p { lower[r] / (k[i + p + 1] - k[i + 1]) } else { 0.0 };
                    *dr = p as f64 * (a - b);
                }
            }
        }
        s
    }
    /// Greville abscissa of control point `i`: the mean of knots `i + 1 ..= i + p`. A linear
    /// function is reproduced exactly by control values at these abscissae.
    pub fn greville(&self, i: usize) -> f64 {
        let p = self.degree;
        if p == 0 {
            return 0.5 * (self.knots[i] + self.knots[i + 1]);
        }
        self.knots[i + 1..=i + p].iter().sum::<f64>() / p as f64
    }
    /// The distinct knot intervals inside the domain.
    fn intervals(&self) -> Vec<(f64, f64)> {
        let (a, b) = self.domain();
        self.knots.windows(2).filter(|w| w[1] > w[0] && w[0] >= a && w[1] <= b).map(|w| (w[0], w[1])).collect()
    }
}

/// Why a least-squares system could not be solved: the net has more control points than the
/// samples determine (Schoenberg–Whitney fails), which the caller prevents by capping the net.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("internal error: the {what} normal equations are singular at unknown {index} (pivot {pivot:e}): the net is finer than the samples determine")]
pub struct SingularFit {
    /// Which direction.
    pub what: &'static str,
    /// The unknown whose pivot vanished.
    pub index: usize,
    /// The pivot.
    pub pivot: f64,
}

/// A symmetric positive definite band matrix (half-bandwidth `w`), Cholesky-factored in place.
#[derive(Clone, Debug)]
struct Banded {
    n: usize,
    w: usize,
    /// `a[i (w + 1) + k] = A[i][i − k]`, then `L[i][i − k]`.
    a: Vec<f64>,
}

impl Banded {
    fn zeros(n: usize, w: usize) -> Banded {
        Banded { n, w, a: vec![0.0; n * (w + 1)] }
    }
    #[inline]
    fn at(&mut self, i: usize, j: usize) -> &mut f64 {
        debug_assert!(j <= i && i - j <= self.w);
        &mut self.a[i * (self.w + 1) + (i - j)]
    }
    #[inline]
    fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if j > i { (j, i) } else { (i, j) };
        if i - j > self.w {
            0.0
        } else {
            self.a[i * (self.w + 1) + (i - j)]
        }
    }
    fn factor(&mut self, what: &'static str) -> Result<(), SingularFit> {
        let (n, w) = (self.n, self.w);
        // Pivots are compared with the diagonal's scale: a relative collapse means singular.
        let scale = (0..n).map(|i| self.get(i, i)).fold(0.0f64, f64::max);
        for i in 0..n {
            let lo = i.saturating_sub(w);
            for j in lo..=i {
                let mut s = self.get(i, j);
                for k in lo..j {
                    s -= self.get(i, k) * self.get(j, k);
                }
                if i == j {
                    if s.is_nan() || s <= scale * 1e-13 {
                        return Err(SingularFit { what, index: i, pivot: s });
                    }
                    *self.at(i, i) = s.sqrt();
                } else {
                    *self.at(i, j) = s / self.get(j, j);
                }
            }
        }
        Ok(())
    }
    /// Solves `L Lᵀ x = b` in place.
    fn solve<const D: usize>(&self, b: &mut [[f64; D]]) {
        let (n, w) = (self.n, self.w);
        for i in 0..n {
            let mut s = b[i];
            for (k, bk) in b.iter().enumerate().take(i).skip(i.saturating_sub(w)) {
                let l = self.get(i, k);
                for c in 0..D {
                    s[c] -= l * bk[c];
                }
            }
            let d = self.get(i, i);
            b[i] = s.map(|x| x / d);
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for (k, bk) in b.iter().enumerate().take((i + w + 1).min(n)).skip(i + 1) {
                let l = self.get(k, i);
                for c in 0..D {
                    s[c] -= l * bk[c];
                }
            }
            let d = self.get(i, i);
            b[i] = s.map(|x| x / d);
        }
    }
}

/// The factored normal equations of one parameter set: banded for a clamped basis (optionally
/// with both end coefficients fixed), bordered-banded for a periodic one (a band plus a
/// `p`-wide corner, solved by the Schur complement of the corner).
#[derive(Clone, Debug)]
struct Normal {
    /// Per data point: first wrapped control index and the `p + 1` basis values.
    rows: Vec<(usize, [f64; MAX_DEGREE + 1])>,
    basis: Basis,
    fixed_ends: bool,
    solver: Solver,
}

#[derive(Clone, Debug)]
enum Solver {
    /// Unknowns `off..off + band.n` form a band system (`off` = 1 with fixed ends).
    Band { band: Banded, off: usize, a0: Vec<f64>, a1: Vec<f64> },
    /// Periodic: interior band (first `n − p` unknowns), coupling `y = A_II⁻¹ A_IE` and the
    /// Cholesky-factored Schur complement `S = A_EE − A_IEᵀ y` (both dense, `p` columns).
    Cyclic { band: Banded, y: Vec<Vec<f64>>, aie: Vec<Vec<f64>>, schur: nalgebra::DMatrix<f64> },
}

impl Normal {
    /// `smoothing` > 0 adds `λ Σ |c_{k+1} − c_k|²` with `λ = smoothing ×` the largest diagonal
    /// entry (a first-difference penalty: within the band for every degree, and a wrap entry
    /// when periodic).
    fn new(basis: &Basis, params: &[f64], fixed_ends: bool, what: &'static str, smoothing: f64) -> Result<Normal, SingularFit> {
        let p = basis.degree;
        let n = basis.unknowns;
        let rows: Vec<_> = params
            .iter()
            .map(|&u| {
                let mut v = [0.0; MAX_DEGREE + 1];
                let s = basis.eval(u, &mut v, None);
                (s - p, v)
            })
            .collect();
        // Dense-free assembly: entries within the (cyclic) band.
        let mut entry = std::collections::HashMap::<(usize, usize), f64>::new();
        let mut band = Banded::zeros(n, p);
        let cyclic = basis.periodic;
        for (i0, v) in &rows {
            for a in 0..=p {
                for b in 0..=a {
                    let (ia, ib) = (basis.unknown(i0 + a), basis.unknown(i0 + b));
                    let val = v[a] * v[b];
                    let (hi, lo) = if ia >= ib { (ia, ib) } else { (ib, ia) };
                    if hi - lo <= p {
                        *band.at(hi, lo) += val;
                    } else {
                        *entry.entry((hi, lo)).or_insert(0.0) += val;
                    }
                }
            }
        }
        if smoothing > 0.0 {
            let lambda = smoothing * (0..n).map(|i| band.get(i, i)).fold(0.0f64, f64::max);
            let pairs = if cyclic { n } else { n - 1 };
            for k in 0..pairs {
                let (i, j) = (k, (k + 1) % n);
                *band.at(i, i) += lambda;
                *band.at(j, j) += lambda;
                let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
                if hi - lo <= p {
                    *band.at(hi, lo) -= lambda;
                } else {
                    *entry.entry((hi, lo)).or_insert(0.0) -= lambda;
                }
            }
        }
        let solver = if !cyclic {
            // Clamped: everything is in the band.
            let (off, m) = if fixed_ends { (1, n - 2) } else { (0, n) };
            let a0 = (0..n).map(|i| band.get(i, 0)).collect();
            let a1 = (0..n).map(|i| band.get(i, n - 1)).collect();
            let mut sub = Banded::zeros(m, p);
            for i in 0..m {
                for j in i.saturating_sub(p)..=i {
                    *sub.at(i, j) = band.get(i + off, j + off);
                }
            }
            sub.factor(what)?;
            Solver::Band { band: sub, off, a0, a1 }
        } else {
            let full = |i: usize, j: usize| -> f64 {
                let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
                if hi - lo <= p {
                    band.get(hi, lo)
                } else {
                    entry.get(&(hi, lo)).copied().unwrap_or(0.0)
                }
            };
            let m = n - p;
            let mut inner = Banded::zeros(m, p);
            for i in 0..m {
                for j in i.saturating_sub(p)..=i {
                    *inner.at(i, j) = full(i, j);
                }
            }
            inner.factor(what)?;
            let aie: Vec<Vec<f64>> = (0..p).map(|e| (0..m).map(|i| full(i, m + e)).collect()).collect();
            let y: Vec<Vec<f64>> = aie
                .iter()
                .map(|col| {
                    let mut b: Vec<[f64; 1]> = col.iter().map(|&x| [x]).collect();
                    inner.solve(&mut b);
                    b.into_iter().map(|x| x[0]).collect()
                })
                .collect();
            let mut s = nalgebra::DMatrix::<f64>::zeros(p, p);
            for e in 0..p {
                for f in 0..p {
                    let dotp: f64 = aie[e].iter().zip(&y[f]).map(|(a, b)| a * b).sum();
                    s[(e, f)] = full(m + e, m + f) - dotp;
                }
            }
            let chol = nalgebra::Cholesky::new(s.clone()).ok_or(SingularFit { what, index: m, pivot: s.determinant() })?;
            Solver::Cyclic { band: inner, y, aie, schur: chol.unpack() }
        };
        Ok(Normal { rows, basis: basis.clone(), fixed_ends, solver })
    }

    /// Least-squares coefficients (the `unknowns` free control values) of `values` at this
    /// normal's parameters. With fixed ends, the first and last values are interpolated.
    fn fit<const D: usize>(&self, values: &[[f64; D]]) -> Vec<[f64; D]> {
        let p = self.basis.degree;
        let n = self.basis.unknowns;
        let mut rhs = vec![[0.0; D]; n];
        for ((i0, v), f) in self.rows.iter().zip(values) {
            for (a, va) in v.iter().enumerate().take(p + 1) {
                let k = self.basis.unknown(i0 + a);
                for c in 0..D {
                    rhs[k][c] += va * f[c];
                }
            }
        }
        match &self.solver {
            Solver::Band { band, off, a0, a1 } => {
                if self.fixed_ends {
                    let (c0, c1) = (values[0], values[values.len() - 1]);
                    let mut b: Vec<[f64; D]> = (1..n - 1)
                        .map(|i| {
                            let mut r = rhs[i];
                            for c in 0..D {
                                r[c] -= a0[i] * c0[c] + a1[i] * c1[c];
                            }
                            r
                        })
                        .collect();
                    band.solve(&mut b);
                    let mut out = Vec::with_capacity(n);
                    out.push(c0);
                    out.extend(b);
                    out.push(c1);
                    out
                } else {
                    debug_assert_eq!(*off, 0);
                    band.solve(&mut rhs);
                    rhs
                }
            }
            Solver::Cyclic { band, y, aie, schur } => {
                let m = n - p;
                let mut bi: Vec<[f64; D]> = rhs[..m].to_vec();
                band.solve(&mut bi);
                // x_E = S⁻¹ (b_E − A_IEᵀ A_II⁻¹ b_I), x_I = A_II⁻¹ b_I − y x_E.
                let mut out = bi;
                let mut xe = vec![[0.0; D]; p];
                for c in 0..D {
                    let r = nalgebra::DVector::from_iterator(p, (0..p).map(|e| rhs[m + e][c] - aie[e].iter().zip(&out).map(|(a, b)| a * b[c]).sum::<f64>()));
                    let l = schur;
                    let z = l.solve_lower_triangular(&r).unwrap_or(r.clone());
                    let x = l.transpose().solve_upper_triangular(&z).unwrap_or(z);
                    for e in 0..p {
                        xe[e][c] = x[e];
                    }
                }
                for (i, o) in out.iter_mut().enumerate() {
                    for e in 0..p {
                        for c in 0..D {
                            o[c] -= y[e][i] * xe[e][c];
                        }
                    }
                }
                out.extend(xe);
                out
            }
        }
    }
}

/// A fitted sheet: `x, y` control values on a net of `v` rows × `u` unknown columns (row-major,
/// `u` fastest; periodic in `u` for a full turn), with `z` of row `l` the `v` Greville abscissa.
#[derive(Clone, Debug)]
pub struct Sheet {
    /// Basis in the angle `u` (radians).
    pub u: Basis,
    /// Basis in the height `v`.
    pub v: Basis,
    /// `x, y` of control point `(l, k)` at `l · u.unknowns() + k`.
    pub ctrl: Vec<[f64; 2]>,
}

/// The samples of a sheet to fit: `rows × cols` radii at the heights `z[i]` and the angles of
/// columns `j` (radians, increasing; odd rows `theta_odd` for interlaced sampling).
#[derive(Clone, Copy, Debug)]
pub struct Samples<'a> {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Row-major radii.
    pub radii: &'a [f64],
    /// Row-major `(x, y)` of the samples (as [`crate::geometry::CylFrame`] places them).
    pub xy: &'a [[f64; 2]],
    /// Heights of the rows (increasing).
    pub z: &'a [f64],
    /// Angles of the columns of even rows.
    pub theta_even: &'a [f64],
    /// Angles of the columns of odd rows (the same slice when sequential).
    pub theta_odd: &'a [f64],
    /// `Some(start)` for a full turn: periodic in `u` over `[start, start + 2π]`; `None` for a
    /// sector over `[theta_even[0], theta_even[cols − 1]]`, whose end control columns are the
    /// end samples' (so the boundary iso-curves lie in the wall half-planes).
    pub period_start: Option<f64>,
}

impl Samples<'_> {
    /// The angle of sample `(i, j)`.
    #[inline]
    pub fn theta(&self, i: usize, j: usize) -> f64 {
        if i % 2 == 0 {
            self.theta_even[j]
        } else {
            self.theta_odd[j]
        }
    }
}

/// Fits the sheet on a net of `rows × cols` control points (`cols` free columns when periodic)
/// by least squares, separably: every data row in `u` (one factored normal matrix per angle
/// set), then every coefficient column in `v`. On a tensor grid this is the exact tensor
/// least-squares solution; interlaced rows (two angle sets) fit each row exactly in `u` first.
///
/// `smoothing` (0 for a plain least-squares fit) adds a first-difference penalty on the control
/// values of relative weight `smoothing` in both directions: the way to keep the normal
/// equations definite when the net comes close to the samples (where they are numerically
/// singular, though Schoenberg–Whitney holds).
pub fn fit_sheet(s: &Samples<'_>, degree: usize, rows: usize, cols: usize, smoothing: f64) -> Result<Sheet, SingularFit> {
    let (z0, z1) = (s.z[0], s.z[s.rows - 1]);
    let ub = match s.period_start {
        Some(a) => Basis::periodic(degree, a, a + std::f64::consts::TAU, cols),
        None => Basis::clamped(degree, s.theta_even[0], s.theta_even[s.cols - 1], cols),
    };
    let vb = Basis::clamped(degree, z0, z1, rows);
    let fixed = s.period_start.is_none();
    let even = Normal::new(&ub, s.theta_even, fixed, "angle", smoothing)?;
    let odd = if std::ptr::eq(s.theta_even, s.theta_odd) || s.rows < 2 { None } else { Some(Normal::new(&ub, s.theta_odd, fixed, "angle", smoothing)?) };
    let nu = ub.unknowns();
    // Rows in u.
    let coef: Vec<Vec<[f64; 2]>> = (0..s.rows)
        .into_par_iter()
        .map(|i| {
            let nrm = if i % 2 == 1 { odd.as_ref().unwrap_or(&even) } else { &even };
            nrm.fit(&s.xy[i * s.cols..(i + 1) * s.cols])
        })
        .collect();
    // Columns in v.
    let vn = Normal::new(&vb, s.z, false, "height", smoothing)?;
    let cols_fit: Vec<Vec<[f64; 2]>> = (0..nu).into_par_iter().map(|k| vn.fit(&coef.iter().map(|c| c[k]).collect::<Vec<_>>())).collect();
    let nv = vb.unknowns();
    let mut ctrl = vec![[0.0; 2]; nv * nu];
    for (k, col) in cols_fit.iter().enumerate() {
        for (l, c) in col.iter().enumerate() {
            ctrl[l * nu + k] = *c;
        }
    }
    Ok(Sheet { u: ub, v: vb, ctrl })
}

impl Sheet {
    /// Height of control row `l` (the `v` Greville abscissa; the end rows are exactly the
    /// domain's ends).
    pub fn ctrl_z(&self, l: usize) -> f64 {
        let (a, b) = self.v.domain();
        if l == 0 {
            a
        } else if l + 1 == self.v.unknowns() {
            b
        } else {
            self.v.greville(l)
        }
    }
    /// The iso-curve `v = z` as `x, y` control values over the `u` unknowns.
    pub fn iso_v(&self, z: f64) -> Vec<[f64; 2]> {
        let mut nv = [0.0; MAX_DEGREE + 1];
        let s = self.v.eval(z, &mut nv, None);
        let p = self.v.degree();
        let nu = self.u.unknowns();
        let mut out = vec![[0.0; 2]; nu];
        for (a, wa) in nv.iter().enumerate().take(p + 1) {
            let row = &self.ctrl[(s - p + a) * nu..(s - p + a + 1) * nu];
            for (o, c) in out.iter_mut().zip(row) {
                o[0] += wa * c[0];
                o[1] += wa * c[1];
            }
        }
        out
    }
    /// `(x, y)` and `(x_u, y_u)` of an iso-curve (from [`Sheet::iso_v`]) at `u`.
    #[inline]
    pub fn curve_eval(&self, curve: &[[f64; 2]], u: f64) -> ([f64; 2], [f64; 2]) {
        let mut n = [0.0; MAX_DEGREE + 1];
        let mut d = [0.0; MAX_DEGREE + 1];
        let s = self.u.eval(u, &mut n, Some(&mut d));
        let p = self.u.degree();
        let (mut pt, mut du) = ([0.0; 2], [0.0; 2]);
        for a in 0..=p {
            let c = curve[self.u.unknown(s - p + a)];
            pt[0] += n[a] * c[0];
            pt[1] += n[a] * c[1];
            du[0] += d[a] * c[0];
            du[1] += d[a] * c[1];
        }
        (pt, du)
    }
    /// The surface point at `(u, v)` (fast: `(p + 1)²` control points).
    pub fn point(&self, u: f64, v: f64) -> [f64; 3] {
        let mut nu = [0.0; MAX_DEGREE + 1];
        let mut nv = [0.0; MAX_DEGREE + 1];
        let su = self.u.eval(u, &mut nu, None);
        let sv = self.v.eval(v, &mut nv, None);
        let (p, q) = (self.u.degree(), self.v.degree());
        let w = self.u.unknowns();
        let (mut x, mut y, mut z) = (0.0, 0.0, 0.0);
        for (b, wb) in nv.iter().enumerate().take(q + 1) {
            let l = sv - q + b;
            let zl = self.ctrl_z(l);
            for (a, wa) in nu.iter().enumerate().take(p + 1) {
                let c = self.ctrl[l * w + self.u.unknown(su - p + a)];
                let wgt = wa * wb;
                x += wgt * c[0];
                y += wgt * c[1];
                z += wgt * zl;
            }
        }
        [x, y, z]
    }
}

/// Radial deviation of a sheet from its samples.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Deviation {
    /// Largest `|r_surface − r_sample|` along the samples' rays.
    pub max: f64,
    /// Root mean square of the same.
    pub rms: f64,
    /// Sample `(row, column)` of the largest.
    pub at: (usize, usize),
    /// Smallest surface radius met on a sample ray (≤ 0: the surface reaches the axis).
    pub min_radius: f64,
    /// Smallest angular speed `dθ/du` met at the samples (≤ 0: the surface folds back on
    /// itself in angle, so it is not star-shaped about the axis).
    pub min_angular_speed: f64,
    /// Sample `(row, column)` where the star-shape measure `min(radius / max_radius, speed)`
    /// is smallest: where the surface comes closest to the axis or to turning back.
    pub least_star_at: (usize, usize),
}

/// Where each sample's ray meets the sheet: at height `z_i` the iso-curve is intersected with
/// the half-line of angle `θ_ij` by Newton's method in `u` (the surface's `z` is exact, so the
/// search is one-dimensional). The deviation is the radius found minus the sample's.
pub fn deviation(sheet: &Sheet, s: &Samples<'_>) -> Deviation {
    let (ua, ub) = sheet.u.domain();
    // Radii are compared in units of the largest sample radius, so radius and speed share a scale.
    let scale = s.radii.iter().fold(0.0f64, |m, &r| m.max(r.abs())).max(f64::MIN_POSITIVE);
    type Row = (f64, f64, usize, f64, f64, (f64, usize));
    let per_row: Vec<Row> = (0..s.rows)
        .into_par_iter()
        .map(|i| {
            let curve = sheet.iso_v(s.z[i]);
            let (mut mx, mut sq, mut at, mut rmin, mut wmin) = (0.0f64, 0.0, 0, f64::INFINITY, f64::INFINITY);
            let mut least = (f64::INFINITY, 0);
            // The parameter lags the angle by a slowly varying offset: start from the last one.
            let mut lag = 0.0;
            for j in 0..s.cols {
                let t = s.theta(i, j);
                let (ct, st) = (t.cos(), t.sin());
                let mut u = if s.period_start.is_none() { (t + lag).clamp(ua, ub) } else { ua + (t + lag - ua).rem_euclid(ub - ua) };
                let mut r = 0.0;
                let mut speed = 0.0;
                for _ in 0..12 {
                    let (pt, du) = sheet.curve_eval(&curve, u);
                    // g(u) = the point's offset across the ray; g' its derivative.
                    let g = -st * pt[0] + ct * pt[1];
                    let gd = -st * du[0] + ct * du[1];
                    r = ct * pt[0] + st * pt[1];
                    let rr = pt[0] * pt[0] + pt[1] * pt[1];
                    speed = if rr > 0.0 { (pt[0] * du[1] - pt[1] * du[0]) / rr } else { 0.0 };
                    if gd == 0.0 {
                        break;
                    }
                    let step = g / gd;
                    let next = if s.period_start.is_none() { (u - step).clamp(ua, ub) } else { ua + (u - step - ua).rem_euclid(ub - ua) };
                    // Newton converges quadratically: a step this small leaves an error far
                    // below it, which the final evaluation takes up.
                    let done = (next - u).abs() <= 1e-10 * (1.0 + u.abs());
                    u = next;
                    if done {
                        let (pt, _) = sheet.curve_eval(&curve, u);
                        r = ct * pt[0] + st * pt[1];
                        break;
                    }
                }
                let period = ub - ua;
                lag = u - t;
                if s.period_start.is_some() {
                    lag -= period * (lag / period).round();
                }
                let e = (r - s.radii[i * s.cols + j]).abs();
                if e > mx {
                    mx = e;
                    at = j;
                }
                sq += e * e;
                rmin = rmin.min(r);
                wmin = wmin.min(speed);
                let star = (r / scale).min(speed);
                if star < least.0 {
                    least = (star, j);
                }
            }
            (mx, sq, at, rmin, wmin, least)
        })
        .collect();
    let mut d = Deviation { max: 0.0, rms: 0.0, at: (0, 0), min_radius: f64::INFINITY, min_angular_speed: f64::INFINITY, least_star_at: (0, 0) };
    let mut sq = 0.0;
    let mut least = f64::INFINITY;
    for (i, &(mx, s2, at, rmin, wmin, (star, j))) in per_row.iter().enumerate() {
        if star < least {
            least = star;
            d.least_star_at = (i, j);
        }
        if mx >= d.max {
            d.max = mx;
            d.at = (i, at);
        }
        sq += s2;
        d.min_radius = d.min_radius.min(rmin);
        d.min_angular_speed = d.min_angular_speed.min(wmin);
    }
    d.rms = (sq / (s.rows * s.cols) as f64).sqrt();
    d
}

/// Gauss–Legendre nodes and weights on `[−1, 1]` (Newton on the Legendre polynomial).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                let pn = if n == 0 { 1.0 } else { p1 };
                let pm = if n == 1 { 1.0 } else { p0 };
                dp = n as f64 * (x * pn - pm) / (x * x - 1.0);
                let dx = pn / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// `½ ∬ (x y_u − y x_u) du dv` over the sheet: the flux of `(x, y, 0) / 2` through it, which is
/// the volume between the sheet and the axis (planar caps and walls through the axis carry no
/// flux). The integrand is a polynomial of degree `2p − 1` in `u` and `2p` in `v` on every knot
/// rectangle, so `p + 1` Gauss points per interval and direction integrate it exactly.
pub fn enclosed_volume(sheet: &Sheet) -> f64 {
    let gu = gauss_legendre(sheet.u.degree() + 1);
    let gv = gauss_legendre(sheet.v.degree() + 1);
    let uint = sheet.u.intervals();
    let vint = sheet.v.intervals();
    vint.par_iter()
        .map(|&(v0, v1)| {
            let mut acc = 0.0;
            for &(xv, wv) in &gv {
                let v = 0.5 * (v0 + v1) + 0.5 * (v1 - v0) * xv;
                let curve = sheet.iso_v(v);
                let mut line = 0.0;
                for &(u0, u1) in &uint {
                    let mut seg = 0.0;
                    for &(xu, wu) in &gu {
                        let u = 0.5 * (u0 + u1) + 0.5 * (u1 - u0) * xu;
                        let (p, d) = sheet.curve_eval(&curve, u);
                        seg += wu * (p[0] * d[1] - p[1] * d[0]);
                    }
                    line += seg * 0.5 * (u1 - u0);
                }
                acc += wv * line * 0.5 * (v1 - v0);
            }
            0.5 * acc
        })
        .sum()
}

/// A clamped tensor patch in 3D: `ctrl[k][l]` with `k` along `u` (as truck and STEP order them).
#[derive(Clone, Debug)]
pub struct Patch {
    /// `u` knots (clamped).
    pub u_knots: Vec<f64>,
    /// `v` knots (clamped).
    pub v_knots: Vec<f64>,
    /// Degrees `(p_u, p_v)`.
    pub degree: (usize, usize),
    /// Control points, `u` index first.
    pub ctrl: Vec<Vec<[f64; 3]>>,
}

/// Inserts knot `t` once into `knots` (degree `p`) of the control columns `cols` (Boehm).
fn insert_knot(p: usize, knots: &mut Vec<f64>, cols: &mut Vec<Vec<[f64; 3]>>, t: f64) {
    let k = knots.partition_point(|&x| x <= t) - 1;
    let mut out = Vec::with_capacity(cols.len() + 1);
    for i in 0..=cols.len() {
        if i + p <= k {
            out.push(cols[i].clone());
        } else if i > k {
            out.push(cols[i - 1].clone());
        } else {
            let a = (t - knots[i]) / (knots[i + p] - knots[i]);
            out.push(cols[i - 1].iter().zip(&cols[i]).map(|(q, r)| [0, 1, 2].map(|c| (1.0 - a) * q[c] + a * r[c])).collect());
        }
    }
    knots.insert(k + 1, t);
    *cols = out;
}

impl Sheet {
    /// The knot nearest half a turn past the start of a periodic sheet (index `p + n/2`): the
    /// cut of the lateral face, on a knot so no sliver knot interval appears.
    pub fn half_turn_cut(&self) -> f64 {
        self.u.knots()[self.u.degree() + self.u.unknowns() / 2]
    }
    /// The sheet as clamped patches over `[cuts[m], cuts[m + 1]]` in `u` (each cut inside the
    /// domain, increasing, the first and last the domain's ends on a full turn). Knots are
    /// inserted to multiplicity `p` at every cut, so the pieces are exactly the sheet; the
    /// first column of the first piece is copied to the last column of the last on a full
    /// turn, so the seam's two sides are the same numbers.
    pub fn pieces(&self, cuts: &[f64]) -> Vec<Patch> {
        let p = self.u.degree();
        let nv = self.v.unknowns();
        let nu = self.u.unknowns();
        let mut knots = self.u.knots().to_vec();
        // A periodic net is unwrapped `p` columns further, so a cut at the period's end has
        // the columns and knots the insertion there reads.
        let extra = if self.u.is_periodic() { p } else { 0 };
        if extra > 0 {
            let (a, h) = (knots[p], (self.u.domain().1 - knots[p]) / nu as f64);
            let len = knots.len();
            knots.extend((len..len + extra).map(|k| a + (k as f64 - p as f64) * h));
        }
        let mut cols: Vec<Vec<[f64; 3]>> = (0..self.u.ctrl_len() + extra)
            .map(|i| (0..nv).map(|l| {
                let c = self.ctrl[l * nu + self.u.unknown(i)];
                [c[0], c[1], self.ctrl_z(l)]
            }).collect())
            .collect();
        for &t in cuts {
            let have = knots.iter().filter(|&&k| k == t).count();
            for _ in have..p {
                insert_knot(p, &mut knots, &mut cols, t);
            }
        }
        let v_knots = self.v.knots().to_vec();
        let mut out: Vec<Patch> = cuts
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                // First index of a's run, first index of b's run.
                let s = knots.iter().position(|&k| k == a).unwrap_or(0);
                let s = s + knots[s..].iter().take_while(|&&k| k == a).count() - p;
                // The last control point is the one before b's run, whatever its length.
                let e = knots.iter().position(|&k| k == b).unwrap_or(knots.len() - 1);
                let mut uk = vec![a; p + 1];
                uk.extend(knots[s + p..e].iter().copied());
                uk.extend(std::iter::repeat_n(b, p + 1));
                Patch { u_knots: uk, v_knots: v_knots.clone(), degree: (p, self.v.degree()), ctrl: cols[s - 1..e].to_vec() }
            })
            .collect();
        if self.u.is_periodic() && out.len() > 1 {
            let first = out[0].ctrl[0].clone();
            if let Some(last) = out.last_mut().and_then(|pc| pc.ctrl.last_mut()) {
                *last = first;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval_patch(pc: &Patch, u: f64, v: f64) -> [f64; 3] {
        let bu = Basis::from_knots(pc.degree.0, pc.u_knots.clone());
        let bv = Basis::from_knots(pc.degree.1, pc.v_knots.clone());
        let (mut nu, mut nv) = ([0.0; MAX_DEGREE + 1], [0.0; MAX_DEGREE + 1]);
        let su = bu.eval(u, &mut nu, None);
        let sv = bv.eval(v, &mut nv, None);
        let mut out = [0.0; 3];
        for a in 0..=pc.degree.0 {
            for b in 0..=pc.degree.1 {
                let c = pc.ctrl[su - pc.degree.0 + a][sv - pc.degree.1 + b];
                for k in 0..3 {
                    out[k] += nu[a] * nv[b] * c[k];
                }
            }
        }
        out
    }

    type Data = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<[f64; 2]>);
    fn samples_of(rows: usize, cols: usize, f: impl Fn(f64, f64) -> f64, full: bool) -> Data {
        let z: Vec<f64> = (0..rows).map(|i| i as f64 * 0.5).collect();
        let th: Vec<f64> = if full { (0..cols).map(|j| 0.3 + j as f64 * std::f64::consts::TAU / cols as f64).collect() } else { (0..cols).map(|j| -0.4 + j as f64 * 2.0 / (cols - 1) as f64).collect() };
        let r: Vec<f64> = (0..rows * cols).map(|k| f(th[k % cols], z[k / cols])).collect();
        let xy = r.iter().enumerate().map(|(k, &r)| [r * th[k % cols].cos(), r * th[k % cols].sin()]).collect();
        (z, th, r, xy)
    }

    #[test]
    fn basis_partition_of_unity_and_derivative() {
        for b in [Basis::clamped(3, -1.0, 2.0, 9), Basis::periodic(3, 0.5, 3.0, 7), Basis::clamped(2, 0.0, 1.0, 3)] {
            let (a, c) = b.domain();
            for k in 0..=50 {
                let u = a + (c - a) * k as f64 / 50.0;
                let (mut n, mut d) = ([0.0; MAX_DEGREE + 1], [0.0; MAX_DEGREE + 1]);
                b.eval(u, &mut n, Some(&mut d));
                assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-14);
                assert!(d.iter().sum::<f64>().abs() < 1e-11);
            }
        }
    }

    #[test]
    fn fit_reproduces_a_spline_and_a_cylinder_volume() {
        // A circle of radius 5 about the axis: the periodic fit is near-exact and the volume
        // is π r² h to the fit's accuracy.
        let (rows, cols) = (30, 90);
        let (z, th, r, xy) = samples_of(rows, cols, |_, _| 5.0, true);
        let s = Samples { rows, cols, radii: &r, xy: &xy, z: &z, theta_even: &th, theta_odd: &th, period_start: Some(0.3) };
        let sheet = fit_sheet(&s, 3, 6, 24, 0.0).unwrap();
        let d = deviation(&sheet, &s);
        assert!(d.max < 5e-5 && d.rms < 3e-5, "{d:?}");
        let v = enclosed_volume(&sheet);
        let exact = std::f64::consts::PI * 25.0 * z[rows - 1];
        assert!((v / exact - 1.0).abs() < 1e-5, "{v} {exact}");
    }

    #[test]
    fn sector_fit_keeps_end_columns_on_the_walls() {
        let (rows, cols) = (20, 40);
        let (z, th, r, xy) = samples_of(rows, cols, |t, z| 4.0 + (2.0 * t).sin() + 0.1 * z, false);
        let s = Samples { rows, cols, radii: &r, xy: &xy, z: &z, theta_even: &th, theta_odd: &th, period_start: None };
        let sheet = fit_sheet(&s, 3, 10, 16, 0.0).unwrap();
        let nu = sheet.u.unknowns();
        for l in 0..sheet.v.unknowns() {
            for (k, t) in [(0, th[0]), (nu - 1, th[cols - 1])] {
                let c = sheet.ctrl[l * nu + k];
                assert!((-t.sin() * c[0] + t.cos() * c[1]).abs() < 1e-13, "{l} {k}");
                assert!(t.cos() * c[0] + t.sin() * c[1] > 0.0);
            }
        }
        let d = deviation(&sheet, &s);
        assert!(d.max < 1e-3, "{d:?}");
    }

    #[test]
    fn pieces_are_the_periodic_sheet() {
        let (rows, cols) = (16, 64);
        let (z, th, r, xy) = samples_of(rows, cols, |t, z| 3.0 + 0.5 * (3.0 * t).cos() + 0.2 * z, true);
        let s = Samples { rows, cols, radii: &r, xy: &xy, z: &z, theta_even: &th, theta_odd: &th, period_start: Some(0.3) };
        for n in [17, 20] {
            let sheet = fit_sheet(&s, 3, 8, n, 0.0).unwrap();
            let (a, b) = sheet.u.domain();
            let m = sheet.half_turn_cut();
            assert!((m - a - std::f64::consts::PI).abs() < 0.2);
            let pcs = sheet.pieces(&[a, m, b]);
            assert_eq!(pcs.len(), 2);
            for (pc, (lo, hi)) in pcs.iter().zip([(a, m), (m, b)]) {
                assert_eq!(pc.u_knots.len(), pc.ctrl.len() + 4);
                for k in 0..=40 {
                    let u = lo + (hi - lo) * k as f64 / 40.0;
                    for v in [0.0, 1.3, z[rows - 1]] {
                        let (x, y) = (sheet.point(u, v), eval_patch(pc, u, v));
                        assert!((0..3).all(|c| (x[c] - y[c]).abs() < 1e-12), "{n} {u} {v} {x:?} {y:?}");
                    }
                }
            }
            // The seam and the cut are shared bit for bit.
            assert_eq!(pcs[0].ctrl[0], pcs[1].ctrl[pcs[1].ctrl.len() - 1]);
            assert_eq!(pcs[0].ctrl[pcs[0].ctrl.len() - 1], pcs[1].ctrl[0]);
        }
    }
}
