//! The small dense linear algebra the lens fit needs: symmetric eigen
//! decomposition (cyclic Jacobi), Cholesky solves, 3 x 3 helpers and
//! Rodrigues rotations.

/// Eigen decomposition of the symmetric `n x n` matrix `a` (row-major) by
/// cyclic Jacobi rotations. Returns the eigenvalues in ascending order and
/// the matching eigenvectors (each a `Vec` of length `n`).
pub fn sym_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    assert_eq!(a.len(), n * n);
    let mut m = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i * n + j] * m[i * n + j])
            .sum();
        let scale: f64 = (0..n).map(|i| m[i * n + i] * m[i * n + i]).sum::<f64>() + off;
        if off <= 1e-30 * scale.max(1e-300) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = m[p * n + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let app = m[p * n + p];
                let aqq = m[q * n + q];
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let mkp = m[k * n + p];
                    let mkq = m[k * n + q];
                    m[k * n + p] = c * mkp - s * mkq;
                    m[k * n + q] = s * mkp + c * mkq;
                }
                for k in 0..n {
                    let mpk = m[p * n + k];
                    let mqk = m[q * n + k];
                    m[p * n + k] = c * mpk - s * mqk;
                    m[q * n + k] = s * mpk + c * mqk;
                }
                for k in 0..n {
                    let vkp = v[k * n + p];
                    let vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| m[i * n + i].total_cmp(&m[j * n + j]));
    let vals = order.iter().map(|&i| m[i * n + i]).collect();
    let vecs = order
        .iter()
        .map(|&i| (0..n).map(|k| v[k * n + i]).collect())
        .collect();
    (vals, vecs)
}

/// The unit vector `x` minimising `|A x|` for the `rows x n` matrix `a`
/// (row-major): the eigenvector of `A^T A` with the smallest eigenvalue.
pub fn null_vector(a: &[f64], rows: usize, n: usize) -> Vec<f64> {
    let mut ata = vec![0.0; n * n];
    for r in 0..rows {
        let row = &a[r * n..(r + 1) * n];
        for i in 0..n {
            for j in i..n {
                ata[i * n + j] += row[i] * row[j];
            }
        }
    }
    for i in 0..n {
        for j in 0..i {
            ata[i * n + j] = ata[j * n + i];
        }
    }
    let (_, vecs) = sym_eigen(&ata, n);
    vecs.into_iter().next().expect("n > 0")
}

/// Solve `A x = b` for symmetric positive definite `A` (`n x n`,
/// row-major) by Cholesky. `None` when `A` is not positive definite.
pub fn cholesky_solve(a: &[f64], n: usize, b: &[f64]) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                if s.is_nan() || s <= 0.0 || !s.is_finite() {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * y[k];
        }
        y[i] = s / l[i * n + i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= l[k * n + i] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

pub type Mat3 = [[f64; 3]; 3];

pub fn mat3_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

pub fn mat3_vec(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

pub fn transpose(a: &Mat3) -> Mat3 {
    let mut t = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = a[j][i];
        }
    }
    t
}

pub fn det3(m: &Mat3) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The rotation nearest (Frobenius) to `m`: `U V^T` of its SVD, computed
/// from the eigen decomposition of `M^T M`. `None` for a (near) singular `m`.
pub fn nearest_rotation(m: &Mat3) -> Option<Mat3> {
    let mtm = mat3_mul(&transpose(m), m);
    let flat: Vec<f64> = mtm.iter().flatten().copied().collect();
    let (vals, vecs) = sym_eigen(&flat, 3);
    if vals[0].is_nan() || vals[0] <= 1e-12 * vals[2].max(1e-300) {
        return None;
    }
    // (M^T M)^(-1/2) = V diag(1/sqrt(s)) V^T; R = M (M^T M)^(-1/2)
    let mut inv_sqrt = [[0.0; 3]; 3];
    for (val, vec) in vals.iter().zip(&vecs) {
        let w = 1.0 / val.sqrt();
        for i in 0..3 {
            for j in 0..3 {
                inv_sqrt[i][j] += w * vec[i] * vec[j];
            }
        }
    }
    let r = mat3_mul(m, &inv_sqrt);
    (det3(&r) > 0.0).then_some(r)
}

