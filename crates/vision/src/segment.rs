//! Smoothing, classification, run-length encoding and connected components
//! (CMVision's design): one pass over the frame produces runs of equal class
//! mask; union-find over runs of each colour gives blobs with area, centroid
//! and bounding box.

use crate::calibration::ColourName;
use crate::colour::{ColourLut, SHIFT, bins_index, coarse_index, colour_bit};

/// Smoothing applied before classification. A [1, 2, 1] binomial kernel:
/// vertical alone evens out the interlaced chroma of analogue cameras
/// (alternate rows of a dot in different colours); 3 x 3 also damps pixel
/// noise. Centroids of symmetric blobs do not move.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Smoothing {
    None,
    Vertical,
    #[default]
    Binomial3x3,
}

/// A horizontal run of pixels with the same class mask, `x0..x1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    pub y: u16,
    pub x0: u16,
    pub x1: u16,
    pub mask: u8,
}

/// One connected region of one colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blob {
    pub colour: ColourName,
    /// Pixels.
    pub area: u32,
    /// Centroid, pixel centres at integers.
    pub cx: f64,
    pub cy: f64,
    /// Bounding box, inclusive.
    pub x_min: u16,
    pub y_min: u16,
    pub x_max: u16,
    pub y_max: u16,
    /// The blob reaches the edge of the region that was classified at full
    /// resolution (coarse-to-fine segmentation), so it may be part of a
    /// larger one: never a dot or a ball.
    pub clipped: bool,
}

impl Blob {
    pub fn width(&self) -> u32 {
        (self.x_max - self.x_min) as u32 + 1
    }
    pub fn height(&self) -> u32 {
        (self.y_max - self.y_min) as u32 + 1
    }
    /// Area / bounding-box area: 0.785 for a disc, 1 for a square, small
    /// for lines and rings.
    pub fn fill(&self) -> f64 {
        self.area as f64 / (self.width() * self.height()) as f64
    }
}

/// Scratch state reused from frame to frame (no allocation once warm).
#[derive(Debug, Default, Clone)]
pub struct Segmenter {
    vert: Vec<u16>,
    row_rgb: Vec<u8>,
    /// The coarse pass: each byte of a row pair's mean with the one a
    /// pixel to its right.
    row_pair: Vec<u8>,
    row_cls: Vec<u8>,
    /// Table indices of a row pair's pixels (see [`bins_index`]).
    idx: Vec<u32>,
    /// Coarse table indices of a row of cells.
    coarse_idx: Vec<u16>,
    runs: Vec<Run>,
    /// Runs split by class bit (see [`split_runs`]).
    crun: Lists,
    parent: Vec<u32>,
    edges: Vec<(u32, u32)>,
    acc: Vec<Acc>,
    /// Runs of the coarse pass.
    coarse_runs: Vec<Run>,
    /// Region classified at full resolution, one byte per 2 x 2 cell.
    roi: Vec<u8>,
    /// Per row, the x intervals classified at full resolution.
    spans: Vec<(u16, u16, u16)>,
    /// Per cell row, the x range of cells newly added to the region.
    new_cells: Vec<(usize, usize)>,
    /// Cell intervals `[x0, x1)` of one row newly added to the region.
    intervals: Vec<(u16, u16)>,
    /// Blobs of the last [`Segmenter::segment`] / [`Segmenter::fine`]
    /// call, by colour.
    pub blobs: [Vec<Blob>; 5],
    /// Blobs of the last [`Segmenter::coarse`] call, by colour, in
    /// full-resolution pixel coordinates (area in full-resolution pixels),
    /// in the order of their first cell (not sorted by size).
    pub coarse_blobs: [Vec<Blob>; 5],
    /// Run the hot loops as 256-bit vector code (AVX2): set by
    /// [`Segmenter::new`] when the CPU has it; the results are the same.
    wide: bool,
}

#[derive(Debug, Clone, Copy)]
struct Acc {
    area: u32,
    sx: u64,
    sy: u64,
    x_min: u16,
    y_min: u16,
    x_max: u16,
    y_max: u16,
}

/// Does this CPU run the 256-bit vector (AVX2) versions of the hot loops?
fn wide_vectors_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

impl Segmenter {
    /// A segmenter using the CPU's widest vector code it has a version for.
    pub fn new() -> Self {
        Segmenter {
            wide: wide_vectors_available(),
            ..Self::default()
        }
    }

    /// Use the 256-bit vector (AVX2) versions of the hot loops, if the CPU
    /// has them (`true`), or the baseline ones (`false`): the same results,
    /// at different speeds. Returns whether they are used.
    pub fn set_wide_vectors(&mut self, on: bool) -> bool {
        self.wide = on && wide_vectors_available();
        self.wide
    }

    /// Pixels classified at full resolution by the last [`Segmenter::fine`].
    pub fn fine_pixels(&self) -> usize {
        self.spans.iter().map(|&(_, a, b)| (b - a) as usize).sum()
    }

    /// Runs of the last call (row order, then x order).
    pub fn runs(&self) -> &[Run] {
        &self.runs
    }

    /// Classify `rgb` (width x height, 3 bytes a pixel, row-major) inside
    /// `rows[y] = (x_start, x_end)` and find the blobs of each colour with
    /// at least `min_area` pixels. `rows.len()` must equal `height` and
    /// every `x_end <= width` (ranges are clamped to the frame, extra rows
    /// ignored; a buffer of the wrong size gives no runs and no blobs).
    #[allow(clippy::too_many_arguments)]
    pub fn segment(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        lut: &ColourLut,
        smoothing: Smoothing,
        min_area: u32,
    ) {
        if !self.start_pass(rgb, width, height) {
            return;
        }
        for (y, &(xs, xe)) in rows.iter().enumerate().take(height) {
            let (xs, xe) = (xs as usize, (xe as usize).min(width));
            if xs < xe {
                self.classify_span(rgb, width, height, y, xs, xe, lut, smoothing);
            }
        }
        self.all_components(min_area);
    }

    /// Start a full-resolution pass: clear the runs and size the row
    /// buffers; `false` (and no blobs) for a buffer of the wrong size.
    fn start_pass(&mut self, rgb: &[u8], width: usize, height: usize) -> bool {
        self.runs.clear();
        if width == 0 || height == 0 || rgb.len() != width * height * 3 {
            for b in self.blobs.iter_mut() {
                b.clear();
            }
            return false;
        }
        // two rows' worth: the binomial pass does a row pair at a time
        self.vert.resize(2 * width * 3, 0);
        self.row_rgb.resize(2 * width * 3, 0);
        self.row_cls.resize(2 * (width + RUN_SLACK), 0);
        true
    }

    /// Coarse pass of coarse-to-fine segmentation: for every cell of
    /// `CELL_W x CELL_H` (2 x 4) pixels inside `rows`, the average of the
    /// 2 x 2 pixels at its top (two rows, so the two fields of an
    /// interlaced frame are mixed; two columns, which halves the noise of
    /// a single pixel) is classified with `lut`'s
    /// coarse table (each bin has the classes of most of its finer bins),
    /// and the blobs of that image of cells go to
    /// [`Segmenter::coarse_blobs`], in full-resolution coordinates (a cell's
    /// sample is at `(2X + 0.5, 4Y + 0.5)`, its area 8 pixels). An eighth of the
    /// table lookups of a full pass, half the frame's rows read; the point
    /// is to find where the full-resolution pass is needed. Blobs smaller
    /// than `min_area` (full-resolution pixels) are left out.
    pub fn coarse(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        lut: &ColourLut,
        min_area: u32,
    ) {
        #[cfg(target_arch = "x86_64")]
        if self.wide {
            // SAFETY: `wide` is set only where the CPU has AVX2, checked
            // at run time (`wide_vectors_available`)
            #[allow(unsafe_code)]
            unsafe {
                self.coarse_avx2(rgb, width, height, rows, lut, min_area)
            };
            return;
        }
        self.coarse_body(rgb, width, height, rows, lut, min_area);
    }

