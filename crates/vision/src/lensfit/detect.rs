//! Chessboard inner-corner detection.
//!
//! 1. Grey image, light Gaussian blur.
//! 2. X-corner response (the ChESS detector of Bennett and Lasenby, 2014):
//!    16 samples on a ring round each pixel; an X corner has opposite ring
//!    points alike and quarter-turned points opposite. Local maxima are the
//!    candidates.
//! 3. A lattice is grown from a seed candidate and its two nearest
//!    non-parallel neighbours, predicting each next corner from the found
//!    ones (so perspective and lens distortion are followed), until it
//!    stops. It must be exactly the pattern's size.
//! 4. Validation: the squares of the board (including the outer ring of
//!    squares beyond the inner corners) must alternate dark and light.
//! 5. Ordering (see [`find_chessboard`]) and sub-pixel refinement with the
//!    gradient method of OpenCV's `cornerSubPix`, on the lightly blurred
//!    image (sigma 1 px: less noise in the gradients, and a symmetric blur
//!    does not move an X corner), in a Gaussian-weighted window of half
//!    size 0.5 x the corner spacing (measured: on the real frames the
//!    reprojection rms was 0.230 px with 0.4 x on the unblurred image, 0.201
//!    px like this).

use std::collections::HashMap;

/// A grey image, values 0..255 as `f32`, row-major.
#[derive(Clone, Debug)]
pub struct GreyImage {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl GreyImage {
    /// From 8-bit RGB (3 bytes a pixel, row-major), ITU-R 601 luma.
    /// `None` if the buffer is not `width * height * 3` bytes.
    pub fn from_rgb8(width: usize, height: usize, rgb: &[u8]) -> Option<Self> {
        if rgb.len() != width.checked_mul(height)?.checked_mul(3)? {
            return None;
        }
        let data = rgb
            .chunks_exact(3)
            .map(|p| 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32)
            .collect();
        Some(GreyImage {
            width,
            height,
            data,
        })
    }

    /// From 8-bit grey. `None` if the buffer is not `width * height` bytes.
    pub fn from_luma8(width: usize, height: usize, grey: &[u8]) -> Option<Self> {
        if grey.len() != width.checked_mul(height)? {
            return None;
        }
        Some(GreyImage {
            width,
            height,
            data: grey.iter().map(|&v| v as f32).collect(),
        })
    }

    #[inline]
    fn at(&self, x: isize, y: isize) -> f32 {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let y = y.clamp(0, self.height as isize - 1) as usize;
        self.data[y * self.width + x]
    }

    /// Bilinear sample; coordinates clamp to the image.
    pub fn sample(&self, x: f64, y: f64) -> f64 {
        let x0 = x.floor();
        let y0 = y.floor();
        let (fx, fy) = (x - x0, y - y0);
        let (xi, yi) = (x0 as isize, y0 as isize);
        let a = self.at(xi, yi) as f64;
        let b = self.at(xi + 1, yi) as f64;
        let c = self.at(xi, yi + 1) as f64;
        let d = self.at(xi + 1, yi + 1) as f64;
        a * (1.0 - fx) * (1.0 - fy) + b * fx * (1.0 - fy) + c * (1.0 - fx) * fy + d * fx * fy
    }

    fn blurred(&self, sigma: f64) -> GreyImage {
        let r = (sigma * 2.5).ceil() as isize;
        let k: Vec<f32> = (-r..=r)
            .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
            .collect();
        let sum: f32 = k.iter().sum();
        let k: Vec<f32> = k.iter().map(|v| v / sum).collect();
        let (w, h) = (self.width, self.height);
        let mut tmp = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut s = 0.0;
                for (i, kv) in k.iter().enumerate() {
                    s += kv * self.at(x as isize + i as isize - r, y as isize);
                }
                tmp[y * w + x] = s;
            }
        }
        let t = GreyImage {
            width: w,
            height: h,
            data: tmp,
        };
        let mut out = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut s = 0.0;
                for (i, kv) in k.iter().enumerate() {
                    s += kv * t.at(x as isize, y as isize + i as isize - r);
                }
                out[y * w + x] = s;
            }
        }
        GreyImage {
            width: w,
            height: h,
            data: out,
        }
    }
}

/// Inner corners of the chessboard: `cols` along the long side, `rows`
/// along the short one (a board of 9 x 6 squares has 8 x 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PatternSize {
    pub cols: usize,
    pub rows: usize,
}

