//! Lens model fit from views of a planar target (Zhang's method).
//!
//! 1. Per view, the homography target plane -> image (normalised DLT).
//! 2. Intrinsics from the homographies: Zhang's closed form (zero skew), and
//!    OpenCV's `initIntrinsicParams2D` variant (principal point at the image
//!    centre, only fx and fy solved), which still works when the views are
//!    nearly parallel planes. Both are refined and the better kept.
//! 3. Per-view poses from `K^-1 H`.
//! 4. Levenberg-Marquardt over fx, fy, cx, cy, k1, k2, p1, p2, k3 and every
//!    view's pose (Rodrigues vector, translation), minimising the squared
//!    reprojection error, with the projection of
//!    [`CameraModel::distort_normalised`]: first with the distortion held at
//!    zero, then all together.

use super::linalg::{
    Mat3, cholesky_solve, cross, mat3_mul, mat3_vec, nearest_rotation, norm, null_vector,
    rodrigues, rodrigues_inverse, schur_solve,
};
use crate::camera::CameraModel;

/// Number of intrinsic parameters: fx, fy, cx, cy, k1, k2, p1, p2, k3.
pub const N_INTRINSICS: usize = 9;

/// Which parameters the fit may change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Per parameter, in the order fx, fy, cx, cy, k1, k2, p1, p2, k3:
    /// `true` holds it at its initial value (0 for the distortion).
    pub fixed: [bool; N_INTRINSICS],
    /// Start from this camera instead of the closed-form estimates
    /// (OpenCV's `CALIB_USE_INTRINSIC_GUESS`); fixed parameters keep its
    /// values.
    pub initial: Option<CameraModel>,
    /// Hold fx and fy at these values (the principal point starts at the
    /// image centre, the distortion at zero). For views that leave the focal
    /// length loosely determined (boards all nearly parallel to the image).
    pub focal: Option<[f64; 2]>,
    pub max_iterations: usize,
}

impl Default for FitOptions {
    /// Everything free (OpenCV's `calibrateCamera` with no flags).
    fn default() -> Self {
        FitOptions {
            fixed: [false; N_INTRINSICS],
            initial: None,
            focal: None,
            max_iterations: 200,
        }
    }
}

/// A view's pose: target point X maps to camera `R(rvec) X + tvec`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub rvec: [f64; 3],
    pub tvec: [f64; 3],
}

/// Result of [`calibrate`].
#[derive(Clone, Debug)]
pub struct Fit {
    pub camera: CameraModel,
    pub poses: Vec<Pose>,
    /// sqrt(sum of squared pixel distances / number of points): OpenCV's
    /// `calibrateCamera` return value.
    pub rms: f64,
    /// The same per view.
    pub per_view_rms: Vec<f64>,
    /// Levenberg-Marquardt iterations (both stages).
    pub iterations: usize,
    /// Standard deviation of each intrinsic parameter (fx, fy, cx, cy, k1,
    /// k2, p1, p2, k3) from the final normal equations and the residual
    /// variance; 0 for fixed parameters, NaN when the equations are
    /// singular. Large values mean the views do not determine that value.
    pub std_dev: [f64; N_INTRINSICS],
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("need at least {need} views, got {got}")]
    TooFewViews { got: usize, need: usize },
    #[error("view {view}: {got} image points for {expected} target points")]
    PointCount {
        view: usize,
        got: usize,
        expected: usize,
    },
    #[error("the target needs at least 4 points, got {0}")]
    TooFewPoints(usize),
    #[error("view {0}: degenerate (no homography: points collinear or not finite)")]
    DegenerateView(usize),
    #[error("the fit did not converge to a valid camera: {0}")]
    NoSolution(String),
}

/// Project the target point `(x, y, 0)` through `cam` and `pose`. `None`
/// if it is behind the camera.
pub fn project(cam: &CameraModel, pose: &Pose, p: [f64; 2]) -> Option<[f64; 2]> {
    let r = rodrigues(pose.rvec);
    project_with(cam, &r, pose.tvec, p)
}

fn project_with(cam: &CameraModel, r: &Mat3, t: [f64; 3], p: [f64; 2]) -> Option<[f64; 2]> {
    let xc = r[0][0] * p[0] + r[0][1] * p[1] + t[0];
    let yc = r[1][0] * p[0] + r[1][1] * p[1] + t[1];
    let zc = r[2][0] * p[0] + r[2][1] * p[1] + t[2];
    if zc.is_nan() || zc <= 1e-9 {
        return None;
    }
    let (xd, yd) = cam.distort_normalised(xc / zc, yc / zc);
    Some([cam.fx * xd + cam.cx, cam.fy * yd + cam.cy])
}