    /// [`Segmenter::coarse`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn coarse_avx2(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        lut: &ColourLut,
        min_area: u32,
    ) {
        self.coarse_body(rgb, width, height, rows, lut, min_area);
    }

    #[inline(always)]
    fn coarse_body(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        lut: &ColourLut,
        min_area: u32,
    ) {
        self.coarse_runs.clear();
        for b in self.coarse_blobs.iter_mut() {
            b.clear();
        }
        if width < 2 || height < 2 || rgb.len() != width * height * 3 {
            return;
        }
        let (cw, ch) = (width / CELL_W, height / CELL_H);
        let stride = width * 3;
        self.row_cls.resize(cw + RUN_SLACK, 0);
        self.row_rgb.resize(stride, 0);
        self.row_pair.resize(stride, 0);
        self.coarse_idx.resize(cw, 0);
        for cy in 0..ch.min(rows.len() / CELL_H) {
            // the crop of the cell's rows
            let (xs, xe) = rows[CELL_H * cy..CELL_H * (cy + 1)]
                .iter()
                .filter(|r| r.0 < r.1)
                .fold((u16::MAX, 0), |(a, b), r| (a.min(r.0), b.max(r.1)));
            if xs >= xe {
                continue;
            }
            let (cxs, cxe) = (xs as usize / CELL_W, (xe as usize).div_ceil(CELL_W).min(cw));
            if cxs >= cxe {
                continue;
            }
            let (a, b) = (cxs * 3 * CELL_W, cxe * 3 * CELL_W);
            let up = &rgb[CELL_H * cy * stride..][a..b];
            let down = &rgb[(CELL_H * cy + 1) * stride..][a..b];
            // per byte, the mean of the two rows, then of that and the
            // pixel to its right (both vectorised): a cell's left pixel
            // then holds the mean of its top-left 2 x 2 pixels
            let avg = &mut self.row_rgb[a..b];
            for ((o, &u), &d) in avg.iter_mut().zip(up).zip(down) {
                *o = ((u as u16 + d as u16 + 1) >> 1) as u8;
            }
            let (avg, pair) = (&self.row_rgb[a..b], &mut self.row_pair[a..b - 3]);
            for ((o, &l), &r) in pair.iter_mut().zip(avg).zip(&avg[3..]) {
                *o = ((l as u16 + r as u16 + 1) >> 1) as u8;
            }
            let (cls, q) = (&mut self.row_cls[cxs..cxe], &self.row_pair[a..b]);
            let n = cxe - cxs;
            // table indices (vector code), then one lookup a cell
            let idx = &mut self.coarse_idx[..n];
            coarse_index::<{ 3 * CELL_W }>(q, idx);
            lookup(idx, cls, |i| lut.classify_coarse_index(i));
            run_length(
                &self.row_cls[cxs..],
                n,
                cxs,
                cy as u16,
                &mut self.coarse_runs,
            );
        }
        split_runs(&self.coarse_runs, &mut self.crun, u8::MAX);
        let cell = (CELL_W * CELL_H) as u32;
        for (i, c) in ColourName::ALL.into_iter().enumerate() {
            let mut out = std::mem::take(&mut self.coarse_blobs[i]);
            components(
                self.crun.get(bit_index(c)),
                c,
                min_area.div_ceil(cell),
                &mut self.parent,
                &mut self.edges,
                &mut self.acc,
                &mut out,
            );
            let (fw, fh) = (CELL_W as f64, CELL_H as f64);
            let (w16, h16) = (CELL_W as u16, CELL_H as u16);
            for b in out.iter_mut() {
                b.area *= cell;
                // the sample of a cell is at (CELL_W X + 0.5, CELL_H Y + 0.5)
                b.cx = fw * b.cx + 0.5;
                b.cy = fh * b.cy + 0.5;
                b.x_min *= w16;
                b.y_min *= h16;
                b.x_max = (w16 * b.x_max + w16 - 1).min(width as u16 - 1);
                b.y_max = (h16 * b.y_max + h16 - 1).min(height as u16 - 1);
            }
            self.coarse_blobs[i] = out;
        }
    }

    /// Fine pass of coarse-to-fine segmentation: classify at full
    /// resolution (with `smoothing`, neighbours read from the whole frame,
    /// so pixels inside the region are classified exactly as a full pass
    /// would) only inside the union of `rects` (inclusive `(x0, y0, x1, y1)`,
    /// rounded out to 2 x 2 cells) and `rows`. [`Segmenter::extend`] adds
    /// to the region; [`Segmenter::region_blobs`] finds the blobs in it.
    #[allow(clippy::too_many_arguments)]
    pub fn fine(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        rects: &[(usize, usize, usize, usize)],
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        self.spans.clear();
        self.roi.clear();
        if !self.start_pass(rgb, width, height) {
            return;
        }
        self.roi.resize(width.div_ceil(2) * height.div_ceil(2), 0);
        self.classify_rects(rgb, width, height, rows, rects, lut, smoothing);
    }

    /// Add `rects` to the region of the last [`Segmenter::fine`] call (same
    /// frame and arguments): the pixels not yet classified are.
    #[allow(clippy::too_many_arguments)]
    pub fn extend(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        rects: &[(usize, usize, usize, usize)],
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        let (cw, ch) = (width.div_ceil(2), height.div_ceil(2));
        if rects.is_empty() || rgb.len() != width * height * 3 || self.roi.len() != cw * ch {
            return;
        }
        let old = std::mem::take(&mut self.runs);
        let spans_before = self.spans.len();
        self.classify_rects(rgb, width, height, rows, rects, lut, smoothing);
        if self.spans.len() == spans_before {
            // nothing new
            self.runs = old;
            return;
        }
        // both lists are in row order, then x order: merge them
        let new = std::mem::take(&mut self.runs);
        let mut merged = Vec::with_capacity(old.len() + new.len());
        let (mut i, mut j) = (0, 0);
        while i < old.len() && j < new.len() {
            if (old[i].y, old[i].x0) <= (new[j].y, new[j].x0) {
                merged.push(old[i]);
                i += 1;
            } else {
                merged.push(new[j]);
                j += 1;
            }
        }
        merged.extend_from_slice(&old[i..]);
        merged.extend_from_slice(&new[j..]);
        self.runs = merged;
    }

    /// The blobs of the region (of [`Segmenter::fine`] and
    /// [`Segmenter::extend`]) to [`Segmenter::blobs`]. A blob whose
    /// bounding box, one pixel larger, leaves the region (within `rows`)
    /// may be part of a larger one cut by the region: it is marked
    /// [`Blob::clipped`] (checked for blobs at most `check_side` pixels a
    /// side; larger ones are never a dot or a ball anyway).
    pub fn region_blobs(
        &mut self,
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        min_area: u32,
        check_side: u32,
    ) {
        split_runs(&self.runs, &mut self.crun, u8::MAX);
        for (i, c) in ColourName::ALL.into_iter().enumerate() {
            let mut out = std::mem::take(&mut self.blobs[i]);
            self.split_colour_blobs(c, width, height, rows, min_area, check_side, &mut out);
            self.blobs[i] = out;
        }
    }

    /// As [`Segmenter::region_blobs`], the blobs of one colour, to `out`.
    #[allow(clippy::too_many_arguments)]
    pub fn region_colour_blobs(
        &mut self,
        c: ColourName,
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        min_area: u32,
        check_side: u32,
        out: &mut Vec<Blob>,
    ) {
        split_runs(&self.runs, &mut self.crun, colour_bit(c));
        self.split_colour_blobs(c, width, height, rows, min_area, check_side, out);
    }

    /// Blobs of colour `c` from the runs already split, clipped marks set.
    #[allow(clippy::too_many_arguments)]
    fn split_colour_blobs(
        &mut self,
        c: ColourName,
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        min_area: u32,
        check_side: u32,
        out: &mut Vec<Blob>,
    ) {
        components(
            self.crun.get(bit_index(c)),
            c,
            min_area,
            &mut self.parent,
            &mut self.edges,
            &mut self.acc,
            out,
        );
        largest_first(out);
        let cw = width.div_ceil(2);
        if self.roi.len() != cw * height.div_ceil(2) {
            return;
        }
        // a blob whose box (one pixel larger) reaches a crop pixel outside
        // the region may be cut
        let crop = |y: usize| rows.get(y).map_or((0, 0), |r| (r.0 as usize, r.1 as usize));
        let roi = &self.roi;
        // pixels x0..=x1 of row y: the cells of those in the crop
        let row_out = |y: usize, x0: usize, x1: usize| {
            let (xs, xe) = crop(y);
            let (lo, hi) = (x0.max(xs), x1.min(xe.saturating_sub(1)));
            lo <= hi && xs < xe && roi[(y / 2) * cw + lo / 2..=(y / 2) * cw + hi / 2].contains(&0)
        };
        let px_out = |x: usize, y: usize| {
            let (xs, xe) = crop(y);
            x >= xs && x < xe && roi[(y / 2) * cw + x / 2] == 0
        };
        for b in out.iter_mut() {
            // only blobs small enough to be a dot or a ball matter
            if b.width() > check_side || b.height() > check_side {
                continue;
            }
            let x0 = (b.x_min as usize).saturating_sub(1);
            let x1 = (b.x_max as usize + 1).min(width - 1);
            let y0 = (b.y_min as usize).saturating_sub(1);
            let y1 = (b.y_max as usize + 1).min(height - 1);
            b.clipped = row_out(y0, x0, x1)
                || row_out(y1, x0, x1)
                || (y0..=y1).any(|y| px_out(x0, y) || px_out(x1, y));
        }
    }

    /// Classify the cells of `rects` not yet in the region (marking them
    /// in it), row by row: runs to [`Segmenter::runs`] (in row order, then
    /// x order), the spans classified to [`Segmenter::spans`].
    #[allow(clippy::too_many_arguments)]
    fn classify_rects(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        rects: &[(usize, usize, usize, usize)],
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        #[cfg(target_arch = "x86_64")]
        if self.wide {
            // SAFETY: `wide` is set only where the CPU has AVX2, checked
            // at run time (`wide_vectors_available`)
            #[allow(unsafe_code)]
            unsafe {
                self.classify_rects_avx2(rgb, width, height, rows, rects, lut, smoothing)
            };
            return;
        }
        self.classify_rects_body(rgb, width, height, rows, rects, lut, smoothing);
    }

    /// [`Segmenter::classify_rects`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    fn classify_rects_avx2(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        rects: &[(usize, usize, usize, usize)],
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        self.classify_rects_body(rgb, width, height, rows, rects, lut, smoothing);
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn classify_rects_body(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        rows: &[(u16, u16)],
        rects: &[(usize, usize, usize, usize)],
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        const NEW: u8 = 2;
        const ONES: u64 = 0x0101_0101_0101_0101;
        let (cw, ch) = (width.div_ceil(2), height.div_ceil(2));
        let first_new = self.spans.len();
        // mark the new cells, and per cell row the x range they are in
        self.new_cells.clear();
        self.new_cells.resize(ch, (usize::MAX, 0));
        let (mut cy_lo, mut cy_hi) = (usize::MAX, 0);
        for &(x0, y0, x1, y1) in rects {
            if x0 > x1 || y0 > y1 || x0 >= width || y0 >= height {
                continue;
            }
            let (cx0, cx1) = (x0 / 2, x1.min(width - 1) / 2);
            let (ry0, ry1) = (y0 / 2, (y1.min(height - 1) / 2).min(ch - 1));
            for cy in ry0..=ry1 {
                let row = &mut self.roi[cy * cw..(cy + 1) * cw];
                // branch-free, eight cells a word: cells not yet in (0)
                // become NEW (cells hold 0, 1 or NEW = 2)
                let mut fresh = 0u64;
                let cells = &mut row[cx0..=cx1];
                let n = cells.len();
                let mut mark = |w8: &mut [u8]| {
                    let w = u64::from_ne_bytes((&*w8).try_into().expect("8 cells"));
                    let zero = !(w | (w >> 1)) & ONES;
                    fresh |= zero;
                    w8.copy_from_slice(&(w | (zero << 1)).to_ne_bytes());
                };
                if n >= 8 {
                    // whole words, the last one overlapping the one before
                    // (marking a cell twice leaves it as once)
                    let mut i = 0;
                    while i + 8 < n {
                        mark(&mut cells[i..i + 8]);
                        i += 8;
                    }
                    mark(&mut cells[n - 8..]);
                } else {
                    for c in cells.iter_mut() {
                        let z = (*c == 0) as u8;
                        fresh |= z as u64;
                        *c |= z * NEW;
                    }
                }
                if fresh != 0 {
                    let r = &mut self.new_cells[cy];
                    *r = (r.0.min(cx0), r.1.max(cx1));
                    cy_lo = cy_lo.min(cy);
                    cy_hi = cy_hi.max(cy);
                }
            }
        }
        // the new cells' pixels, row by row, clipped to the crop
        let mut intervals = std::mem::take(&mut self.intervals);
        for cy in cy_lo..=cy_hi.min(ch.saturating_sub(1)) {
            let (lo, hi) = self.new_cells[cy];
            if lo > hi {
                continue;
            }
            intervals.clear();
            let row = &mut self.roi[cy * cw..(cy + 1) * cw];
            let mut cx = lo;
            while cx <= hi {
                // no new cell among the next eight: skip them
                if cx + 8 <= hi + 1
                    && u64::from_ne_bytes(row[cx..cx + 8].try_into().expect("8 cells"))
                        & (u64::from_ne_bytes([NEW; 8]))
                        == 0
                {
                    cx += 8;
                    continue;
                }
                if row[cx] != NEW {
                    cx += 1;
                    continue;
                }
                let start = cx;
                while cx + 8 <= hi + 1
                    && u64::from_ne_bytes(row[cx..cx + 8].try_into().expect("8 cells"))
                        == u64::from_ne_bytes([NEW; 8])
                {
                    row[cx..cx + 8].fill(1);
                    cx += 8;
                }
                while cx <= hi && row[cx] == NEW {
                    row[cx] = 1;
                    cx += 1;
                }
                intervals.push((start as u16, cx as u16));
            }
            for y in 2 * cy..(2 * cy + 2).min(height) {
                let Some(&(xs, xe)) = rows.get(y) else {
                    continue;
                };
                for &(a, b) in &intervals {
                    let (pa, pb) = ((2 * a).max(xs), (2 * b).min(xe).min(width as u16));
                    if pa < pb {
                        self.spans.push((y as u16, pa, pb));
                    }
                }
            }
        }
        self.intervals = intervals;
        let spans = std::mem::take(&mut self.spans);
        let new = &spans[first_new..];
        let mut k = 0;
        while k < new.len() {
            // row y's spans new[k..k2], the next row's new[k2..k3]
            let y = new[k].0;
            let k2 = k + new[k..].iter().take_while(|s| s.0 == y).count();
            let k3 = k2 + new[k2..].iter().take_while(|s| s.0 == y + 1).count();
            let paired = smoothing == Smoothing::Binomial3x3
                && k3 - k2 == k2 - k
                && new[k..k2]
                    .iter()
                    .zip(&new[k2..k3])
                    .all(|(a, b)| (a.1, a.2) == (b.1, b.2));
            if paired {
                // a cell row's two rows, the same spans: smoothed and
                // classified together (half the loops), then encoded in
                // row order
                let y = y as usize;
                for &(_, a, b) in &new[k..k2] {
                    self.binomial_rows::<2>(rgb, width, height, y, a as usize, b as usize, lut);
                }
                let row2 = width + RUN_SLACK;
                for (r, y) in [(0, y), (row2, y + 1)] {
                    for &(_, a, b) in &new[k..k2] {
                        let (a, b) = (a as usize, b as usize);
                        let cls = &self.row_cls[r + a..];
                        run_length(cls, b - a, a, y as u16, &mut self.runs);
                    }
                }
                k = k3;
            } else {
                for &(y, a, b) in &new[k..k2] {
                    self.classify_span(
                        rgb, width, height, y as usize, a as usize, b as usize, lut, smoothing,
                    );
                }
                k = k2;
            }
        }
        self.spans = spans;
    }

    /// Binomial smoothing and classification of pixels `xs..xe` of rows
    /// `y..y + N` (`N` is 1 or 2; both rows in the frame): classes to
    /// `row_cls` (the second row's from `width + RUN_SLACK` on).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn binomial_rows<const N: usize>(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        y: usize,
        xs: usize,
        xe: usize,
        lut: &ColourLut,
    ) {
        let stride = width * 3;
        let (a, b) = (xs * 3, xe * 3);
        // source rows y - 1 ..= y + 2, the frame's edge rows repeated
        let src = |k: usize| {
            let r = (y + k).saturating_sub(1).min(height - 1);
            &rgb[r * stride..(r + 1) * stride]
        };
        let rows = [src(0), src(1), src(2), src(3)];
        // the interior bins (both neighbours in the frame), over whole
        // vectors where the row allows (extra bins and sums are of real
        // pixels, and unused): no scalar tails
        let (ia, ib) = (a.max(3), b.min(stride.saturating_sub(3)));
        let (oa, ob) = widen(ia, ib, 3, stride.saturating_sub(3), 16);
        // vertical sums one pixel beyond them; the frame's edge pixels
        // repeat
        let (va, vb) = widen(
            a.min(oa).saturating_sub(3),
            (b.max(ob) + 3).min(stride),
            0,
            stride,
            16,
        );
        let [s0, s1, s2, s3] = rows.map(|r| &r[va..vb]);
        let (v0, v1) = self.vert.split_at_mut(stride);
        let (v0, v1) = (&mut v0[va..vb], &mut v1[va..vb]);
        if N == 2 {
            for (((o0, o1), (&x0, &x1)), (&x2, &x3)) in v0
                .iter_mut()
                .zip(v1.iter_mut())
                .zip(s0.iter().zip(s1))
                .zip(s2.iter().zip(s3))
            {
                *o0 = x0 as u16 + 2 * x1 as u16 + x2 as u16;
                *o1 = x1 as u16 + 2 * x2 as u16 + x3 as u16;
            }
        } else {
            for (((o, &x0), &x1), &x2) in v0.iter_mut().zip(s0).zip(s1).zip(s2) {
                *o = x0 as u16 + 2 * x1 as u16 + x2 as u16;
            }
        }
        let (v0, v1) = self.vert.split_at(stride);
        let (o0, o1) = self.row_rgb.split_at_mut(stride);
        // the smoothed value's table bin: >> 4 rounds the sum of weights
        // 16, >> 2 more its bin
        let smooth = |l: u16, m: u16, r: u16| ((l + 2 * m + r + 8) >> (4 + SHIFT)) as u8;
        if oa < ob {
            let (l0, m0, r0) = (&v0[oa - 3..ob - 3], &v0[oa..ob], &v0[oa + 3..ob + 3]);
            let (l1, m1, r1) = (&v1[oa - 3..ob - 3], &v1[oa..ob], &v1[oa + 3..ob + 3]);
            let (p0, p1) = (&mut o0[oa..ob], &mut o1[oa..ob]);
            for (((o, &l), &m), &r) in p0.iter_mut().zip(l0).zip(m0).zip(r0) {
                *o = smooth(l, m, r);
            }
            if N == 2 {
                for (((o, &l), &m), &r) in p1.iter_mut().zip(l1).zip(m1).zip(r1) {
                    *o = smooth(l, m, r);
                }
            }
        }
        // frame edges: the missing neighbour is the pixel itself
        for (v, o) in [(v0, &mut *o0), (v1, &mut *o1)].into_iter().take(N) {
            for i in (a..ia.min(b)).chain(ib.max(a)..b) {
                let m = v[i];
                let l = if i >= 3 { v[i - 3] } else { m };
                let r = if i + 3 < stride { v[i + 3] } else { m };
                o[i] = smooth(l, m, r);
            }
        }
        // the rows hold table bins: classify them
        let (c0, c1) = self.row_cls.split_at_mut(width + RUN_SLACK);
        let (c0, c1) = (&mut c0[xs..xe], &mut c1[xs..xe]);
        let (q0, q1) = (&o0[a..b], &o1[a..b]);
        // table indices (vector code), then one lookup a pixel
        let n = xe - xs;
        self.idx.resize(2 * width, 0);
        let (i0, i1) = self.idx.split_at_mut(width);
        for (i, q, c) in [(i0, q0, c0), (i1, q1, c1)].into_iter().take(N) {
            let i = &mut i[..n];
            bins_index(q, i);
            lookup(i, c, |i| lut.classify_index(i));
        }
    }

    /// Smooth, classify and run-length encode row `y`, pixels `xs..xe`
    /// (buffers sized by [`Segmenter::start_pass`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn classify_span(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        y: usize,
        xs: usize,
        xe: usize,
        lut: &ColourLut,
        smoothing: Smoothing,
    ) {
        let stride = width * 3;
        let (a, b) = (xs * 3, xe * 3);
        let cur = &rgb[y * stride..(y + 1) * stride];
        let row: &[u8] = match smoothing {
            Smoothing::None => cur,
            Smoothing::Vertical => {
                let up = &rgb[y.saturating_sub(1) * stride..][..stride];
                let down = &rgb[(y + 1).min(height - 1) * stride..][..stride];
                let (u, c, d) = (&up[a..b], &cur[a..b], &down[a..b]);
                let out = &mut self.row_rgb[a..b];
                for (((o, &u), &c), &d) in out.iter_mut().zip(u).zip(c).zip(d) {
                    *o = ((u as u16 + 2 * c as u16 + d as u16 + 2) >> 2) as u8;
                }
                &self.row_rgb
            }
            Smoothing::Binomial3x3 => {
                // smoothed to table bins and classified in one go
                self.binomial_rows::<1>(rgb, width, height, y, xs, xe, lut);
                run_length(&self.row_cls[xs..], xe - xs, xs, y as u16, &mut self.runs);
                return;
            }
        };
        let cls = &mut self.row_cls[xs..xe];
        for (c, px) in cls.iter_mut().zip(row[a..b].chunks_exact(3)) {
            *c = lut.classify(px[0], px[1], px[2]);
        }
        run_length(&self.row_cls[xs..], xe - xs, xs, y as u16, &mut self.runs);
    }

    fn all_components(&mut self, min_area: u32) {
        split_runs(&self.runs, &mut self.crun, u8::MAX);
        for (i, c) in ColourName::ALL.into_iter().enumerate() {
            let mut out = std::mem::take(&mut self.blobs[i]);
            components(
                self.crun.get(bit_index(c)),
                c,
                min_area,
                &mut self.parent,
                &mut self.edges,
                &mut self.acc,
                &mut out,
            );
            largest_first(&mut out);
            self.blobs[i] = out;
        }
    }
}