impl PatternSize {
    /// The 9 x 6-square boards of the 2016 team: 8 x 5 inner corners.
    pub const BOARD_9X6: PatternSize = PatternSize { cols: 8, rows: 5 };

    pub fn count(&self) -> usize {
        self.cols * self.rows
    }
}

/// Why no board was found in an image.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DetectError {
    #[error("pattern {cols} x {rows} is not supported (need at least 3 x 2 inner corners)")]
    BadPattern { cols: usize, rows: usize },
    #[error("image buffer holds {len} values, not {width} x {height}")]
    BadBuffer {
        width: usize,
        height: usize,
        len: usize,
    },
    #[error("image {width} x {height} is too small to hold a chessboard")]
    TooSmall { width: usize, height: usize },
    #[error(
        "no chessboard of {cols} x {rows} inner corners found ({candidates} corner candidates; largest corner lattice {best_cols} x {best_rows})"
    )]
    NotFound {
        cols: usize,
        rows: usize,
        candidates: usize,
        best_cols: usize,
        best_rows: usize,
    },
}

/// Find the pattern's inner corners, refined to sub-pixel, in raw pixel
/// coordinates (x right, y down, pixel centres at integers).
///
/// Order: corner `(i, j)` (i along the long side, `0..cols`; j `0..rows`) is
/// element `j * cols + i`. Row `j = 0` is the long side whose two end
/// squares are dark; `i` runs so that, seen in the image (x right, y down),
/// the `i` direction turned by +90 degrees (clockwise on screen) is the `j`
/// direction (the board seen from its printed side). On a 9 x 6-square board
/// this order is unique.
pub fn find_chessboard(
    img: &GreyImage,
    pattern: PatternSize,
) -> Result<Vec<[f64; 2]>, DetectError> {
    if pattern.cols < 3 || pattern.rows < 2 || pattern.cols < pattern.rows {
        return Err(DetectError::BadPattern {
            cols: pattern.cols,
            rows: pattern.rows,
        });
    }
    if img.width.checked_mul(img.height) != Some(img.data.len()) {
        return Err(DetectError::BadBuffer {
            width: img.width,
            height: img.height,
            len: img.data.len(),
        });
    }
    if img.width < 32 || img.height < 32 {
        return Err(DetectError::TooSmall {
            width: img.width,
            height: img.height,
        });
    }
    let blurred = img.blurred(1.0);
    let mut best = (0usize, 0usize);
    let mut candidates_seen = 0;
    for radius in [5usize, 4, 7, 3, 10] {
        let cands = corner_candidates(&blurred, radius);
        candidates_seen = candidates_seen.max(cands.len());
        match find_lattice(&blurred, &cands, pattern) {
            Ok(grid) => {
                let refined = refine_corners(&blurred, &grid, pattern);
                return Ok(refined);
            }
            Err(partial) => {
                if partial.0 * partial.1 > best.0 * best.1 {
                    best = partial;
                }
            }
        }
    }
    Err(DetectError::NotFound {
        cols: pattern.cols,
        rows: pattern.rows,
        candidates: candidates_seen,
        best_cols: best.0,
        best_rows: best.1,
    })
}

