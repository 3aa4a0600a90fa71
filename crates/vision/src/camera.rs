//! Lens model (OpenCV's pinhole + radial/tangential distortion) and the
//! pitch homography.
//!
//! Only the found points are undistorted (as SSL-Vision does), never whole
//! frames: `undistort_px` maps a raw pixel to the pixel it would be in an
//! ideal pinhole image with the same camera matrix (OpenCV's `undistortPoints`
//! with `P = K`).

use crate::calibration::CameraConfig;

/// OpenCV camera model: `fx, fy, cx, cy` and `k1, k2, p1, p2, k3`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraModel {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
    pub k3: f64,
}

impl CameraModel {
    pub fn from_config(c: &CameraConfig) -> Self {
        let [k1, k2, p1, p2, k3] = c.distortion;
        CameraModel {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            k1,
            k2,
            p1,
            p2,
            k3,
        }
    }

    /// Distort normalised ideal coordinates (x, y) (OpenCV's forward model).
    pub fn distort_normalised(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        (xd, yd)
    }

    /// Jacobian of [`CameraModel::distort_normalised`] at (x, y):
    /// `[dxd/dx, dxd/dy, dyd/dx, dyd/dy]`.
    pub fn jacobian(&self, x: f64, y: f64) -> [f64; 4] {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d radial / d (r^2)
        let dr = self.k1 + r2 * (2.0 * self.k2 + 3.0 * self.k3 * r2);
        let cross = 2.0 * (x * y * dr + self.p1 * x + self.p2 * y);
        [
            radial + 2.0 * x * x * dr + 2.0 * self.p1 * y + 6.0 * self.p2 * x,
            cross,
            cross,
            radial + 2.0 * y * y * dr + 6.0 * self.p1 * y + 2.0 * self.p2 * x,
        ]
    }

    /// Ideal (undistorted) pixel -> raw pixel.
    pub fn distort_px(&self, p: [f64; 2]) -> [f64; 2] {
        let x = (p[0] - self.cx) / self.fx;
        let y = (p[1] - self.cy) / self.fy;
        let (xd, yd) = self.distort_normalised(x, y);
        [xd * self.fx + self.cx, yd * self.fy + self.cy]
    }

    /// Raw pixel -> ideal (undistorted) pixel. Newton iteration on the
    /// forward model with its analytic Jacobian (converges to well under
    /// 1e-6 px inside the image for lenses like the 2016 one); falls back
    /// to the last iterate.
    pub fn undistort_px(&self, p: [f64; 2]) -> [f64; 2] {
        let xd = (p[0] - self.cx) / self.fx;
        let yd = (p[1] - self.cy) / self.fy;
        let (mut x, mut y) = (xd, yd);
        for _ in 0..20 {
            let (fx, fy) = self.distort_normalised(x, y);
            let (ex, ey) = (fx - xd, fy - yd);
            if ex * ex + ey * ey < 1e-20 {
                break;
            }
            let [j11, j12, j21, j22] = self.jacobian(x, y);
            let det = j11 * j22 - j12 * j21;
            if !det.is_finite() || det.abs() < 1e-12 {
                break;
            }
            x -= (j22 * ex - j12 * ey) / det;
            y -= (-j21 * ex + j11 * ey) / det;
        }
        [x * self.fx + self.cx, y * self.fy + self.cy]
    }
}

/// A plane-to-plane projective map (3 x 3, row-major, h\[8\] = 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homography(pub [f64; 9]);