/// Runs split by class bit: list `k` holds the runs whose mask has bit
/// `k`, as `(y, x0, x1)`, horizontally adjacent ones joined (one pass over
/// the runs, looking only at the bits each has).
/// Each list starts with a sentinel entry (no run touches it); the buffers
/// only grow, `len` says how much of each is the list.
#[derive(Debug, Default, Clone)]
struct Lists {
    data: [Vec<(u16, u16, u16)>; 8],
    len: [usize; 8],
}

impl Lists {
    /// The runs with bit `k`.
    fn get(&self, k: usize) -> &[(u16, u16, u16)] {
        let k = k & 7;
        self.data[k].get(1..self.len[k]).unwrap_or(&[])
    }
}

/// Fill `lists` from `runs` (row order, then x order; see [`Lists`]), the
/// lists of the bits in `wanted` (the others are left empty).
/// Without data-dependent branches: each run is written where it goes (the
/// list's end, or over its last run when it joins that one).
fn split_runs(runs: &[Run], lists: &mut Lists, wanted: u8) {
    const SENTINEL: (u16, u16, u16) = (u16::MAX, u16::MAX, u16::MAX);
    let mut len = [1usize; 8];
    let mut last = [SENTINEL; 8];
    for d in lists.data.iter_mut() {
        if d.len() < runs.len() + 1 {
            d.resize(runs.len() + 1, SENTINEL);
        }
        d[0] = SENTINEL;
    }
    for r in runs {
        let mut m = r.mask & wanted;
        while m != 0 {
            let k = (m.trailing_zeros() & 7) as usize;
            m &= m - 1;
            let (n, l) = (len[k], last[k]);
            let join = (l.0 == r.y) & (l.2 == r.x0);
            let at = n - join as usize;
            let run = (r.y, if join { l.1 } else { r.x0 }, r.x1);
            lists.data[k][at] = run;
            last[k] = run;
            len[k] = at + 1;
        }
    }
    lists.len = len;
}