/// ChESS response maxima: (x, y, response), strongest first.
fn corner_candidates(img: &GreyImage, radius: usize) -> Vec<([f64; 2], f32)> {
    let (w, h) = (img.width, img.height);
    let r = radius as f64;
    let ring: Vec<(isize, isize)> = (0..16)
        .map(|k| {
            let a = k as f64 * std::f64::consts::PI / 8.0;
            (
                (r * a.cos()).round() as isize,
                (r * a.sin()).round() as isize,
            )
        })
        .collect();
    let m = radius as isize + 1;
    let mut resp = vec![0.0f32; w * h];
    let mut max_resp = 0.0f32;
    for y in m..h as isize - m {
        for x in m..w as isize - m {
            let mut s = [0.0f32; 16];
            for (k, &(dx, dy)) in ring.iter().enumerate() {
                s[k] = img.data[(y + dy) as usize * w + (x + dx) as usize];
            }
            let mut sum_r = 0.0;
            for n in 0..4 {
                sum_r += ((s[n] + s[n + 8]) - (s[n + 4] + s[n + 12])).abs();
            }
            let mut diff_r = 0.0;
            for n in 0..8 {
                diff_r += (s[n] - s[n + 8]).abs();
            }
            let ring_mean: f32 = s.iter().sum::<f32>() / 16.0;
            let c = y as usize * w + x as usize;
            let local = (img.data[c]
                + img.data[c - 1]
                + img.data[c + 1]
                + img.data[c - w]
                + img.data[c + w])
                / 5.0;
            let mean_r = (ring_mean - local).abs();
            let v = sum_r - diff_r - 16.0 * mean_r;
            resp[c] = v;
            max_resp = max_resp.max(v);
        }
    }
    // An ideal X corner of contrast C scores 8 C; keep contrast >= ~12 grey
    // levels, and at least 5 % of the strongest corner.
    let threshold = (8.0 * 12.0f32).max(0.05 * max_resp);
    let nms = 2isize;
    let mut out = Vec::new();
    for y in m..h as isize - m {
        for x in m..w as isize - m {
            let v = resp[y as usize * w + x as usize];
            if v <= threshold {
                continue;
            }
            let mut is_max = true;
            'n: for dy in -nms..=nms {
                for dx in -nms..=nms {
                    if dx == 0 && dy == 0 {
                        continue;
                    }
                    let (xx, yy) = (x + dx, y + dy);
                    if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                        continue;
                    }
                    let o = resp[yy as usize * w + xx as usize];
                    // ties: keep the first in raster order
                    if o > v || (o == v && (dy < 0 || (dy == 0 && dx < 0))) {
                        is_max = false;
                        break 'n;
                    }
                }
            }
            if is_max {
                // quadratic peak interpolation for a better starting point
                let at = |xx: isize, yy: isize| resp[yy as usize * w + xx as usize] as f64;
                let (l, rr, u, d, c) = (
                    at(x - 1, y),
                    at(x + 1, y),
                    at(x, y - 1),
                    at(x, y + 1),
                    v as f64,
                );
                let ox = {
                    let den = l - 2.0 * c + rr;
                    if den < 0.0 {
                        (0.5 * (l - rr) / den).clamp(-0.5, 0.5)
                    } else {
                        0.0
                    }
                };
                let oy = {
                    let den = u - 2.0 * c + d;
                    if den < 0.0 {
                        (0.5 * (u - d) / den).clamp(-0.5, 0.5)
                    } else {
                        0.0
                    }
                };
                out.push(([x as f64 + ox, y as f64 + oy], v));
            }
        }
    }
    out.sort_by(|a, b| b.1.total_cmp(&a.1));
    out
}

type Cell = (i32, i32);

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}
fn len(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// Try seeds until a lattice of exactly the pattern's size grows and
/// validates; returns it ordered (cols x rows, row-major) or the size of the
/// largest lattice seen.
fn find_lattice(
    img: &GreyImage,
    cands: &[([f64; 2], f32)],
    pattern: PatternSize,
) -> Result<Vec<[f64; 2]>, (usize, usize)> {
    let pts: Vec<[f64; 2]> = cands.iter().map(|c| c.0).collect();
    let n = pts.len();
    let mut best = (0usize, 0usize);
    if n < pattern.count() {
        return Err(best);
    }
    // a few nearest neighbours of each candidate
    let knn = 8;
    let nbrs: Vec<Vec<usize>> = (0..n)
        .map(|i| {
            let mut d: Vec<(f64, usize)> = (0..n)
                .filter(|&j| j != i)
                .map(|j| (len(sub(pts[j], pts[i])), j))
                .collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0));
            d.into_iter().take(knn).map(|x| x.1).collect()
        })
        .collect();
    let mut tried_in_lattice = vec![false; n];
    let max_seeds = 300.min(n);
    for seed in 0..max_seeds {
        if tried_in_lattice[seed] {
            continue;
        }
        let Some(grid) = grow(&pts, &nbrs, seed) else {
            continue;
        };
        let (imin, imax, jmin, jmax) = extent(&grid);
        let (ni, nj) = ((imax - imin + 1) as usize, (jmax - jmin + 1) as usize);
        let (long, short) = (ni.max(nj), ni.min(nj));
        // seeding again inside a grown lattice grows (nearly) the same
        // lattice: its members need not seed again
        if grid.len() >= 6 {
            for &idx in grid.values() {
                tried_in_lattice[idx] = true;
            }
        }
        if grid.len() > best.0 * best.1
            || (long * short == grid.len() && long * short > best.0 * best.1)
        {
            best = (long, short);
        }
        if long < pattern.cols || short < pattern.rows {
            continue;
        }
        // The lattice may hold more than the board (the T junctions along
        // the board's edge, say): try every full pattern-sized window of it;
        // only the real board's window has alternating squares all round.
        for (wi, wj) in [(pattern.cols, pattern.rows), (pattern.rows, pattern.cols)] {
            if wi > ni || wj > nj {
                continue;
            }
            for oj in jmin..=jmax + 1 - wj as i32 {
                for oi in imin..=imax + 1 - wi as i32 {
                    let mut cells: Vec<[f64; 2]> = vec![[0.0; 2]; pattern.count()];
                    let mut full = true;
                    'w: for b in 0..wj {
                        for a in 0..wi {
                            let Some(&idx) = grid.get(&(oi + a as i32, oj + b as i32)) else {
                                full = false;
                                break 'w;
                            };
                            // to (i, j) with i along the long side
                            let (ci, cj) = if wi == pattern.cols { (a, b) } else { (b, a) };
                            cells[cj * pattern.cols + ci] = pts[idx];
                        }
                    }
                    if !full {
                        continue;
                    }
                    if let Some(ordered) = validate_and_order(img, cells, pattern) {
                        return Ok(ordered);
                    }
                }
            }
        }
    }
    Err(best)
}