impl Homography {
    /// The homography taking each `src[i]` to `dst[i]`. `None` when three of
    /// the points are (nearly) collinear.
    pub fn from_points(src: &[[f64; 2]; 4], dst: &[[f64; 2]; 4]) -> Option<Self> {
        // 8 x 9 augmented system, Gaussian elimination with partial pivoting.
        let mut a = [[0.0f64; 9]; 8];
        for i in 0..4 {
            let [x, y] = src[i];
            let [u, v] = dst[i];
            a[2 * i] = [x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y, u];
            a[2 * i + 1] = [0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y, v];
        }
        for col in 0..8 {
            let pivot = (col..8).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
            if a[pivot][col].abs() < 1e-12 {
                return None;
            }
            a.swap(col, pivot);
            let pivot_row = a[col];
            for (row, r) in a.iter_mut().enumerate() {
                if row != col {
                    let f = r[col] / pivot_row[col];
                    for (x, p) in r[col..].iter_mut().zip(&pivot_row[col..]) {
                        *x -= f * p;
                    }
                }
            }
        }
        let mut h = [0.0; 9];
        for i in 0..8 {
            h[i] = a[i][8] / a[i][i];
        }
        h[8] = 1.0;
        h.iter().all(|v| v.is_finite()).then_some(Homography(h))
    }

    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let h = &self.0;
        let w = h[6] * p[0] + h[7] * p[1] + h[8];
        [
            (h[0] * p[0] + h[1] * p[1] + h[2]) / w,
            (h[3] * p[0] + h[4] * p[1] + h[5]) / w,
        ]
    }

    pub fn inverse(&self) -> Option<Self> {
        let m = &self.0;
        let det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
            + m[2] * (m[3] * m[7] - m[4] * m[6]);
        if !det.is_finite() || det.abs() < 1e-15 {
            return None;
        }
        let inv = [
            (m[4] * m[8] - m[5] * m[7]) / det,
            (m[2] * m[7] - m[1] * m[8]) / det,
            (m[1] * m[5] - m[2] * m[4]) / det,
            (m[5] * m[6] - m[3] * m[8]) / det,
            (m[0] * m[8] - m[2] * m[6]) / det,
            (m[2] * m[3] - m[0] * m[5]) / det,
            (m[3] * m[7] - m[4] * m[6]) / det,
            (m[1] * m[6] - m[0] * m[7]) / det,
            (m[0] * m[4] - m[1] * m[3]) / det,
        ];
        let s = inv[8];
        if s.abs() < 1e-15 {
            return None;
        }
        Some(Homography(inv.map(|v| v / s)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::CameraConfig;

    #[test]
    fn undistort_inverts_distort_over_the_image() {
        let cam = CameraModel::from_config(&CameraConfig::default());
        for y in (0..480).step_by(40) {
            for x in (0..640).step_by(40) {
                let raw = [x as f64, y as f64];
                let ideal = cam.undistort_px(raw);
                let back = cam.distort_px(ideal);
                assert!(
                    (back[0] - raw[0]).abs() < 1e-6 && (back[1] - raw[1]).abs() < 1e-6,
                    "{raw:?} -> {ideal:?} -> {back:?}"
                );
            }
        }
    }

    /// A lens with every coefficient (the 2016 one has no tangential or
    /// k3 terms to speak of).
    fn strong_lens() -> CameraModel {
        CameraModel {
            fx: 500.0,
            fy: 480.0,
            cx: 322.0,
            cy: 236.0,
            k1: -0.31,
            k2: 0.12,
            p1: 0.004,
            p2: -0.003,
            k3: -0.02,
        }
    }

    #[test]
    fn jacobian_is_that_of_the_forward_model() {
        let cam = strong_lens();
        let h = 1e-6;
        for (x, y) in [
            (0.0, 0.0),
            (0.3, -0.2),
            (-0.55, 0.41),
            (0.62, 0.47),
            (-0.1, -0.6),
        ] {
            let (fx, fy) = cam.distort_normalised(x, y);
            let (ax, ay) = cam.distort_normalised(x + h, y);
            let (bx, by) = cam.distort_normalised(x, y + h);
            let numeric = [(ax - fx) / h, (bx - fx) / h, (ay - fy) / h, (by - fy) / h];
            let j = cam.jacobian(x, y);
            for k in 0..4 {
                assert!(
                    (j[k] - numeric[k]).abs() < 1e-5,
                    "({x}, {y}) {k}: {j:?} vs {numeric:?}"
                );
            }
        }
    }

    #[test]
    fn undistort_inverts_a_strong_lens() {
        let cam = strong_lens();
        for y in (0..480).step_by(48) {
            for x in (0..640).step_by(48) {
                let raw = [x as f64, y as f64];
                let back = cam.distort_px(cam.undistort_px(raw));
                assert!(
                    (back[0] - raw[0]).abs() < 1e-6 && (back[1] - raw[1]).abs() < 1e-6,
                    "{raw:?} -> {back:?}"
                );
            }
        }
    }

    #[test]
    fn homography_maps_corners_and_inverts() {
        let src = [[10.0, 20.0], [600.0, 30.0], [620.0, 460.0], [5.0, 450.0]];
        let dst = [[0.0, 2200.0], [3000.0, 2200.0], [3000.0, 0.0], [0.0, 0.0]];
        let h = Homography::from_points(&src, &dst).unwrap();
        let inv = h.inverse().unwrap();
        for i in 0..4 {
            let p = h.apply(src[i]);
            assert!((p[0] - dst[i][0]).abs() < 1e-6 && (p[1] - dst[i][1]).abs() < 1e-6);
            let q = inv.apply(dst[i]);
            assert!((q[0] - src[i][0]).abs() < 1e-6 && (q[1] - src[i][1]).abs() < 1e-6);
        }
        assert!(
            Homography::from_points(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]], &dst)
                .is_none()
        );
    }
}