fn camera_of(g: &[f64; N_INTRINSICS]) -> CameraModel {
    CameraModel {
        fx: g[0],
        fy: g[1],
        cx: g[2],
        cy: g[3],
        k1: g[4],
        k2: g[5],
        p1: g[6],
        p2: g[7],
        k3: g[8],
    }
}

/// Homography target plane -> image by the normalised DLT. Row-major 3 x 3.
pub fn homography(obj: &[[f64; 2]], img: &[[f64; 2]]) -> Option<Mat3> {
    let n = obj.len();
    if n < 4 || img.len() != n {
        return None;
    }
    let norm_of = |pts: &[[f64; 2]]| -> Mat3 {
        let k = pts.len() as f64;
        let mx = pts.iter().map(|p| p[0]).sum::<f64>() / k;
        let my = pts.iter().map(|p| p[1]).sum::<f64>() / k;
        let d = pts
            .iter()
            .map(|p| (p[0] - mx).hypot(p[1] - my))
            .sum::<f64>()
            / k;
        let s = if d > 1e-12 {
            std::f64::consts::SQRT_2 / d
        } else {
            1.0
        };
        [[s, 0.0, -s * mx], [0.0, s, -s * my], [0.0, 0.0, 1.0]]
    };
    let to = norm_of(obj);
    let ti = norm_of(img);
    let mut a = vec![0.0; 2 * n * 9];
    for k in 0..n {
        let [x, y, _] = mat3_vec(&to, [obj[k][0], obj[k][1], 1.0]);
        let [u, v, _] = mat3_vec(&ti, [img[k][0], img[k][1], 1.0]);
        a[(2 * k) * 9..(2 * k + 1) * 9].copy_from_slice(&[
            x,
            y,
            1.0,
            0.0,
            0.0,
            0.0,
            -u * x,
            -u * y,
            -u,
        ]);
        a[(2 * k + 1) * 9..(2 * k + 2) * 9].copy_from_slice(&[
            0.0,
            0.0,
            0.0,
            x,
            y,
            1.0,
            -v * x,
            -v * y,
            -v,
        ]);
    }
    let h = null_vector(&a, 2 * n, 9);
    let hn = [[h[0], h[1], h[2]], [h[3], h[4], h[5]], [h[6], h[7], h[8]]];
    // H = Ti^-1 Hn To
    let s = ti[0][0];
    let ti_inv = [
        [1.0 / s, 0.0, -ti[0][2] / s],
        [0.0, 1.0 / s, -ti[1][2] / s],
        [0.0, 0.0, 1.0],
    ];
    let mut hm = mat3_mul(&mat3_mul(&ti_inv, &hn), &to);
    let scale = hm[2][2];
    let div = if scale.abs() > 1e-12 {
        scale
    } else {
        norm(hm[2])
    };
    if div.is_nan() || div.abs() <= 1e-300 {
        return None;
    }
    for row in &mut hm {
        for v in row.iter_mut() {
            *v /= div;
        }
    }
    hm.iter().flatten().all(|v| v.is_finite()).then_some(hm)
}