fn extent(grid: &HashMap<Cell, usize>) -> (i32, i32, i32, i32) {
    let imin = grid.keys().map(|c| c.0).min().unwrap_or(0);
    let imax = grid.keys().map(|c| c.0).max().unwrap_or(0);
    let jmin = grid.keys().map(|c| c.1).min().unwrap_or(0);
    let jmax = grid.keys().map(|c| c.1).max().unwrap_or(0);
    (imin, imax, jmin, jmax)
}

/// Grow a lattice from `seed`.
fn grow(pts: &[[f64; 2]], nbrs: &[Vec<usize>], seed: usize) -> Option<HashMap<Cell, usize>> {
    let p0 = pts[seed];
    let first = *nbrs[seed].first()?;
    let a = sub(pts[first], p0);
    let la = len(a);
    if la < 3.0 {
        return None;
    }
    let second = nbrs[seed].iter().copied().find(|&j| {
        let b = sub(pts[j], p0);
        let lb = len(b);
        let cos = (a[0] * b[0] + a[1] * b[1]) / (la * lb);
        lb > 0.6 * la && lb < 1.7 * la && cos.abs() < 0.5
    })?;
    let b = sub(pts[second], p0);
    let mut grid: HashMap<Cell, usize> = HashMap::new();
    let mut used = vec![false; pts.len()];
    grid.insert((0, 0), seed);
    grid.insert((1, 0), first);
    grid.insert((0, 1), second);
    used[seed] = true;
    used[first] = true;
    used[second] = true;
    let limit = 40;
    loop {
        let mut added = false;
        let mut frontier: Vec<Cell> = Vec::new();
        for &(i, j) in grid.keys() {
            for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                let c = (i + di, j + dj);
                if !grid.contains_key(&c) && !frontier.contains(&c) {
                    frontier.push(c);
                }
            }
        }
        frontier.sort();
        for c in frontier {
            if c.0.abs() > limit || c.1.abs() > limit || grid.contains_key(&c) {
                continue;
            }
            let Some((pred, spacing)) = predict(pts, &grid, c, a, b) else {
                continue;
            };
            let tol = 0.3 * spacing;
            let mut best: Option<(f64, usize)> = None;
            for (k, p) in pts.iter().enumerate() {
                if used[k] {
                    continue;
                }
                let d = len(sub(*p, pred));
                if d < tol && best.is_none_or(|b| d < b.0) {
                    best = Some((d, k));
                }
            }
            if let Some((_, k)) = best {
                grid.insert(c, k);
                used[k] = true;
                added = true;
            }
        }
        if !added {
            break;
        }
    }
    Some(grid)
}