/// Index of a colour's bit in a class mask (its list in [`Lists`]).
fn bit_index(c: ColourName) -> usize {
    colour_bit(c).trailing_zeros() as usize
}

/// Union-find over the runs `crun` (`(y, x0, x1)`, row order, then x
/// order, none touching another of its row; 8-connected); blobs of at
/// least `min_area` pixels, labelled colour `c`, to `out` in the order of
/// their first pixel, row by row (see [`largest_first`]).
fn components(
    crun: &[(u16, u16, u16)],
    c: ColourName,
    min_area: u32,
    parent: &mut Vec<u32>,
    edges: &mut Vec<(u32, u32)>,
    acc: &mut Vec<Acc>,
    out: &mut Vec<Blob>,
) {
    out.clear();
    let n = crun.len();
    // touching pairs: a walk over two rows takes fewer steps than the
    // rows have runs, so 2n entries hold them all
    if edges.len() < 2 * n + 1 {
        edges.resize(2 * n + 1, (0, 0));
    }
    let mut e = 0;
    parent.clear();
    parent.extend(0..n as u32);
    // two pointers: previous row's runs [p0, p1), current row's [c0, c1)
    let (mut p0, mut p1) = (0usize, 0usize);
    let mut c0 = 0usize;
    while c0 < n {
        let y = crun[c0].0;
        let mut c1 = c0;
        while c1 < n && crun[c1].0 == y {
            c1 += 1;
        }
        if p1 > p0 && crun[p0].0 + 1 == y {
            // one merge-like walk over both rows: each step looks at one
            // pair and moves past the run that ends first (no inner loops,
            // whose exits are hard to predict on noisy rows). 8-connected:
            // [x0, x1) touches [px0, px1) when x0 <= px1 and px0 <= x1.
            // The touching pairs are collected without a branch (each
            // step writes one, which counts only if the runs touch), and
            // joined after the walk.
            let (mut i, mut j) = (c0, p0);
            while i < c1 && j < p1 {
                let (_, x0, x1) = crun[i];
                let (_, px0, px1) = crun[j];
                edges[e] = (i as u32, j as u32);
                e += ((x0 <= px1) & (px0 <= x1)) as usize;
                // runs of a row neither overlap nor touch: the current one
                // can still touch the next previous run only if it ends
                // beyond this one
                let next_i = x1 < px1;
                i += next_i as usize;
                j += (!next_i) as usize;
            }
        }
        p0 = c0;
        p1 = c1;
        c0 = c1;
    }
    for &(a, b) in &edges[..e] {
        union(parent, a, b);
    }
    acc.clear();
    acc.resize(
        n,
        Acc {
            area: 0,
            sx: 0,
            sy: 0,
            x_min: u16::MAX,
            y_min: u16::MAX,
            x_max: 0,
            y_max: 0,
        },
    );
    // every run's parent is a run before it (roots are the first of their
    // set): in index order, a parent's parent is already its root
    for i in 0..n {
        parent[i] = parent[parent[i] as usize];
    }
    for (i, &(y, x0, x1)) in crun.iter().enumerate() {
        let root = parent[i] as usize;
        let len = (x1 - x0) as u32;
        let a = &mut acc[root];
        a.area += len;
        // sum of x over x0..x1; (x0 + x1 - 1) * len is always even
        a.sx += (x0 as u64 + x1 as u64 - 1) * len as u64 / 2;
        a.sy += y as u64 * len as u64;
        a.x_min = a.x_min.min(x0);
        a.x_max = a.x_max.max(x1 - 1);
        a.y_min = a.y_min.min(y);
        a.y_max = a.y_max.max(y);
    }
    // the roots large enough, gathered without a branch, then their blobs
    let mut k = 0;
    for (i, a) in acc.iter().enumerate() {
        parent[k] = i as u32;
        k += (a.area >= min_area.max(1)) as usize;
    }
    for &i in &parent[..k] {
        let a = &acc[i as usize];
        {
            out.push(Blob {
                colour: c,
                area: a.area,
                cx: a.sx as f64 / a.area as f64,
                cy: a.sy as f64 / a.area as f64,
                x_min: a.x_min,
                y_min: a.y_min,
                x_max: a.x_max,
                y_max: a.y_max,
                clipped: false,
            });
        }
    }
}