/// Zhang's closed form, zero skew, from homographies already expressed in
/// normalised image coordinates. Returns (fx, fy, cx, cy) in those
/// coordinates.
fn zhang_intrinsics(hs: &[Mat3]) -> Option<[f64; 4]> {
    let v = |h: &Mat3, i: usize, j: usize| -> [f64; 6] {
        // column i of H: (h[0][i], h[1][i], h[2][i])
        let (a1, a2, a3) = (h[0][i], h[1][i], h[2][i]);
        let (b1, b2, b3) = (h[0][j], h[1][j], h[2][j]);
        [
            a1 * b1,
            a1 * b2 + a2 * b1,
            a2 * b2,
            a3 * b1 + a1 * b3,
            a3 * b2 + a2 * b3,
            a3 * b3,
        ]
    };
    let mut rows: Vec<f64> = Vec::new();
    for h in hs {
        // scale each homography so its constraints weigh alike
        let s = norm([h[0][0], h[1][0], h[2][0]]).max(norm([h[0][1], h[1][1], h[2][1]]));
        let mut hh = *h;
        for row in &mut hh {
            for x in row.iter_mut() {
                *x /= s;
            }
        }
        rows.extend_from_slice(&v(&hh, 0, 1));
        let v11 = v(&hh, 0, 0);
        let v22 = v(&hh, 1, 1);
        rows.extend((0..6).map(|k| v11[k] - v22[k]));
    }
    // zero skew: B12 = 0
    rows.extend_from_slice(&[0.0, 10.0, 0.0, 0.0, 0.0, 0.0]);
    let nrows = rows.len() / 6;
    if nrows < 6 {
        return None;
    }
    let b = null_vector(&rows, nrows, 6);
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    if den.is_nan() || den.abs() <= 1e-300 || b11.abs() < 1e-300 {
        return None;
    }
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha2 = lambda / b11;
    let beta2 = lambda * b11 / den;
    if !(alpha2 > 0.0 && beta2 > 0.0) {
        return None;
    }
    let alpha = alpha2.sqrt();
    let beta = beta2.sqrt();
    let u0 = -b13 * alpha2 / lambda;
    let out = [alpha, beta, u0, v0];
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// OpenCV's `initIntrinsicParams2D`: principal point at the centre
/// (0, 0 in normalised coordinates), fx and fy by least squares.
fn centred_intrinsics(hs: &[Mat3]) -> Option<[f64; 4]> {
    // unknowns a = 1/fx^2, b = 1/fy^2
    let (mut s11, mut s12, mut s22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for h in hs {
        let s = norm([h[0][0], h[1][0], h[2][0]]).max(norm([h[0][1], h[1][1], h[2][1]]));
        let c = |r: usize, k: usize| h[r][k] / s;
        let eqs = [
            (c(0, 0) * c(0, 1), c(1, 0) * c(1, 1), -c(2, 0) * c(2, 1)),
            (
                c(0, 0) * c(0, 0) - c(0, 1) * c(0, 1),
                c(1, 0) * c(1, 0) - c(1, 1) * c(1, 1),
                -(c(2, 0) * c(2, 0) - c(2, 1) * c(2, 1)),
            ),
        ];
        for (x, y, r) in eqs {
            s11 += x * x;
            s12 += x * y;
            s22 += y * y;
            r1 += x * r;
            r2 += y * r;
        }
    }
    let det = s11 * s22 - s12 * s12;
    let (a, b) = if det.abs() > 1e-300 {
        ((s22 * r1 - s12 * r2) / det, (s11 * r2 - s12 * r1) / det)
    } else {
        (0.0, 0.0)
    };
    // as OpenCV: absolute values; unusable -> a 90 degree field of view
    let f = |v: f64| {
        let v = v.abs();
        if v > 1e-12 && v.is_finite() {
            (1.0 / v).sqrt()
        } else {
            1.0
        }
    };
    Some([f(a), f(b), 0.0, 0.0])
}

/// Pose of a view from its homography and the camera matrix (no
/// distortion).
fn pose_from_homography(h: &Mat3, k: [f64; 4]) -> Option<Pose> {
    let [fx, fy, cx, cy] = k;
    let kinv = |v: [f64; 3]| [(v[0] - cx * v[2]) / fx, (v[1] - cy * v[2]) / fy, v[2]];
    let m1 = kinv([h[0][0], h[1][0], h[2][0]]);
    let m2 = kinv([h[0][1], h[1][1], h[2][1]]);
    let m3 = kinv([h[0][2], h[1][2], h[2][2]]);
    let mut lambda = 2.0 / (norm(m1) + norm(m2));
    if !lambda.is_finite() {
        return None;
    }
    if m3[2] * lambda < 0.0 {
        lambda = -lambda;
    }
    let r1 = m1.map(|x| x * lambda);
    let r2 = m2.map(|x| x * lambda);
    let t = m3.map(|x| x * lambda);
    let r3 = cross(r1, r2);
    let m = [
        [r1[0], r2[0], r3[0]],
        [r1[1], r2[1], r3[1]],
        [r1[2], r2[2], r3[2]],
    ];
    let r = nearest_rotation(&m)?;
    Some(Pose {
        rvec: rodrigues_inverse(&r),
        tvec: t,
    })
}

/// Fit the lens model to `views`, each the image positions of the planar
/// target points `object` (target units, z = 0), in an image of `width` x
/// `height` pixels. At least 3 views.
pub fn calibrate(
    object: &[[f64; 2]],
    views: &[Vec<[f64; 2]>],
    width: u32,
    height: u32,
    options: &FitOptions,
) -> Result<Fit, FitError> {
    const MIN_VIEWS: usize = 3;
    if views.len() < MIN_VIEWS {
        return Err(FitError::TooFewViews {
            got: views.len(),
            need: MIN_VIEWS,
        });
    }
    if object.len() < 4 {
        return Err(FitError::TooFewPoints(object.len()));
    }
    for (i, v) in views.iter().enumerate() {
        if v.len() != object.len() {
            return Err(FitError::PointCount {
                view: i,
                got: v.len(),
                expected: object.len(),
            });
        }
    }
    let hs: Vec<Mat3> = views
        .iter()
        .enumerate()
        .map(|(i, v)| homography(object, v).ok_or(FitError::DegenerateView(i)))
        .collect::<Result<_, _>>()?;
    // normalised image coordinates: N = [1/s 0 -w/2s; 0 1/s -h/2s; 0 0 1]
    let s = (width.max(height) as f64 / 2.0).max(1.0);
    let (c0x, c0y) = (width as f64 / 2.0, height as f64 / 2.0);
    let nmat = [
        [1.0 / s, 0.0, -c0x / s],
        [0.0, 1.0 / s, -c0y / s],
        [0.0, 0.0, 1.0],
    ];
    let hn: Vec<Mat3> = hs.iter().map(|h| mat3_mul(&nmat, h)).collect();
    let to_px = |k: [f64; 4]| [k[0] * s, k[1] * s, k[2] * s + c0x, k[3] * s + c0y];
    let mut starts: Vec<[f64; 4]> = Vec::new();
    if let Some([fx, fy]) = options.focal {
        if !(fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0) {
            return Err(FitError::NoSolution(format!(
                "focal lengths {fx}, {fy} must be positive"
            )));
        }
        starts.push([fx, fy, c0x, c0y]);
    } else if let Some(c) = options.initial {
        starts.push([c.fx, c.fy, c.cx, c.cy]);
    } else if let Some(k) = zhang_intrinsics(&hn) {
        let k = to_px(k);
        // a principal point far outside the image is a failed closed form
        if k[2] > -0.5 * width as f64
            && k[2] < 1.5 * width as f64
            && k[3] > -0.5 * height as f64
            && k[3] < 1.5 * height as f64
        {
            starts.push(k);
        }
    }
    if options.initial.is_none() && options.focal.is_none() {
        if let Some(k) = centred_intrinsics(&hn) {
            starts.push(to_px(k));
        }
    }
    let mut best: Option<Fit> = None;
    let mut last_err = String::from("no initial estimate");
    for k in starts {
        match refine_from(object, views, &hs, k, options) {
            Ok(fit) => {
                if best.as_ref().is_none_or(|b| fit.rms < b.rms) {
                    best = Some(fit);
                }
            }
            Err(e) => last_err = e,
        }
    }
    best.ok_or(FitError::NoSolution(last_err))
}

fn refine_from(
    object: &[[f64; 2]],
    views: &[Vec<[f64; 2]>],
    hs: &[Mat3],
    k: [f64; 4],
    options: &FitOptions,
) -> Result<Fit, String> {
    let poses: Vec<Pose> = hs
        .iter()
        .enumerate()
        .map(|(i, h)| {
            pose_from_homography(h, k).ok_or(format!("view {i}: no pose from its homography"))
        })
        .collect::<Result<_, _>>()?;
    let d = options
        .initial
        .map_or([0.0; 5], |c| [c.k1, c.k2, c.p1, c.p2, c.k3]);
    let mut g = [k[0], k[1], k[2], k[3], d[0], d[1], d[2], d[3], d[4]];
    let mut poses = poses;
    // stage 1: the poses alone, under the initial camera (freeing the
    // focal length without the distortion drives it towards zero on
    // near-parallel views: weak perspective then fits the curved corner
    // rows better)
    let fixed1 = [true; N_INTRINSICS];
    let mut it = lm(
        object,
        views,
        &mut g,
        &mut poses,
        &fixed1,
        options.max_iterations,
    );
    // stage 2: everything the options leave free
    let mut fixed = options.fixed;
    if options.focal.is_some() {
        fixed[0] = true;
        fixed[1] = true;
    }
    it += lm(
        object,
        views,
        &mut g,
        &mut poses,
        &fixed,
        options.max_iterations,
    );
    let cam = camera_of(&g);
    if !(cam.fx > 0.0 && cam.fy > 0.0) || g.iter().any(|v| !v.is_finite()) {
        return Err(format!("invalid camera {g:?}"));
    }
    let mut total = 0.0;
    let mut count = 0usize;
    let mut per_view = Vec::with_capacity(views.len());
    for (v, pose) in views.iter().zip(&poses) {
        let r = residuals(&cam, pose, object, v).ok_or("a target point ended behind the camera")?;
        let ss: f64 = r.iter().map(|x| x * x).sum();
        per_view.push((ss / v.len() as f64).sqrt());
        total += ss;
        count += v.len();
    }
    let std_dev = standard_deviations(object, views, &g, &poses, &fixed, total);
    Ok(Fit {
        camera: cam,
        poses,
        rms: (total / count as f64).sqrt(),
        per_view_rms: per_view,
        iterations: it,
        std_dev,
    })
}

/// sqrt(diag((J^T J)^-1) * cost / (residuals - parameters)) for the free
/// intrinsics.
fn standard_deviations(
    object: &[[f64; 2]],
    views: &[Vec<[f64; 2]>],
    g: &[f64; N_INTRINSICS],
    poses: &[Pose],
    fixed: &[bool; N_INTRINSICS],
    cost: f64,
) -> [f64; N_INTRINSICS] {
    let free: Vec<usize> = (0..N_INTRINSICS).filter(|&i| !fixed[i]).collect();
    let n = free.len() + 6 * views.len();
    let m = 2 * object.len() * views.len();
    let mut out = [0.0; N_INTRINSICS];
    let Some((a, _)) = normal_equations(object, views, g, poses, &free) else {
        return out.map(|_| f64::NAN);
    };
    let variance = if m > n {
        cost / (m - n) as f64
    } else {
        f64::NAN
    };
    let zeros = vec![0.0; n];
    let Some((_, schur)) = schur_solve(&a, n, free.len(), &zeros) else {
        return out.map(|_| f64::NAN);
    };
    for (c, &gi) in free.iter().enumerate() {
        let mut e = vec![0.0; free.len()];
        e[c] = 1.0;
        out[gi] = match cholesky_solve(&schur, free.len(), &e) {
            Some(x) if x[c] >= 0.0 => (x[c] * variance).sqrt(),
            _ => f64::NAN,
        };
    }
    out
}

/// (projected - observed), x then y per point.
fn residuals(
    cam: &CameraModel,
    pose: &Pose,
    object: &[[f64; 2]],
    image: &[[f64; 2]],
) -> Option<Vec<f64>> {
    let r = rodrigues(pose.rvec);
    let mut out = Vec::with_capacity(2 * object.len());
    for (o, m) in object.iter().zip(image) {
        let p = project_with(cam, &r, pose.tvec, *o)?;
        out.push(p[0] - m[0]);
        out.push(p[1] - m[1]);
    }
    Some(out)
}

fn total_cost(
    object: &[[f64; 2]],
    views: &[Vec<[f64; 2]>],
    g: &[f64; N_INTRINSICS],
    poses: &[Pose],
) -> f64 {
    let cam = camera_of(g);
    let mut c = 0.0;
    for (v, p) in views.iter().zip(poses) {
        match residuals(&cam, p, object, v) {
            Some(r) => c += r.iter().map(|x| x * x).sum::<f64>(),
            None => return f64::INFINITY,
        }
    }
    c
}

fn pose_param(p: &Pose, k: usize) -> f64 {
    if k < 3 { p.rvec[k] } else { p.tvec[k - 3] }
}

fn pose_param_mut(p: &mut Pose, k: usize) -> &mut f64 {
    if k < 3 {
        &mut p.rvec[k]
    } else {
        &mut p.tvec[k - 3]
    }
}

/// Levenberg-Marquardt with numeric (central difference) Jacobians and the
/// normal equations assembled block by block (a view's residuals depend
/// only on the intrinsics and that view's pose). Returns the iterations.
fn lm(
    object: &[[f64; 2]],
    views: &[Vec<[f64; 2]>],
    g: &mut [f64; N_INTRINSICS],
    poses: &mut [Pose],
    fixed: &[bool; N_INTRINSICS],
    max_iterations: usize,
) -> usize {
    let free: Vec<usize> = (0..N_INTRINSICS).filter(|&i| !fixed[i]).collect();
    let nf = free.len();
    let nv = views.len();
    let n = nf + 6 * nv;
    let mut cost = total_cost(object, views, g, poses);
    if !cost.is_finite() {
        return 0;
    }
    let mut lambda = 1e-3;
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        let Some((a, grad)) = normal_equations(object, views, g, poses, &free) else {
            break;
        };
        let max_diag = (0..n).map(|i| a[i * n + i]).fold(0.0f64, f64::max);
        let floor = 1e-12 * max_diag.max(1e-300);
        let mut improved = false;
        let mut converged = false;
        while lambda < 1e12 {
            let mut damped = a.clone();
            for i in 0..n {
                damped[i * n + i] += lambda * a[i * n + i].max(floor);
            }
            let neg: Vec<f64> = grad.iter().map(|x| -x).collect();
            let Some((delta, _)) = schur_solve(&damped, n, nf, &neg) else {
                lambda *= 10.0;
                continue;
            };
            let mut g2 = *g;
            for (c, &gi) in free.iter().enumerate() {
                g2[gi] += delta[c];
            }
            let mut p2 = poses.to_vec();
            for (vi, p) in p2.iter_mut().enumerate() {
                for k in 0..6 {
                    *pose_param_mut(p, k) += delta[nf + 6 * vi + k];
                }
            }
            let c2 = if g2[0] > 0.0 && g2[1] > 0.0 {
                total_cost(object, views, &g2, &p2)
            } else {
                f64::INFINITY
            };
            if c2 < cost {
                let gain = (cost - c2) / cost.max(1e-300);
                *g = g2;
                poses.copy_from_slice(&p2);
                cost = c2;
                lambda = (lambda * 0.3).max(1e-12);
                improved = true;
                if gain < 1e-10 {
                    converged = true;
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved || converged || cost < 1e-24 {
            break;
        }
    }
    iterations
}

/// Normal equations J^T J and gradient J^T r at the current parameters
/// (free intrinsics first, then 6 per view), with numeric (central
/// difference) Jacobians assembled view by view. `None` if a point is
/// behind the camera.
fn normal_equations(
    object: &[[f64; 2]],
    views: &[Vec<[f64; 2]>],
    g: &[f64; N_INTRINSICS],
    poses: &[Pose],
    free: &[usize],
) -> Option<(Vec<f64>, Vec<f64>)> {
    let nf = free.len();
    let n = nf + 6 * views.len();
    let step_of = |v: f64| 1e-6 * v.abs().max(1e-2);
    let mut a = vec![0.0; n * n];
    let mut grad = vec![0.0; n];
    let cam = camera_of(g);
    for (vi, (view, pose)) in views.iter().zip(poses.iter()).enumerate() {
        let r0 = residuals(&cam, pose, object, view)?;
        let m = r0.len();
        // columns: free intrinsics then the 6 pose parameters
        let mut cols: Vec<Vec<f64>> = Vec::with_capacity(nf + 6);
        for &gi in free {
            let h = step_of(g[gi]);
            let mut gp = *g;
            gp[gi] += h;
            let mut gm = *g;
            gm[gi] -= h;
            let (rp, rm) = (
                residuals(&camera_of(&gp), pose, object, view),
                residuals(&camera_of(&gm), pose, object, view),
            );
            match (rp, rm) {
                (Some(rp), Some(rm)) => {
                    cols.push((0..m).map(|k| (rp[k] - rm[k]) / (2.0 * h)).collect())
                }
                _ => cols.push(vec![0.0; m]),
            }
        }
        for k in 0..6 {
            let h = step_of(pose_param(pose, k));
            let mut pp = *pose;
            *pose_param_mut(&mut pp, k) += h;
            let mut pm = *pose;
            *pose_param_mut(&mut pm, k) -= h;
            match (
                residuals(&cam, &pp, object, view),
                residuals(&cam, &pm, object, view),
            ) {
                (Some(rp), Some(rm)) => {
                    cols.push((0..m).map(|q| (rp[q] - rm[q]) / (2.0 * h)).collect())
                }
                _ => cols.push(vec![0.0; m]),
            }
        }
        let index = |c: usize| if c < nf { c } else { nf + 6 * vi + (c - nf) };
        for c1 in 0..nf + 6 {
            let i1 = index(c1);
            grad[i1] += cols[c1].iter().zip(&r0).map(|(x, y)| x * y).sum::<f64>();
            for c2 in c1..nf + 6 {
                let i2 = index(c2);
                let v: f64 = cols[c1].iter().zip(&cols[c2]).map(|(x, y)| x * y).sum();
                a[i1 * n + i2] += v;
                if i1 != i2 {
                    a[i2 * n + i1] += v;
                }
            }
        }
    }
    Some((a, grad))
}