/// Rotation matrix of the Rodrigues vector `w` (axis times angle).
pub fn rodrigues(w: [f64; 3]) -> Mat3 {
    let theta = norm(w);
    if theta < 1e-12 {
        return [[1.0, -w[2], w[1]], [w[2], 1.0, -w[0]], [-w[1], w[0], 1.0]];
    }
    let k = [w[0] / theta, w[1] / theta, w[2] / theta];
    let (s, c) = theta.sin_cos();
    let v = 1.0 - c;
    [
        [
            c + k[0] * k[0] * v,
            k[0] * k[1] * v - k[2] * s,
            k[0] * k[2] * v + k[1] * s,
        ],
        [
            k[1] * k[0] * v + k[2] * s,
            c + k[1] * k[1] * v,
            k[1] * k[2] * v - k[0] * s,
        ],
        [
            k[2] * k[0] * v - k[1] * s,
            k[2] * k[1] * v + k[0] * s,
            c + k[2] * k[2] * v,
        ],
    ]
}

/// Rodrigues vector of the rotation matrix `r`.
pub fn rodrigues_inverse(r: &Mat3) -> [f64; 3] {
    let tr = r[0][0] + r[1][1] + r[2][2];
    let cos = ((tr - 1.0) / 2.0).clamp(-1.0, 1.0);
    let theta = cos.acos();
    let axis_raw = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]];
    if theta < 1e-9 {
        return [axis_raw[0] / 2.0, axis_raw[1] / 2.0, axis_raw[2] / 2.0];
    }
    if theta > std::f64::consts::PI - 1e-6 {
        // near 180 degrees: axis from the diagonal of (R + I) / 2 = k k^T
        let d = [
            ((r[0][0] + 1.0) / 2.0).max(0.0).sqrt(),
            ((r[1][1] + 1.0) / 2.0).max(0.0).sqrt(),
            ((r[2][2] + 1.0) / 2.0).max(0.0).sqrt(),
        ];
        let i = (0..3).max_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap_or(0);
        let mut k = [0.0; 3];
        k[i] = d[i];
        for j in 0..3 {
            if j != i {
                k[j] = (r[i][j] + r[j][i]) / (4.0 * d[i]);
            }
        }
        let n = norm(k);
        return [k[0] / n * theta, k[1] / n * theta, k[2] / n * theta];
    }
    let s = 2.0 * theta.sin();
    [
        axis_raw[0] / s * theta,
        axis_raw[1] / s * theta,
        axis_raw[2] / s * theta,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_eigen_reconstructs_matrix() {
        let a = [4.0, 1.0, 2.0, 1.0, 3.0, 0.5, 2.0, 0.5, 5.0];
        let (vals, vecs) = sym_eigen(&a, 3);
        assert!(vals[0] <= vals[1] && vals[1] <= vals[2]);
        for (val, v) in vals.iter().zip(&vecs) {
            for i in 0..3 {
                let av: f64 = (0..3).map(|j| a[i * 3 + j] * v[j]).sum();
                assert!((av - val * v[i]).abs() < 1e-10, "{av} vs {}", val * v[i]);
            }
        }
    }

    #[test]
    fn cholesky_solves_and_rejects_indefinite() {
        let a = [4.0, 2.0, 2.0, 3.0];
        let x = cholesky_solve(&a, 2, &[2.0, 1.0]).unwrap();
        assert!((4.0 * x[0] + 2.0 * x[1] - 2.0).abs() < 1e-12);
        assert!((2.0 * x[0] + 3.0 * x[1] - 1.0).abs() < 1e-12);
        assert!(cholesky_solve(&[1.0, 2.0, 2.0, 1.0], 2, &[1.0, 1.0]).is_none());
    }

    #[test]
    fn rodrigues_roundtrips() {
        for w in [
            [0.1, -0.2, 0.3],
            [0.0, 0.0, 0.0],
            [3.0, 0.5, -0.2],
            [0.0, 3.1, 0.0],
        ] {
            let r = rodrigues(w);
            assert!((det3(&r) - 1.0).abs() < 1e-9);
            let back = rodrigues(rodrigues_inverse(&r));
            for i in 0..3 {
                for j in 0..3 {
                    assert!((back[i][j] - r[i][j]).abs() < 1e-6, "{w:?}");
                }
            }
        }
    }

    #[test]
    fn nearest_rotation_of_scaled_rotation() {
        let r = rodrigues([0.3, -0.1, 0.7]);
        let mut m = r;
        for row in &mut m {
            for v in row.iter_mut() {
                *v *= 2.5;
            }
        }
        m[0][1] += 0.01;
        let q = nearest_rotation(&m).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                assert!((q[i][j] - r[i][j]).abs() < 1e-2);
            }
        }
    }
}
