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

/// Cholesky factor `L` (row-major, lower) of the symmetric positive
/// definite `n x n` matrix `a`. `None` when `a` is not positive definite.
pub fn cholesky_factor(a: &[f64], n: usize) -> Option<Vec<f64>> {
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
    Some(l)
}

/// Solve `L L^T x = b` with a factor from [`cholesky_factor`].
pub fn cholesky_apply(l: &[f64], n: usize, b: &[f64]) -> Vec<f64> {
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
    x
}

/// Solve `A x = b` for symmetric positive definite `A` (`n x n`,
/// row-major) by Cholesky. `None` when `A` is not positive definite.
pub fn cholesky_solve(a: &[f64], n: usize, b: &[f64]) -> Option<Vec<f64>> {
    let l = cholesky_factor(a, n)?;
    let x = cholesky_apply(&l, n, b);
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Solve the symmetric positive definite system `A x = b` whose unknowns
/// are `nf` shared ones followed by blocks of 6 that couple only with the
/// shared ones (bundle adjustment: intrinsics, then one pose per view), by
/// the Schur complement. Also returns the Schur complement `S` (`nf x nf`),
/// whose inverse is the shared block of `A^-1`. `None` when not positive
/// definite.
pub fn schur_solve(a: &[f64], n: usize, nf: usize, b: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
    const P: usize = 6;
    if n < nf || (n - nf) % P != 0 {
        return None;
    }
    let nv = (n - nf) / P;
    let mut s = vec![0.0; nf * nf];
    for i in 0..nf {
        s[i * nf..(i + 1) * nf].copy_from_slice(&a[i * n..i * n + nf]);
    }
    let mut rs = b[..nf].to_vec();
    // per block: X = C^-1 B^T (P x nf, row-major) and y = C^-1 b_v
    let mut xs = Vec::with_capacity(nv);
    let mut ys = Vec::with_capacity(nv);
    for v in 0..nv {
        let off = nf + P * v;
        let mut c = vec![0.0; P * P];
        for i in 0..P {
            c[i * P..(i + 1) * P].copy_from_slice(&a[(off + i) * n + off..(off + i) * n + off + P]);
        }
        let l = cholesky_factor(&c, P)?;
        let mut x = vec![0.0; P * nf];
        for k in 0..nf {
            let col: Vec<f64> = (0..P).map(|i| a[k * n + off + i]).collect();
            let sol = cholesky_apply(&l, P, &col);
            for i in 0..P {
                x[i * nf + k] = sol[i];
            }
        }
        let y = cholesky_apply(&l, P, &b[off..off + P]);
        // S -= B X, rs -= B y
        for i in 0..nf {
            let brow = &a[i * n + off..i * n + off + P];
            for j in 0..nf {
                let mut acc = 0.0;
                for q in 0..P {
                    acc += brow[q] * x[q * nf + j];
                }
                s[i * nf + j] -= acc;
            }
            rs[i] -= (0..P).map(|q| brow[q] * y[q]).sum::<f64>();
        }
        xs.push(x);
        ys.push(y);
    }
    let da = if nf > 0 {
        cholesky_solve(&s, nf, &rs)?
    } else {
        Vec::new()
    };
    let mut out = da.clone();
    for v in 0..nv {
        for i in 0..P {
            let corr: f64 = (0..nf).map(|k| xs[v][i * nf + k] * da[k]).sum();
            out.push(ys[v][i] - corr);
        }
    }
    out.iter().all(|v| v.is_finite()).then_some((out, s))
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
    fn schur_solve_matches_dense_solve() {
        // 2 shared unknowns, 2 blocks of 6: A = M^T M + I with the block
        // pattern, b arbitrary
        let (nf, n) = (2usize, 14usize);
        let mut a = vec![0.0; n * n];
        let mut seed = 1u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
            ((seed >> 16) & 0x7fff) as f64 / 32768.0 - 0.5
        };
        for r in 0..40 {
            let block = r % 2;
            let mut row = vec![0.0; n];
            for v in row.iter_mut().take(nf) {
                *v = rnd();
            }
            for k in 0..6 {
                row[nf + 6 * block + k] = rnd();
            }
            for i in 0..n {
                for j in 0..n {
                    a[i * n + j] += row[i] * row[j];
                }
            }
        }
        for i in 0..n {
            a[i * n + i] += 0.1;
        }
        let b: Vec<f64> = (0..n).map(|i| i as f64 - 3.0).collect();
        let dense = cholesky_solve(&a, n, &b).unwrap();
        let (x, _) = schur_solve(&a, n, nf, &b).unwrap();
        for i in 0..n {
            assert!(
                (x[i] - dense[i]).abs() < 1e-9,
                "{i}: {} vs {}",
                x[i],
                dense[i]
            );
        }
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