/// Largest first; equal areas stay in the order of their first pixel.
fn largest_first(blobs: &mut [Blob]) {
    blobs.sort_by_key(|b| std::cmp::Reverse(b.area));
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        // keep the smaller index as root: roots stay first in their set
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// Connected components of a small rectangle of per-pixel bit masks (one
/// bit per threshold level, say), for re-segmenting a window several ways
/// at the cost of one run-length encoding.
#[derive(Debug, Default)]
pub(crate) struct MaskRegions {
    runs: Vec<Run>,
    crun: Lists,
    parent: Vec<u32>,
    edges: Vec<(u32, u32)>,
    acc: Vec<Acc>,
}

impl MaskRegions {
    /// Run-length encode `masks` (`rw` pixels a row, row-major), whose
    /// first pixel is frame pixel `(x0, y0)`.
    pub fn encode(&mut self, masks: &[u8], rw: usize, x0: usize, y0: usize) {
        self.runs.clear();
        if rw == 0 {
            return;
        }
        for (i, row) in masks.chunks_exact(rw).enumerate() {
            run_length(row, rw, x0, (y0 + i) as u16, &mut self.runs);
        }
        split_runs(&self.runs, &mut self.crun, u8::MAX);
    }

    /// The 8-connected blobs of the pixels whose mask has `bit`, labelled
    /// colour `c`, largest first (as [`Segmenter`]'s blobs).
    pub fn blobs(&mut self, bit: u8, c: ColourName, out: &mut Vec<Blob>) {
        components(
            self.crun.get(bit.trailing_zeros() as usize),
            c,
            1,
            &mut self.parent,
            &mut self.edges,
            &mut self.acc,
            out,
        );
        largest_first(out);
    }
}

/// Classes of the table indices `idx` to `cls` by `class` (as many as
/// both hold): eight at a time, the last eight overlapping the ones before
/// (no loop exit per pixel).
#[inline(always)]
fn lookup<I: Copy>(idx: &[I], cls: &mut [u8], class: impl Fn(I) -> u8) {
    let n = idx.len().min(cls.len());
    if n < 8 {
        for (c, &i) in cls.iter_mut().zip(idx) {
            *c = class(i);
        }
        return;
    }
    let mut x = 0;
    loop {
        let at = x.min(n - 8);
        let i: &[I; 8] = idx[at..at + 8].try_into().expect("8 indices");
        let c: &mut [u8; 8] = (&mut cls[at..at + 8]).try_into().expect("8 classes");
        for k in 0..8 {
            c[k] = class(i[k]);
        }
        if at == n - 8 {
            break;
        }
        x += 8;
    }
}

/// Coarse cells of coarse-to-fine segmentation, pixels: each is sampled as
/// the mean of its top 2 x 2 pixels.
const CELL_W: usize = 2;
const CELL_H: usize = 4;

/// Bit `k` set where `cls[c + k] != cls[c + k - 1]`, for `k` in `0..64`
/// (`1 <= c` and `c + 64 <= cls.len()`).
fn boundaries64(cls: &[u8], c: usize) -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: SSE2 is part of every x86-64 CPU (the target's baseline)
        #[allow(unsafe_code)]
        unsafe {
            boundaries64_sse2(cls, c)
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        boundaries64_words(cls, c)
    }
}

/// [`boundaries64`] eight classes a word.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
fn boundaries64_words(cls: &[u8], c: usize) -> u64 {
    (0..8).fold(0, |bits, k| {
        bits | word_boundaries(cls, c + 8 * k) << (8 * k)
    })
}

/// Bit `k` set where `cls[p + k] != cls[p + k - 1]`, for `k` in `0..8`
/// (`1 <= p` and `p + 8 <= cls.len()`): bit 7 of each byte of a word
/// compared with itself shifted by one class, gathered into a byte.
fn word_boundaries(cls: &[u8], p: usize) -> u64 {
    const LOW7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    // gathers bit 8t of a word into bit t of its top byte
    const GATHER: u64 = 0x0102_0408_1020_4080;
    let word = |at: usize| u64::from_le_bytes(cls[at..at + 8].try_into().expect("8 bytes"));
    let d = word(p) ^ word(p - 1);
    // bit 7 of each byte of `d` that is not zero
    let m = (((d & LOW7) + LOW7) | d) & !LOW7;
    (m >> 7).wrapping_mul(GATHER) >> 56
}

/// [`boundaries64`] sixteen classes a vector compare.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse2")]
fn boundaries64_sse2(cls: &[u8], c: usize) -> u64 {
    use std::arch::x86_64::{_mm_cmpeq_epi8, _mm_movemask_epi8, _mm_set_epi64x};
    let word = |at: usize| i64::from_le_bytes(cls[at..at + 8].try_into().expect("8 bytes"));
    let v = |at: usize| _mm_set_epi64x(word(at + 8), word(at));
    let mut same = 0u64;
    for j in 0..4 {
        let eq = _mm_cmpeq_epi8(v(c + 16 * j), v(c + 16 * j - 1));
        same |= (_mm_movemask_epi8(eq) as u32 as u64) << (16 * j);
    }
    !same
}

/// Bytes a row of classes has past its last pixel, read by [`run_length`]
/// (a block of 64 classes and one word past it).
const RUN_SLACK: usize = 72;

/// `[lo, hi)` grown to a multiple of `n` long within `[min, max)` (or to
/// all of it), moved left where it would pass `max`.
fn widen(lo: usize, hi: usize, min: usize, max: usize, n: usize) -> (usize, usize) {
    if lo >= hi {
        return (lo, hi);
    }
    let len = (hi - lo).next_multiple_of(n);
    if len >= max.saturating_sub(min) {
        (min.min(lo), max.max(hi))
    } else {
        let s = lo.min(max - len);
        (s, s + len)
    }
}

/// Append the non-zero runs of one classified row, `cls[..n]` (`cls[0]` is
/// pixel `x0`; bytes of `cls` beyond `n` are read, not used, which spares
/// the scalar tail).
/// The row's boundaries (a class unlike the one before) are gathered 64
/// positions at a time into a bit mask, eight at a time from a word
/// compared with itself shifted by one class, and then visited bit by bit:
/// few branches depend on the data, which on noisy rows would be coin
/// tosses.
fn run_length(cls: &[u8], n: usize, x0: usize, y: u16, runs: &mut Vec<Run>) {
    let n = n.min(cls.len());
    if n == 0 {
        return;
    }
    // a run of background is written and dropped again (no branch)
    let emit = |runs: &mut Vec<Run>, start: usize, end: usize, mask: u8| {
        let k = runs.len();
        runs.push(Run {
            y,
            x0: (x0 + start) as u16,
            x1: (x0 + end) as u16,
            mask,
        });
        runs.truncate(k + (mask != 0) as usize);
    };
    runs.reserve(n + 1);
    let (mut start, mut cur) = (0usize, cls[0]);
    let mut c = 1;
    while c < n {
        let end = (c + 64).min(n);
        let mut bits = 0u64;
        let mut p = c;
        if c + 64 <= cls.len() {
            // a whole block whatever the span's length: no loop exit for
            // the branch predictor to miss
            bits = boundaries64(cls, c);
            p = end;
        }
        while p < end && p + 8 <= cls.len() {
            // (bits past `end` fall off the word or are masked below)
            bits |= word_boundaries(cls, p) << (p - c);
            p += 8;
        }
        while p < end {
            bits |= ((cls[p] != cls[p - 1]) as u64) << (p - c);
            p += 1;
        }
        bits &= u64::MAX >> (64 - (end - c));
        while bits != 0 {
            let q = c + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            emit(runs, start, q, cur);
            start = q;
            cur = cls[q];
        }
        c = end;
    }
    emit(runs, start, n, cur);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::Calibration;

    fn image(w: usize, h: usize, f: impl Fn(usize, usize) -> [u8; 3]) -> Vec<u8> {
        let mut v = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                v.extend_from_slice(&f(x, y));
            }
        }
        v
    }

    fn seg(rgb: &[u8], w: usize, h: usize, s: Smoothing) -> Segmenter {
        let lut = ColourLut::new(&Calibration::default());
        let rows = vec![(0u16, w as u16); h];
        let mut sg = Segmenter::new();
        sg.segment(rgb, w, h, &rows, &lut, s, 1);
        sg
    }

    const GREY: [u8; 3] = [100, 100, 100];
    const YELLOW: [u8; 3] = [230, 220, 30];
    const RED: [u8; 3] = [240, 10, 10];

    #[test]
    fn disc_blob_has_its_centroid_area_and_box() {
        let (w, h) = (64, 48);
        let rgb = image(w, h, |x, y| {
            let (dx, dy) = (x as f64 - 20.0, y as f64 - 30.0);
            if dx * dx + dy * dy <= 25.0 {
                YELLOW
            } else {
                GREY
            }
        });
        let sg = seg(&rgb, w, h, Smoothing::None);
        let b = &sg.blobs[1];
        assert_eq!(b.len(), 1, "{b:?}");
        assert_eq!(b[0].colour, ColourName::Yellow);
        assert_eq!(b[0].area, 81);
        assert!((b[0].cx - 20.0).abs() < 1e-9 && (b[0].cy - 30.0).abs() < 1e-9);
        assert_eq!(
            (b[0].x_min, b[0].x_max, b[0].y_min, b[0].y_max),
            (15, 25, 25, 35)
        );
        assert!(sg.blobs[0].is_empty());
        // smoothing keeps the centroid of a symmetric blob
        let sg = seg(&rgb, w, h, Smoothing::Binomial3x3);
        let b = &sg.blobs[1];
        assert_eq!(b.len(), 1);
        assert!((b[0].cx - 20.0).abs() < 1e-9 && (b[0].cy - 30.0).abs() < 1e-9);
    }

    #[test]
    fn u_shape_joins_and_diagonals_are_8_connected() {
        let (w, h) = (20, 10);
        // a U: two columns joined at the bottom, plus a diagonal chain
        let rgb = image(w, h, |x, y| {
            let u =
                ((2..=6).contains(&y) && (x == 2 || x == 6)) || (y == 6 && (2..=6).contains(&x));
            let d = (10..=14).contains(&x) && y == x - 10 + 2;
            if u || d { RED } else { GREY }
        });
        let sg = seg(&rgb, w, h, Smoothing::None);
        let b = &sg.blobs[0];
        assert_eq!(b.len(), 2, "{b:?}");
        assert_eq!(b[0].area, 13);
        assert_eq!(b[1].area, 5);
    }

    #[test]
    fn rows_limit_the_classified_area() {
        let (w, h) = (32, 8);
        let rgb = image(w, h, |_, _| YELLOW);
        let lut = ColourLut::new(&Calibration::default());
        let rows: Vec<(u16, u16)> = (0..h)
            .map(|y| if y < 4 { (4, 10) } else { (0, 0) })
            .collect();
        let mut sg = Segmenter::new();
        sg.segment(&rgb, w, h, &rows, &lut, Smoothing::Binomial3x3, 1);
        assert_eq!(sg.blobs[1].len(), 1);
        assert_eq!(sg.blobs[1][0].area, 24);
        assert_eq!((sg.blobs[1][0].x_min, sg.blobs[1][0].x_max), (4, 9));
    }

    #[test]
    fn interlaced_chroma_is_joined_by_vertical_smoothing() {
        // a yellow square whose odd rows are grey-ish yellow: unsmoothed it
        // splits into rows, smoothed it is one blob
        let (w, h) = (30, 30);
        let rgb = image(w, h, |x, y| {
            if (10..20).contains(&x) && (10..20).contains(&y) {
                if y % 2 == 0 { YELLOW } else { [200, 190, 150] }
            } else {
                GREY
            }
        });
        assert!(seg(&rgb, w, h, Smoothing::None).blobs[1].len() >= 4);
        let sg = seg(&rgb, w, h, Smoothing::Vertical);
        assert_eq!(sg.blobs[1].len(), 1, "{:?}", sg.blobs[1]);
    }

    /// Blobs of one bit by flood fill over the pixels (8-connected): area,
    /// box and pixel sums, sorted as `components` sorts.
    fn flood_blobs(masks: &[u8], w: usize, bit: u8) -> Vec<(u32, u64, u64, [u16; 4])> {
        let h = masks.len() / w;
        let mut seen = vec![false; masks.len()];
        let mut out = Vec::new();
        for start in 0..masks.len() {
            if seen[start] || masks[start] & bit == 0 {
                continue;
            }
            seen[start] = true;
            let mut stack = vec![start];
            let (mut area, mut sx, mut sy) = (0u32, 0u64, 0u64);
            let mut bx = [u16::MAX, u16::MAX, 0, 0];
            while let Some(i) = stack.pop() {
                let (x, y) = (i % w, i / w);
                area += 1;
                sx += x as u64;
                sy += y as u64;
                bx = [
                    bx[0].min(x as u16),
                    bx[1].min(y as u16),
                    bx[2].max(x as u16),
                    bx[3].max(y as u16),
                ];
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                        if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                            continue;
                        }
                        let j = ny as usize * w + nx as usize;
                        if !seen[j] && masks[j] & bit != 0 {
                            seen[j] = true;
                            stack.push(j);
                        }
                    }
                }
            }
            out.push((area, sx, sy, bx));
        }
        out.sort_by_key(|b| std::cmp::Reverse(b.0));
        out
    }

    proptest::proptest! {
        #[test]
        fn runs_and_union_find_equal_a_flood_fill(
            w in 1usize..40,
            h in 1usize..30,
            density in 0.05f64..0.95,
            seed in 0u64..u64::MAX,
        ) {
            let mut x = seed | 1;
            let mut next = || {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x
            };
            // masks of two bits, each set with the given density
            let masks: Vec<u8> = (0..w * h)
                .map(|_| {
                    let a = ((next() % 1000) as f64) < density * 1000.0;
                    let b = ((next() % 1000) as f64) < density * 1000.0;
                    a as u8 | ((b as u8) << 1)
                })
                .collect();
            let mut regions = MaskRegions::default();
            regions.encode(&masks, w, 0, 0);
            for bit in [1u8, 2] {
                let mut got = Vec::new();
                regions.blobs(bit, ColourName::Red, &mut got);
                let want = flood_blobs(&masks, w, bit);
                proptest::prop_assert_eq!(got.len(), want.len());
                for (g, (area, sx, sy, bx)) in got.iter().zip(&want) {
                    proptest::prop_assert_eq!(g.area, *area);
                    proptest::prop_assert!((g.cx - *sx as f64 / *area as f64).abs() < 1e-9);
                    proptest::prop_assert!((g.cy - *sy as f64 / *area as f64).abs() < 1e-9);
                    proptest::prop_assert_eq!([g.x_min, g.y_min, g.x_max, g.y_max], *bx);
                }
            }
        }
    }

    /// `n` rectangles (inclusive), each corner in the `w x h` frame, up to
    /// `dx x dy` more to the right and down (they may pass the frame).
    fn random_rects(
        next: &mut impl FnMut() -> u64,
        n: usize,
        (w, h): (usize, usize),
        (dx, dy): (u64, u64),
    ) -> Vec<(usize, usize, usize, usize)> {
        (0..n)
            .map(|_| {
                let (x0, y0) = ((next() % w as u64) as usize, (next() % h as u64) as usize);
                (
                    x0,
                    y0,
                    x0 + (next() % dx) as usize,
                    y0 + (next() % dy) as usize,
                )
            })
            .collect()
    }

    /// A xorshift sequence from `seed` (not 0).
    fn xorshift(mut x: u64) -> impl FnMut() -> u64 {
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        }
    }

    /// Yellow, grey, pink, green and blue that the default thresholds
    /// classify.
    const PALETTE: [[u8; 3]; 5] = [YELLOW, GREY, [230, 60, 160], [40, 180, 60], [30, 60, 200]];

    #[test]
    fn coarse_blobs_are_those_of_the_cells_classified_one_by_one() {
        // each 2 x 4 cell is the rounded mean of its top 2 x 2 pixels,
        // looked up in the coarse table; the blobs are the 8-connected
        // regions of those cells, in full-resolution pixels
        let lut = ColourLut::new(&Calibration::default());
        let colours = PALETTE;
        let mut next = xorshift(777);
        for (w, h) in [(64, 48), (97, 61), (34, 9), (17, 4)] {
            // blocks of one colour 2 to 5 px a side, so cells mix colours
            let bw = 2 + (next() % 4) as usize;
            let pick: Vec<usize> = (0..w * h).map(|_| (next() % 5) as usize).collect();
            let rgb = image(w, h, |x, y| colours[pick[(y / bw) * w + x / bw]]);
            let rows: Vec<(u16, u16)> = vec![(0, w as u16); h];
            let mut sg = Segmenter::new();
            sg.coarse(&rgb, w, h, &rows, &lut, 1);
            let (cw, ch) = (w / 2, h / 4);
            let px = |x: usize, y: usize, c: usize| rgb[(y * w + x) * 3 + c] as u16;
            let cells: Vec<u8> = (0..cw * ch)
                .map(|i| {
                    let (x, y) = (2 * (i % cw), 4 * (i / cw));
                    let m = |c: usize| {
                        let l = (px(x, y, c) + px(x, y + 1, c) + 1) >> 1;
                        let r = (px(x + 1, y, c) + px(x + 1, y + 1, c) + 1) >> 1;
                        ((l + r + 1) >> 1) as u8
                    };
                    lut.classify_coarse(m(0), m(1), m(2))
                })
                .collect();
            for (k, c) in ColourName::ALL.into_iter().enumerate() {
                let mut want = flood_blobs(&cells, cw, colour_bit(c));
                let mut got: Vec<_> = sg.coarse_blobs[k]
                    .iter()
                    .map(|b| (b.area, b.x_min, b.y_min, b.x_max, b.y_max))
                    .collect();
                let mut want: Vec<_> = want
                    .drain(..)
                    .map(|(a, _, _, [x0, y0, x1, y1])| {
                        let x1 = (2 * x1 + 1).min(w as u16 - 1);
                        let y1 = (4 * y1 + 3).min(h as u16 - 1);
                        (8 * a, 2 * x0, 4 * y0, x1, y1)
                    })
                    .collect();
                got.sort();
                want.sort();
                assert_eq!(got, want, "{w} x {h}, {c:?}");
            }
        }
    }

    #[test]
    fn block_boundaries_are_the_changes_of_class() {
        let mut next = xorshift(99);
        for density in [1u64, 3, 10, 50] {
            // classes that change with the given odds (in 64), some
            // differing from their neighbour in one bit only
            let mut cls = vec![0u8; 200];
            for i in 1..cls.len() {
                cls[i] = if next() % 64 < density {
                    cls[i - 1] ^ (1 << (next() % 8))
                } else {
                    cls[i - 1]
                };
            }
            for c in 1..=cls.len() - 64 {
                let want = (0..64).fold(0u64, |b, k| {
                    b | ((cls[c + k] != cls[c + k - 1]) as u64) << k
                });
                assert_eq!(boundaries64(&cls, c), want, "at {c}");
                assert_eq!(boundaries64_words(&cls, c), want, "at {c}");
            }
        }
    }

    #[test]
    fn wide_vector_code_gives_the_baseline_results() {
        // the AVX2 versions of the coarse and fine passes (where this CPU
        // has AVX2; else both segmenters run the baseline code)
        let lut = ColourLut::new(&Calibration::default());
        let colours = PALETTE;
        let mut next = xorshift(31337);
        for (w, h) in [(640, 480), (97, 61), (33, 5)] {
            let bw = 1 + (next() % 4) as usize;
            let pick: Vec<usize> = (0..w * h).map(|_| (next() % 5) as usize).collect();
            let rgb = image(w, h, |x, y| colours[pick[(y / bw) * w + x / bw]]);
            let rows: Vec<(u16, u16)> = (0..h)
                .map(|y| (if y % 3 == 1 { 3 } else { 0 }, w as u16))
                .collect();
            let rects = random_rects(&mut next, 12, (w, h), (70, 50));
            let mut wide = Segmenter::new();
            let mut base = Segmenter::new();
            base.set_wide_vectors(false);
            for sg in [&mut wide, &mut base] {
                sg.coarse(&rgb, w, h, &rows, &lut, 8);
                sg.fine(&rgb, w, h, &rows, &rects[..6], &lut, Smoothing::Binomial3x3);
                sg.extend(&rgb, w, h, &rows, &rects[6..], &lut, Smoothing::Binomial3x3);
                sg.region_blobs(w, h, &rows, 1, 26);
            }
            assert_eq!(wide.coarse_blobs, base.coarse_blobs, "{w} x {h}");
            assert_eq!(wide.runs(), base.runs(), "{w} x {h}");
            assert_eq!(wide.blobs, base.blobs, "{w} x {h}");
            assert!(!base.runs().is_empty() && !base.coarse_blobs[1].is_empty());
        }
    }

    #[test]
    fn paired_rows_classify_as_single_rows() {
        // the fine pass smooths and classifies a cell row's two rows
        // together where their spans agree, one row at a time where the
        // crop makes them differ: the runs equal a full pass's, row by row
        let mut next = xorshift(12345);
        let colours = PALETTE;
        for (w, h) in [(64, 48), (97, 61), (5, 3), (33, 1)] {
            let noise: Vec<usize> = (0..w * h).map(|_| (next() % 5) as usize).collect();
            let rgb = image(w, h, |x, y| colours[noise[y * w + x]]);
            let lut = ColourLut::new(&Calibration::default());
            // odd rows of the lower half lose their first 5 columns
            let rows: Vec<(u16, u16)> = (0..h)
                .map(|y| (if y % 2 == 1 && y > h / 2 { 5 } else { 0 }, w as u16))
                .collect();
            let mut full = Segmenter::new();
            full.segment(&rgb, w, h, &rows, &lut, Smoothing::Binomial3x3, 1);
            let mut fine = Segmenter::new();
            let all = [(0, 0, w - 1, h - 1)];
            fine.fine(&rgb, w, h, &rows, &all, &lut, Smoothing::Binomial3x3);
            assert!(!full.runs().is_empty());
            assert_eq!(fine.runs(), full.runs(), "{w} x {h}");
        }
    }

    #[test]
    fn fine_region_is_the_union_of_the_rects_in_whole_cells() {
        // random rects in two calls (fine, then extend): the classified
        // pixels are those of the union, rounded out to 2 x 2 cells and cut
        // to the frame and the crop, each classified once
        let (w, h) = (97, 61);
        let rgb = image(w, h, |x, y| if (x + y) % 7 == 0 { YELLOW } else { GREY });
        let lut = ColourLut::new(&Calibration::default());
        // a crop that leaves out the first 3 columns of the odd rows
        let rows: Vec<(u16, u16)> = (0..h)
            .map(|y| (if y % 2 == 1 { 3 } else { 0 }, w as u16))
            .collect();
        let mut x = 99u64;
        let mut next = |n: usize| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % n as u64) as usize
        };
        // how many rects each call gets, from a second sequence
        let mut x_count = 7u64;
        let seed_count = |c: &mut u64| {
            *c = c
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (*c >> 33) as usize
        };
        for _ in 0..50 {
            let mut rects = |n: usize| -> Vec<(usize, usize, usize, usize)> {
                (0..n)
                    .map(|_| {
                        let (x0, y0) = (next(w + 10), next(h + 10));
                        (x0, y0, x0 + next(40), y0 + next(30))
                    })
                    .collect()
            };
            let (n1, n2) = (
                1 + (seed_count(&mut x_count) % 6),
                seed_count(&mut x_count) % 6,
            );
            let first = rects(n1);
            let more = rects(n2);
            let mut sg = Segmenter::new();
            sg.fine(&rgb, w, h, &rows, &first, &lut, Smoothing::Binomial3x3);
            sg.extend(&rgb, w, h, &rows, &more, &lut, Smoothing::Binomial3x3);
            let mut want = 0;
            for (y, r) in rows.iter().enumerate() {
                for x in r.0 as usize..w {
                    let inside = first.iter().chain(&more).any(|&(x0, y0, x1, y1)| {
                        x0 < w
                            && y0 < h
                            && x / 2 >= x0 / 2
                            && x / 2 <= x1.min(w - 1) / 2
                            && y / 2 >= y0 / 2
                            && y / 2 <= y1.min(h - 1) / 2
                    });
                    want += inside as usize;
                }
            }
            assert_eq!(sg.fine_pixels(), want, "{first:?} then {more:?}");
            // runs stay in row order, then x order, as union-find needs
            let r = sg.runs();
            assert!(r.windows(2).all(|p| (p[0].y, p[0].x1) <= (p[1].y, p[1].x0)));
        }
    }

    #[test]
    fn blobs_the_region_may_cut_are_those_whose_ring_leaves_it() {
        // blocks of colour in random windows: a blob is marked clipped when
        // a pixel of its box grown by one (in the frame and the crop) is
        // outside the region, and only then (blobs over `check_side` never)
        let lut = ColourLut::new(&Calibration::default());
        let mut next = xorshift(4242);
        let (w, h) = (37, 29);
        let mut marked = [0usize; 2];
        for _ in 0..300 {
            // a ragged crop: each row starts and ends up to 7 px in
            let rows: Vec<(u16, u16)> = (0..h)
                .map(|_| ((next() % 8) as u16, w as u16 - (next() % 8) as u16))
                .collect();
            let bw = 2 + (next() % 6) as usize;
            let pick: Vec<usize> = (0..w * h).map(|_| (next() % 5) as usize).collect();
            let rgb = image(w, h, |x, y| PALETTE[pick[(y / bw) * w + x / bw]]);
            let n = 1 + (next() % 5) as usize;
            let rects = random_rects(&mut next, n, (w, h), (20, 15));
            let check_side = 4 + (next() % 20) as u32;
            let mut sg = Segmenter::new();
            sg.fine(&rgb, w, h, &rows, &rects, &lut, Smoothing::Binomial3x3);
            sg.region_blobs(w, h, &rows, 1, check_side);
            let in_region = |x: usize, y: usize| {
                rects.iter().any(|&(x0, y0, x1, y1)| {
                    x / 2 >= x0 / 2
                        && x / 2 <= x1.min(w - 1) / 2
                        && y / 2 >= y0 / 2
                        && y / 2 <= y1.min(h - 1) / 2
                })
            };
            let in_crop = |x: usize, y: usize| x >= rows[y].0 as usize && x < rows[y].1 as usize;
            for b in sg.blobs.iter().flatten() {
                let (x0, y0) = (
                    (b.x_min as usize).saturating_sub(1),
                    (b.y_min as usize).saturating_sub(1),
                );
                let (x1, y1) = (
                    (b.x_max as usize + 1).min(w - 1),
                    (b.y_max as usize + 1).min(h - 1),
                );
                let ring = (x0..=x1)
                    .flat_map(|x| [(x, y0), (x, y1)])
                    .chain((y0..=y1).flat_map(|y| [(x0, y), (x1, y)]));
                let want = b.width() <= check_side
                    && b.height() <= check_side
                    && ring
                        .into_iter()
                        .any(|(x, y)| in_crop(x, y) && !in_region(x, y));
                assert_eq!(
                    b.clipped, want,
                    "{b:?} in {rects:?}, check_side {check_side}"
                );
                marked[want as usize] += 1;
            }
        }
        // both kinds were seen
        assert!(marked[0] > 50 && marked[1] > 50, "{marked:?}");
    }
}