/// Predicted position of cell `c` from its found neighbours, and the local
/// corner spacing.
fn predict(
    pts: &[[f64; 2]],
    grid: &HashMap<Cell, usize>,
    c: Cell,
    a: [f64; 2],
    b: [f64; 2],
) -> Option<([f64; 2], f64)> {
    let get = |i: i32, j: i32| grid.get(&(i, j)).map(|&k| pts[k]);
    let (i, j) = c;
    let mut preds: Vec<[f64; 2]> = Vec::new();
    let mut spacing: Vec<f64> = Vec::new();
    for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
        if let (Some(p1), Some(p2)) = (get(i - di, j - dj), get(i - 2 * di, j - 2 * dj)) {
            let step = sub(p1, p2);
            preds.push(add(p1, step));
            spacing.push(len(step));
        }
    }
    for (di, dj) in [(1, 1), (1, -1), (-1, 1), (-1, -1)] {
        if let (Some(pa), Some(pb), Some(pc)) =
            (get(i - di, j), get(i, j - dj), get(i - di, j - dj))
        {
            preds.push(sub(add(pa, pb), pc));
            spacing.push(len(sub(pa, pc)).min(len(sub(pb, pc))));
        }
    }
    if preds.is_empty() {
        for (di, dj, v) in [
            (1, 0, a),
            (-1, 0, [-a[0], -a[1]]),
            (0, 1, b),
            (0, -1, [-b[0], -b[1]]),
        ] {
            if let Some(p) = get(i - di, j - dj) {
                preds.push(add(p, v));
                spacing.push(len(v));
                break;
            }
        }
    }
    if preds.is_empty() {
        return None;
    }
    let k = preds.len() as f64;
    let mean = [
        preds.iter().map(|p| p[0]).sum::<f64>() / k,
        preds.iter().map(|p| p[1]).sum::<f64>() / k,
    ];
    let s = spacing.iter().copied().fold(f64::INFINITY, f64::min);
    Some((mean, s))
}

/// Check the squares alternate (the inner ones and the outer ring), then
/// order the corners (see [`find_chessboard`]).
fn validate_and_order(
    img: &GreyImage,
    cells: Vec<[f64; 2]>,
    pattern: PatternSize,
) -> Option<Vec<[f64; 2]>> {
    let (nc, nr) = (pattern.cols as i32, pattern.rows as i32);
    // corners extended by one ring by linear extrapolation
    let at = |i: i32, j: i32| -> [f64; 2] {
        let ci = i.clamp(0, nc - 1);
        let cj = j.clamp(0, nr - 1);
        let base = cells[(cj * nc + ci) as usize];
        let mut p = base;
        if i != ci {
            let inner = cells[(cj * nc + (ci + if i < 0 { 1 } else { -1 })) as usize];
            p = add(p, sub(base, inner));
        }
        if j != cj {
            let inner = cells[((cj + if j < 0 { 1 } else { -1 }) * nc + ci) as usize];
            p = add(p, sub(base, inner));
        }
        p
    };
    // squares (ci, cj), ci in -1..nc, cj in -1..nr; corners (ci, cj) and (ci+1, cj+1)
    let mut values: Vec<(i32, i32, f64)> = Vec::new();
    for cj in -1..nr {
        for ci in -1..nc {
            let q = [
                at(ci, cj),
                at(ci + 1, cj),
                at(ci, cj + 1),
                at(ci + 1, cj + 1),
            ];
            let cx = q.iter().map(|p| p[0]).sum::<f64>() / 4.0;
            let cy = q.iter().map(|p| p[1]).sum::<f64>() / 4.0;
            if cx < 0.0 || cy < 0.0 || cx > (img.width - 1) as f64 || cy > (img.height - 1) as f64 {
                // the outer ring may leave the image: skip that square
                if ci >= 0 && cj >= 0 && ci < nc - 1 && cj < nr - 1 {
                    return None;
                }
                continue;
            }
            // mean over a small patch a quarter of the square across
            let half = 0.15 * (len(sub(q[0], q[3])) + len(sub(q[1], q[2]))) / 2.0;
            let mut s = 0.0;
            let mut k = 0.0;
            for dy in -1..=1 {
                for dx in -1..=1 {
                    s += img.sample(cx + dx as f64 * half, cy + dy as f64 * half);
                    k += 1.0;
                }
            }
            values.push((ci, cj, s / k));
        }
    }
    let parity = |ci: i32, cj: i32| (ci + cj).rem_euclid(2);
    let mean_of = |p: i32| {
        let v: Vec<f64> = values
            .iter()
            .filter(|v| parity(v.0, v.1) == p)
            .map(|v| v.2)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let (m0, m1) = (mean_of(0), mean_of(1));
    if (m0 - m1).abs() < 20.0 {
        return None;
    }
    let mid = (m0 + m1) / 2.0;
    let zero_dark = m0 < m1;
    let wrong = values
        .iter()
        .filter(|v| {
            let dark = v.2 < mid;
            let should_be_dark = (parity(v.0, v.1) == 0) == zero_dark;
            dark != should_be_dark
        })
        .count();
    if wrong > 2 {
        return None;
    }
    // handedness: i direction x j direction > 0 in image coordinates
    let di = sub(cells[1], cells[0]);
    let dj = sub(cells[nc as usize], cells[0]);
    let cross = di[0] * dj[1] - di[1] * dj[0];
    let mut ordered = cells;
    let idx = |i: usize, j: usize| j * pattern.cols + i;
    let mut flipped_j = false;
    if cross < 0.0 {
        let mut f = ordered.clone();
        for j in 0..pattern.rows {
            for i in 0..pattern.cols {
                f[idx(i, j)] = ordered[idx(i, pattern.rows - 1 - j)];
            }
        }
        ordered = f;
        flipped_j = true;
    }
    // The corner square beyond corner (0, 0), square (-1, -1), must be dark
    // (with an even number of corners along the long side, as on a 9 x 6
    // board, the other end square of that side has the same colour). After
    // the j flip that square is the old square (-1, rows - 1).
    let near_corner_parity = if flipped_j {
        parity(-1, nr - 1)
    } else {
        parity(-1, -1)
    };
    let near_is_dark = (near_corner_parity == 0) == zero_dark;
    if !near_is_dark {
        ordered.reverse(); // 180 degree turn: (i, j) -> (cols-1-i, rows-1-j)
    }
    Some(ordered)
}

/// Sub-pixel refinement (OpenCV `cornerSubPix`): the corner q is where
/// every gradient g at p in a window is orthogonal to (p - q):
/// q = (sum w g g^T)^-1 sum w g g^T p, iterated.
fn refine_corners(img: &GreyImage, corners: &[[f64; 2]], pattern: PatternSize) -> Vec<[f64; 2]> {
    let nc = pattern.cols;
    corners
        .iter()
        .enumerate()
        .map(|(k, &p0)| {
            let (i, j) = (k % nc, k / nc);
            let mut spacing = f64::INFINITY;
            if i + 1 < nc {
                spacing = spacing.min(len(sub(corners[k + 1], p0)));
            }
            if i > 0 {
                spacing = spacing.min(len(sub(corners[k - 1], p0)));
            }
            if j + 1 < pattern.rows {
                spacing = spacing.min(len(sub(corners[k + nc], p0)));
            }
            if j > 0 {
                spacing = spacing.min(len(sub(corners[k - nc], p0)));
            }
            let half = (0.5 * spacing).floor().clamp(2.0, 10.0) as i32;
            refine_one(img, p0, half)
        })
        .collect()
}

fn refine_one(img: &GreyImage, p0: [f64; 2], half: i32) -> [f64; 2] {
    let mut q = p0;
    let sigma2 = (half as f64 * half as f64) / 2.0;
    for _ in 0..30 {
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for dy in -half..=half {
            for dx in -half..=half {
                let px = q[0] + dx as f64;
                let py = q[1] + dy as f64;
                let gx = (img.sample(px + 1.0, py) - img.sample(px - 1.0, py)) / 2.0;
                let gy = (img.sample(px, py + 1.0) - img.sample(px, py - 1.0)) / 2.0;
                let w = (-((dx * dx + dy * dy) as f64) / sigma2).exp();
                let (gxx, gxy, gyy) = (w * gx * gx, w * gx * gy, w * gy * gy);
                a11 += gxx;
                a12 += gxy;
                a22 += gyy;
                b1 += gxx * px + gxy * py;
                b2 += gxy * px + gyy * py;
            }
        }
        let det = a11 * a22 - a12 * a12;
        if det.is_nan() || det.abs() <= 1e-9 {
            break;
        }
        let nx = (a22 * b1 - a12 * b2) / det;
        let ny = (a11 * b2 - a12 * b1) / det;
        let step = len(sub([nx, ny], q));
        q = [nx, ny];
        if len(sub(q, p0)) > half as f64 {
            // ran off: keep the detector's position
            return p0;
        }
        if step < 0.005 {
            break;
        }
    }
    q
}
