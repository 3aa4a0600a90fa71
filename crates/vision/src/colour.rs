//! RGB -> HSV (OpenCV's 8-bit scale) and the RGB -> colour-class lookup
//! table (CMVision design: one table lookup classifies a pixel into every
//! colour at once).

use crate::calibration::{Calibration, ColourName, HsvRange};

/// OpenCV-scale HSV of an 8-bit RGB pixel: H 0..180 (degrees / 2), S and V
/// 0..255, as `cv2.cvtColor(.., COLOR_BGR2HSV)` computes it.
///
/// In integers: the hue in OpenCV units is `30 (a - b) / d` plus 0, 60 or
/// 120 (by the largest channel) plus 180 when negative, rounded half up;
/// the same as OpenCV's floating-point formula rounded (kept in the tests)
/// (a quotient with a denominator of at most 255 is either a half-integer
/// exactly, which single precision holds, or at least 1/510 away from one,
/// far beyond its rounding error). Checked for every 8-bit colour in the
/// tests.
#[inline]
pub fn rgb_to_hsv(r: u8, g: u8, b: u8) -> [u16; 3] {
    let v = r.max(g).max(b) as u32;
    let d = v - r.min(g).min(b) as u32;
    let s = (255 * d + v / 2).checked_div(v).unwrap_or(0);
    let (n, den) = hue_fraction(r, g, b);
    let h = n.checked_div(den).map_or(0, |q| q % 180);
    [h as u16, s as u16, v as u16]
}

/// The hue before rounding down, as a fraction `n / den` of OpenCV units
/// plus one half: [`rgb_to_hsv`]'s hue is `floor(n / den) % 180` (0 when
/// `den` is 0, a grey). Lets a hue be compared with a bound `k` without a
/// division: `floor(n / den) >= k` is `n >= k * den`.
#[inline]
pub(crate) fn hue_fraction(r: u8, g: u8, b: u8) -> (u32, u32) {
    let (r, g, b) = (r as i32, g as i32, b as i32);
    let v = r.max(g).max(b);
    let d = v - r.min(g).min(b);
    // hue = p / d in OpenCV units, p >= 0, by the largest channel (all
    // three computed and one selected: no branch to mispredict)
    let pr = 30 * (g - b);
    let pr = pr + 180 * d * (pr < 0) as i32;
    let pg = 60 * d + 30 * (b - r);
    let pb = 120 * d + 30 * (r - g);
    let p = if v == r {
        pr
    } else if v == g {
        pg
    } else {
        pb
    };
    // round half up: floor((p + d / 2) / d); a grey (d = 0) gives (0, 0)
    ((2 * p + d) as u32, (2 * d) as u32)
}

/// Bit of a colour in a class mask.
pub const fn colour_bit(c: ColourName) -> u8 {
    match c {
        ColourName::Red => 1,
        ColourName::Yellow => 2,
        ColourName::Blue => 4,
        ColourName::Pink => 8,
        ColourName::Green => 16,
    }
}

/// Bits kept per channel in the table index (64 levels: 4-wide bins).
pub const LUT_BITS: u32 = 6;
const LUT_SIZE: usize = 1 << (3 * LUT_BITS);

/// Table index of a colour given by its bins (each below `1 << LUT_BITS`).
#[inline(always)]
fn bin_index(r: usize, g: usize, b: usize) -> usize {
    table_index(r as u32, g as u32, b as u32) as usize & (LUT_SIZE - 1)
}

/// [`bin_index`] in 32 bits (no mask: bins below `1 << LUT_BITS` give an
/// index below `LUT_SIZE`).
#[inline(always)]
fn table_index(r: u32, g: u32, b: u32) -> u32 {
    (r << (2 * LUT_BITS)) | (g << LUT_BITS) | b
}

/// Coarse table index of a colour: 5 bits a channel.
#[inline(always)]
fn coarse_bin_index(r: u8, g: u8, b: u8) -> u16 {
    (((r >> 3) as u16) << 10) | (((g >> 3) as u16) << 5) | (b >> 3) as u16
}
/// Table indices of the colours `bins` holds as table bins, three bytes a
/// colour (see [`ColourLut::classify_index`]); one index per whole colour,
/// as many as `out` holds.
#[inline(always)]
pub fn bins_index(bins: &[u8], out: &mut [u32]) {
    for (o, p) in out.iter_mut().zip(bins.chunks_exact(3)) {
        *o = table_index(p[0] as u32, p[1] as u32, p[2] as u32);
    }
}
/// The class masks by `lut` of pixels `x0..x0 + out.len()` of a row from
/// its vertical binomial sums `v` (three `u16` a pixel, as
/// `Segmenter`'s fine pass makes them: `up + 2 mid + down` per channel):
/// each pixel's table bin is `(left + 2 mid + right + 8) >> 6` per channel
/// (the 3 x 3 binomial, rounded, then its 6-bit bin), classified by its
/// table index: a byte shuffle to `b, g, r, 0` and two multiply-adds give
/// `b + 64 g` and `r` in 16 bits and `b + 64 g + 4096 r` in 32, and the
/// eight indices of a vector are looked up straight from it. Every pixel
/// must have both neighbours in `v` (`x0 >= 1`, `3 (x0 + out.len() + 1)
/// <= v.len()`); in 256-bit vectors of eight pixels, two a step (the last
/// step overlapping the one before; fewer than eight pixels one by one).
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
#[allow(unsafe_code)]
pub unsafe fn classify_smoothed_avx2(v: &[u16], x0: usize, lut: &ColourLut, out: &mut [u8]) {
    use std::arch::x86_64::{
        __m128i, __m256i, _mm_loadu_si128, _mm_setzero_si128, _mm256_add_epi16, _mm256_loadu_si256,
        _mm256_madd_epi16, _mm256_maddubs_epi16, _mm256_packus_epi16, _mm256_permute4x64_epi64,
        _mm256_set_m128i, _mm256_set1_epi16, _mm256_setr_epi8, _mm256_setr_epi16,
        _mm256_shuffle_epi8, _mm256_srli_epi16, _mm256_storeu_si256,
    };
    const _: () = assert!(
        LUT_BITS == 6 && SHIFT == 2,
        "the shifts below are for 6-bit bins"
    );
    let n = out.len();
    if n == 0 || x0 == 0 || 3 * (x0 + n + 1) > v.len() {
        return;
    }
    let bin = |l: u16, m: u16, r: u16| ((l + 2 * m + r + 8) >> 6) as u32;
    if n < 8 {
        for (k, o) in out.iter_mut().enumerate() {
            let b = 3 * (x0 + k);
            let c = |j: usize| bin(v[b + j - 3], v[b + j], v[b + j + 3]);
            *o = lut.classify_index(table_index(c(0), c(1), c(2)));
        }
        return;
    }
    // the bins of eight pixels: the low half holds bytes 0..16 (pixels
    // 0..4 at 0, 3, 6, 9), the high half bytes 8..24 (pixels 4..8 at 4, 7,
    // 10, 13)
    let order = _mm256_setr_epi8(
        2, 1, 0, -1, 5, 4, 3, -1, 8, 7, 6, -1, 11, 10, 9, -1, //
        6, 5, 4, -1, 9, 8, 7, -1, 12, 11, 10, -1, 15, 14, 13, -1,
    );
    let w8 = _mm256_setr_epi8(
        1, 64, 1, 0, 1, 64, 1, 0, 1, 64, 1, 0, 1, 64, 1, 0, //
        1, 64, 1, 0, 1, 64, 1, 0, 1, 64, 1, 0, 1, 64, 1, 0,
    );
    let w16 = _mm256_setr_epi16(
        1, 4096, 1, 4096, 1, 4096, 1, 4096, 1, 4096, 1, 4096, 1, 4096, 1, 4096,
    );
    let eight = _mm256_set1_epi16(8);
    // eight pixels from `w`, their 24 channels' sums and 3 either side
    let eight_px = |w: &[u16; 30], o: &mut [u8; 8]| {
        // SAFETY: the loads read sums 0..16, 16..24 (left), 3..19, 19..27
        // (middle) and 6..22, 22..30 (right) of the 30 in `w`
        let i = unsafe {
            let p = w.as_ptr();
            let wide = |k: usize| _mm256_loadu_si256(p.add(k) as *const __m256i);
            let narrow = |k: usize| {
                _mm256_set_m128i(
                    _mm_setzero_si128(),
                    _mm_loadu_si128(p.add(k) as *const __m128i),
                )
            };
            // sixteen channels, then eight
            let smooth = |l: __m256i, m: __m256i, r: __m256i| {
                let s = _mm256_add_epi16(_mm256_add_epi16(l, r), _mm256_add_epi16(m, m));
                _mm256_srli_epi16::<6>(_mm256_add_epi16(s, eight))
            };
            let lo = smooth(wide(0), wide(3), wide(6));
            let hi = smooth(narrow(16), narrow(19), narrow(22));
            // bytes: qwords (channels 0..8, 16..24, 8..16, none), put in
            // the order the shuffle wants: 0..16 low, 8..24 high
            let bins = _mm256_permute4x64_epi64::<0b01_10_10_00>(_mm256_packus_epi16(lo, hi));
            let s = _mm256_shuffle_epi8(bins, order);
            _mm256_madd_epi16(_mm256_maddubs_epi16(s, w8), w16)
        };
        let mut idx = [0u32; 8];
        // SAFETY: the store writes the 32 bytes of `idx`
        unsafe { _mm256_storeu_si256(idx.as_mut_ptr() as *mut __m256i, i) };
        for (o, &i) in o.iter_mut().zip(&idx) {
            *o = lut.classify_index(i);
        }
    };
    let sums = |at: usize, k: usize| -> &[u16] {
        let b = 3 * (x0 + at);
        &v[b - 3..b + 3 * k + 3]
    };
    if n < 16 {
        // two steps, overlapping
        eight_px(
            sums(0, 8).try_into().expect("30 sums"),
            (&mut out[..8]).try_into().expect("8 classes"),
        );
        eight_px(
            sums(n - 8, 8).try_into().expect("30 sums"),
            (&mut out[n - 8..n]).try_into().expect("8 classes"),
        );
        return;
    }
    // sixteen pixels a step, the last step overlapping the one before
    let mut x = 0;
    loop {
        let at = x.min(n - 16);
        let w: &[u16; 54] = sums(at, 16).try_into().expect("54 sums");
        let o: &mut [u8; 16] = (&mut out[at..at + 16]).try_into().expect("16 classes");
        let (o0, o1) = o.split_at_mut(8);
        eight_px(
            w[..30].try_into().expect("30 sums"),
            o0.try_into().expect("8 classes"),
        );
        eight_px(
            w[24..].try_into().expect("30 sums"),
            o1.try_into().expect("8 classes"),
        );
        if at == n - 16 {
            break;
        }
        x += 16;
    }
}

/// The coarse class masks (see [`ColourLut::classify_coarse`]) of the
/// colours at the start of each 6-byte step of `rgb` (a coarse cell's
/// sample), as many as `out` holds, in 256-bit vectors of six cells, two
/// a step (the last step overlapping the one before; fewer than six cells
/// one by one): each half of the vector holds three cells' bytes,
/// shuffled to `b, g, r, 0` and shifted to 5 bits, two multiply-adds give
/// `b + 32 g + 1024 r`, and the six indices are looked up straight from
/// the vector.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
#[allow(unsafe_code)]
pub unsafe fn classify_cells_avx2(rgb: &[u8], lut: &ColourLut, out: &mut [u8]) {
    use std::arch::x86_64::{
        __m128i, __m256i, _mm_loadu_si128, _mm256_and_si256, _mm256_madd_epi16,
        _mm256_maddubs_epi16, _mm256_set_m128i, _mm256_set1_epi8, _mm256_setr_epi8,
        _mm256_setr_epi16, _mm256_shuffle_epi8, _mm256_srli_epi16, _mm256_storeu_si256,
    };
    const STEP: usize = 6;
    let n = out.len().min(rgb.len() / STEP);
    if n < STEP {
        for (o, p) in out.iter_mut().zip(rgb.chunks_exact(STEP)) {
            *o = lut.classify_coarse(p[0], p[1], p[2]);
        }
        return;
    }
    // cells at bytes 0, 6 and 12 of each half (the high half loaded from
    // byte 18 on: cells 3, 4, 5)
    let order = _mm256_setr_epi8(
        2, 1, 0, -1, 8, 7, 6, -1, 14, 13, 12, -1, -1, -1, -1, -1, //
        2, 1, 0, -1, 8, 7, 6, -1, 14, 13, 12, -1, -1, -1, -1, -1,
    );
    let five = _mm256_set1_epi8(0x1f);
    let w8 = _mm256_setr_epi8(
        1, 32, 1, 0, 1, 32, 1, 0, 1, 32, 1, 0, 1, 32, 1, 0, //
        1, 32, 1, 0, 1, 32, 1, 0, 1, 32, 1, 0, 1, 32, 1, 0,
    );
    let w16 = _mm256_setr_epi16(
        1, 1024, 1, 1024, 1, 1024, 1, 1024, 1, 1024, 1, 1024, 1, 1024, 1, 1024,
    );
    // six cells from `p`, bytes 0..34 of their 36, to `o`
    let six = |p: &[u8; 34], o: &mut [u8; STEP]| {
        // SAFETY: the loads read bytes 0..16 and 18..34 of the 34-byte `p`
        let i = unsafe {
            let lo = _mm_loadu_si128(p.as_ptr() as *const __m128i);
            let hi = _mm_loadu_si128(p.as_ptr().add(18) as *const __m128i);
            let v = _mm256_shuffle_epi8(_mm256_set_m128i(hi, lo), order);
            // each byte's top five bits (the 16-bit shift moves the high
            // byte's low bits into the low byte's top, which the mask clears)
            let v = _mm256_and_si256(_mm256_srli_epi16::<3>(v), five);
            _mm256_madd_epi16(_mm256_maddubs_epi16(v, w8), w16)
        };
        let mut idx = [0u32; 8];
        // SAFETY: the store writes the 32 bytes of `idx`
        unsafe { _mm256_storeu_si256(idx.as_mut_ptr() as *mut __m256i, i) };
        for (o, &i) in o.iter_mut().zip(idx[..3].iter().chain(&idx[4..7])) {
            *o = lut.classify_coarse_index(i as u16);
        }
    };
    let cells =
        |at: usize| -> &[u8; 34] { rgb[STEP * at..STEP * at + 34].try_into().expect("34 bytes") };
    if n < 2 * STEP {
        // two steps, overlapping
        six(cells(0), (&mut out[..STEP]).try_into().expect("6 cells"));
        six(
            cells(n - STEP),
            (&mut out[n - STEP..n]).try_into().expect("6 cells"),
        );
        return;
    }
    // twelve cells a step (bytes 0..70 of their 72), the last step
    // overlapping the one before
    let mut x = 0;
    loop {
        let at = x.min(n - 2 * STEP);
        let p: &[u8; 70] = rgb[STEP * at..STEP * at + 70].try_into().expect("70 bytes");
        let o: &mut [u8; 2 * STEP] = (&mut out[at..at + 2 * STEP]).try_into().expect("12 cells");
        let (o0, o1) = o.split_at_mut(STEP);
        six(
            p[..34].try_into().expect("34 bytes"),
            o0.try_into().expect("6 cells"),
        );
        six(
            p[36..].try_into().expect("34 bytes"),
            o1.try_into().expect("6 cells"),
        );
        if at == n - 2 * STEP {
            break;
        }
        x += 2 * STEP;
    }
}

/// Coarse table indices (see [`ColourLut::classify_coarse`]) of the
/// colours at the start of each `stride`-byte step of `rgb`, as many as
/// `out` holds.
#[inline(always)]
pub fn coarse_index<const STRIDE: usize>(rgb: &[u8], out: &mut [u16]) {
    for (o, p) in out.iter_mut().zip(rgb.chunks_exact(STRIDE)) {
        *o = coarse_bin_index(p[0], p[1], p[2]);
    }
}
/// Bits a channel value is shifted right by to give its table bin.
pub const SHIFT: u32 = 8 - LUT_BITS;

/// The coarse table's length: an entry for every `u16` index, so that a
/// lookup needs neither a mask nor a bounds check (indices from
/// `1 << 15` on are never made, and never read into the cache).
const COARSE_LEN: usize = 1 << 16;
const COARSE_VOTES: u8 = 4;

/// The 5-bit table: a class is in a bin when at least `COARSE_VOTES` of
/// its eight 6-bit bins have it (a majority: about as strict as the full
/// table, without its finer edges).
fn coarse_table(table: &[u8; LUT_SIZE]) -> Box<[u8; COARSE_LEN]> {
    let mut out: Box<[u8; COARSE_LEN]> = vec![0u8; COARSE_LEN]
        .into_boxed_slice()
        .try_into()
        .expect("COARSE_LEN entries");
    const HALF: usize = BINS / 2;
    for cr in 0..HALF {
        for cg in 0..HALF {
            // the four rows of fine bins (2 cr + dr, 2 cg + dg, ..) that
            // this row of coarse bins covers, two fine bins per coarse one
            let rows = [(0, 0), (0, 1), (1, 0), (1, 1)].map(|(dr, dg)| {
                let at = bin_index(2 * cr + dr, 2 * cg + dg, 0);
                &table[at..at + BINS]
            });
            let mut mask = [0u8; HALF];
            for k in 0..ColourName::ALL.len() {
                for (cb, m) in mask.iter_mut().enumerate() {
                    let votes: u8 = rows
                        .iter()
                        .map(|r| ((r[2 * cb] >> k) & 1) + ((r[2 * cb + 1] >> k) & 1))
                        .sum();
                    *m |= ((votes >= COARSE_VOTES) as u8) << k;
                }
            }
            let at = (cr << 10) | (cg << 5);
            out[at..at + HALF].copy_from_slice(&mask);
        }
    }
    out
}

/// Bins a channel has.
const BINS: usize = 1 << LUT_BITS;

/// [`ColourLut::compensated`]'s correction of the bin centres: per channel
/// the corrected value of each bin's centre, and whether a channel alone
/// in its top bin stays at 255 (clipped in the reference too).
struct Correction {
    value: [[i32; BINS]; 3],
    keep_clipped: [bool; 3],
}

impl Correction {
    fn new(gains: [f64; 3]) -> Self {
        let half = (1u32 << SHIFT) / 2;
        let gains = gains.map(|g| if g.is_finite() && g > 0.0 { g } else { 1.0 });
        Correction {
            value: gains.map(|g| {
                std::array::from_fn(|i| {
                    let c = ((i as u32) << SHIFT) + half;
                    let c = c.min(255) as f64;
                    (c / g).round().clamp(0.0, 255.0) as i32
                })
            }),
            keep_clipped: gains.map(|g| g > 1.0),
        }
    }
}

/// One [`HsvRange`] as branch-free comparisons of the quotients whose
/// floors are H and S (see [`BinTests::classify_row`]): for an integer
/// bound `k`, `floor(x) >= k` is `x >= k` and `floor(x) <= k` is
/// `x < k + 1`.
#[derive(Clone, Copy)]
struct RangeTest {
    /// The hue range crosses 180 -> 0: `h >= lo || h <= hi`.
    wraps: bool,
    h_lo: f32,
    /// The upper bounds plus one.
    h_end: f32,
    s_lo: f32,
    s_end: f32,
    v_lo: f32,
    v_hi: f32,
}

impl RangeTest {
    fn new(r: &HsvRange) -> Self {
        let wraps = r.max[0] >= 180 || r.min[0] > r.max[0];
        let hi = if r.max[0] >= 180 {
            r.max[0] - 180
        } else {
            r.max[0]
        };
        RangeTest {
            wraps,
            h_lo: r.min[0] as f32,
            h_end: hi as f32 + 1.0,
            s_lo: r.min[1] as f32,
            s_end: r.max[1] as f32 + 1.0,
            v_lo: r.min[2] as f32,
            v_hi: r.max[2] as f32,
        }
    }

    /// [`HsvRange::contains`] of `(floor(h), floor(s), v)`, without
    /// branches.
    #[inline(always)]
    fn contains(&self, h: f32, s: f32, v: f32) -> bool {
        let (a, b) = (h >= self.h_lo, h < self.h_end);
        let hue = (a & b) | (self.wraps & (a | b));
        hue & (s >= self.s_lo) & (s < self.s_end) & (v >= self.v_lo) & (v <= self.v_hi)
    }
}

/// The tests of a table build: each colour's range, and the stricter
/// re-segmentation levels of the two marker colours.
struct BinTests {
    colours: [RangeTest; 5],
    markers: [(u8, [RangeTest; RESEG_LEVELS]); 2],
}

impl BinTests {
    fn new(ranges: &[HsvRange; 5]) -> Self {
        BinTests {
            colours: ranges.each_ref().map(RangeTest::new),
            markers: [ColourName::Pink, ColourName::Green].map(|c| {
                (
                    colour_bit(c),
                    reseg_levels(ranges[c as usize])
                        .each_ref()
                        .map(RangeTest::new),
                )
            }),
        }
    }

    /// [`BinTests::classify_row`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn classify_row_avx2(
        &self,
        corr: &Correction,
        ri: usize,
        gi: usize,
        table: &mut [u8; BINS],
        levels: &mut [u8; BINS],
    ) {
        self.classify_row(corr, ri, gi, table, levels)
    }

    /// The classes and marker levels of bins `(ri, gi, 0..BINS)`, each
    /// classified by its corrected centre colour. Every step is the same
    /// arithmetic for every bin of the row (vector code). H and S are
    /// left as the `f32` quotients whose floors [`rgb_to_hsv`] takes, and
    /// compared as such ([`RangeTest`]): a numerator below 2^24 over a
    /// divisor of at most 510 is at least 1/510 from an integer unless
    /// it is one, the rounding error below 2^-16, so each comparison with
    /// an integer bound is that of the exact quotient.
    #[inline(always)]
    fn classify_row(
        &self,
        corr: &Correction,
        ri: usize,
        gi: usize,
        table: &mut [u8; BINS],
        levels: &mut [u8; BINS],
    ) {
        let top = BINS - 1;
        // channels in their top bin; one alone there keeps 255 if its
        // gain brightens
        let (rt, gt) = ((ri == top) as u32, (gi == top) as u32);
        let value = |k: usize, i: usize, alone: bool| {
            if alone && corr.keep_clipped[k] {
                255
            } else {
                corr.value[k][i]
            }
        };
        let (mut r, mut g, mut b) = ([0i32; BINS], [0i32; BINS], [0i32; BINS]);
        for bi in 0..BINS {
            let bt = (bi == top) as u32;
            let alone = rt + gt + bt == 1;
            r[bi] = value(0, ri, alone & (rt == 1));
            g[bi] = value(1, gi, alone & (gt == 1));
            b[bi] = value(2, bi, alone & (bt == 1));
        }
        let (mut h, mut s, mut v) = ([0f32; BINS], [0f32; BINS], [0f32; BINS]);
        for bi in 0..BINS {
            let (r, g, b) = (r[bi], g[bi], b[bi]);
            let max = r.max(g).max(b);
            let d = max - r.min(g).min(b);
            // S = floor((255 d + floor(V / 2)) / V) (0 for black)
            s[bi] = (255 * d + (max >> 1)) as f32 / max.max(1) as f32;
            v[bi] = max as f32;
            // H = floor(n / den) mod 180 (0 for a grey, den = 0); the
            // quotient is below 180.5, and 180 - 180.5 is 0
            let (n, den) = hue_fraction(r as u8, g as u8, b as u8);
            let q = n as f32 / den.max(1) as f32;
            h[bi] = if q >= 180.0 { q - 180.0 } else { q };
        }
        for bi in 0..BINS {
            let (h, s, v) = (h[bi], s[bi], v[bi]);
            let mut mask = 0u8;
            for (t, c) in self.colours.iter().zip(ColourName::ALL) {
                mask |= colour_bit(c) * t.contains(h, s, v) as u8;
            }
            table[bi] = mask;
            // a level is inside its colour's range: only bins of the
            // colour can have one
            let mut lv = 0u8;
            for (j, (bit, tests)) in self.markers.iter().enumerate() {
                let of = (mask & bit != 0) as u8;
                for (k, t) in tests.iter().enumerate() {
                    lv |= (of & t.contains(h, s, v) as u8) << (4 * j + k);
                }
            }
            levels[bi] = lv;
        }
    }
}

/// RGB -> class mask (a bit per [`ColourName`], see [`colour_bit`]); the
/// thresholds may overlap (pink and red usually do), so a pixel can be in
/// several classes. 256 KiB, rebuilt whenever the thresholds change.
#[derive(Clone)]
pub struct ColourLut {
    table: Box<[u8; LUT_SIZE]>,
    /// 32 x 32 x 32 (32 KiB read, which stays in the first-level cache;
    /// the box is `COARSE_LEN` long): each bin has the classes of most of
    /// its 2 x 2 x 2 bins of `table`, for the coarse pass of coarse-to-fine
    /// segmentation.
    coarse: Box<[u8; COARSE_LEN]>,
    /// Per bin of `table`, the bins' stricter marker levels
    /// ([`reseg_levels`]) for re-segmenting merged dots: bit `k` level
    /// `k + 1` of pink, bit `4 + k` that of green. 256 KiB.
    levels: Box<[u8; LUT_SIZE]>,
    ranges: [HsvRange; 5],
}

/// Stricter thresholds a marker colour is tried at when its dots have
/// merged in a plate's window.
pub const RESEG_LEVELS: usize = 4;

/// The [`RESEG_LEVELS`] stricter ranges of a marker colour's `base`: level
/// `k` (1 to 4) raises its S and V minimums by `k` fifths and tenths of
/// their room below 255. Each level lies inside the one before it.
pub fn reseg_levels(base: HsvRange) -> [HsvRange; RESEG_LEVELS] {
    std::array::from_fn(|i| {
        let k = i as u16 + 1;
        let mut r = base;
        r.min[1] = r.min[1] + k * (255 - r.min[1].min(255)) / 5;
        r.min[2] = r.min[2] + k * (255 - r.min[2].min(255)) / 10;
        r
    })
}

impl std::fmt::Debug for ColourLut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ColourLut")
            .field("ranges", &self.ranges)
            .finish_non_exhaustive()
    }
}

impl ColourLut {
    /// Fill the table from the calibration's thresholds. Each bin is
    /// classified by its centre colour.
    pub fn new(cal: &Calibration) -> Self {
        Self::from_ranges(ColourName::ALL.map(|c| cal.colour(c)))
    }

    /// Fill the table from thresholds in [`ColourName::ALL`] order.
    pub fn from_ranges(ranges: [HsvRange; 5]) -> Self {
        Self::compensated(ranges, [1.0; 3])
    }

    /// A table for a frame whose light differs from the one the thresholds
    /// were set under by `gains` (per channel R, G, B: this frame's floor /
    /// the reference floor, see [`crate::adapt`]): each bin's centre is
    /// divided by the gains (a diagonal, von Kries, correction) and then
    /// classified with `ranges`. For a plain brightness change (equal gains)
    /// this is the same as scaling the V bounds by the gain, H and S being
    /// ratios. A channel in the top bin is taken as clipped at 255 when the
    /// frame is brighter: if it is the only such channel of the bin it stays
    /// at 255 (the reference had it clipped too: the red of the 2016 pink
    /// dots); two or three clipped channels are divided like the others (a
    /// white line must stay grey, not turn cyan). Gains of exactly 1 give
    /// the table of [`ColourLut::from_ranges`].
    pub fn compensated(ranges: [HsvRange; 5], gains: [f64; 3]) -> Self {
        Self::build(ranges, gains, true)
    }

    /// [`ColourLut::compensated`], its rows of bins classified as 256-bit
    /// vector code (AVX2) if `wide` and the CPU has it (the same tables
    /// either way).
    fn build(ranges: [HsvRange; 5], gains: [f64; 3], wide: bool) -> Self {
        let zeroed = || -> Box<[u8; LUT_SIZE]> {
            vec![0u8; LUT_SIZE]
                .into_boxed_slice()
                .try_into()
                .expect("LUT_SIZE entries")
        };
        let (mut table, mut level_table) = (zeroed(), zeroed());
        let corr = Correction::new(gains);
        let tests = BinTests::new(&ranges);
        #[cfg(target_arch = "x86_64")]
        let avx2 = wide && std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let _ = wide;
        for ri in 0..BINS {
            for gi in 0..BINS {
                let at = bin_index(ri, gi, 0);
                let (t, l) = (&mut table[at..at + BINS], &mut level_table[at..at + BINS]);
                let (t, l) = (
                    t.try_into().expect("a row of bins"),
                    l.try_into().expect("a row of bins"),
                );
                #[cfg(target_arch = "x86_64")]
                if avx2 {
                    // SAFETY: `avx2` is set only where the CPU has AVX2,
                    // checked at run time just above
                    #[allow(unsafe_code)]
                    unsafe {
                        tests.classify_row_avx2(&corr, ri, gi, t, l)
                    };
                    continue;
                }
                tests.classify_row(&corr, ri, gi, t, l);
            }
        }
        let coarse = coarse_table(&table);
        ColourLut {
            table,
            coarse,
            levels: level_table,
            ranges,
        }
    }

    /// The thresholds the table was built from, in [`ColourName::ALL`] order.
    pub fn ranges(&self) -> &[HsvRange; 5] {
        &self.ranges
    }

    /// Class mask of one pixel from the coarse (5 bits a channel) table:
    /// the classes of most colours of its 8 x 8 x 8 bin.
    #[inline(always)]
    pub fn classify_coarse(&self, r: u8, g: u8, b: u8) -> u8 {
        self.classify_coarse_index(coarse_bin_index(r, g, b))
    }

    /// Class mask of a colour given by its coarse table index (see
    /// [`coarse_index`]).
    #[inline(always)]
    pub fn classify_coarse_index(&self, i: u16) -> u8 {
        self.coarse[i as usize]
    }

    /// Class mask of a colour given by its table index (see
    /// [`bins_index`]).
    #[inline(always)]
    pub fn classify_index(&self, i: u32) -> u8 {
        self.table[i as usize & (LUT_SIZE - 1)]
    }

    /// The stricter marker levels of a colour given by its table bins
    /// (each channel's value `>> SHIFT`, below `1 << LUT_BITS`): bit `k`
    /// for pink's level `k + 1`, bit `4 + k` for green's
    /// ([`reseg_levels`]).
    #[inline(always)]
    pub fn levels_bins(&self, r: u8, g: u8, b: u8) -> u8 {
        self.levels[bin_index(r as usize, g as usize, b as usize)]
    }

    /// Class mask of one pixel.
    #[inline(always)]
    pub fn classify(&self, r: u8, g: u8, b: u8) -> u8 {
        let bin = |v: u8| (v >> SHIFT) as usize;
        self.table[bin_index(bin(r), bin(g), bin(b))]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table build as it was before it became vector code, bin by bin
    /// through [`rgb_to_hsv`] and [`HsvRange::contains`]: the oracle of
    /// `vector_table_build_is_the_bin_by_bin_one`. Classes, levels and the
    /// coarse table.
    fn build_bin_by_bin(ranges: [HsvRange; 5], gains: [f64; 3]) -> (Vec<u8>, Vec<u8>, Vec<u8>) {
        let (mut table, mut level_table) = (vec![0u8; LUT_SIZE], vec![0u8; LUT_SIZE]);
        let marker_levels = [ColourName::Pink, ColourName::Green].map(|c| {
            let i = ColourName::ALL.iter().position(|&a| a == c).unwrap_or(0);
            (colour_bit(c), reseg_levels(ranges[i]))
        });
        let half = (1u32 << SHIFT) / 2;
        let levels = 1usize << LUT_BITS;
        let top = levels - 1;
        let gains = gains.map(|g| if g.is_finite() && g > 0.0 { g } else { 1.0 });
        let corrected: [Vec<u8>; 3] = gains.map(|g| {
            (0..levels)
                .map(|i| {
                    let c = (((i as u32) << SHIFT) + half).min(255) as f64;
                    (c / g).round().clamp(0.0, 255.0) as u8
                })
                .collect()
        });
        let keep_clipped = gains.map(|g| g > 1.0);
        for ri in 0..levels {
            for gi in 0..levels {
                for bi in 0..levels {
                    let idx = [ri, gi, bi];
                    let clipped = idx.iter().filter(|&&i| i == top).count();
                    let [r, g, b] = [0, 1, 2].map(|k| {
                        if clipped == 1 && idx[k] == top && keep_clipped[k] {
                            255
                        } else {
                            corrected[k][idx[k]]
                        }
                    });
                    let [h, s, v] = rgb_to_hsv(r, g, b);
                    let mut mask = 0u8;
                    for (c, range) in ColourName::ALL.iter().zip(&ranges) {
                        if range.contains(h, s, v) {
                            mask |= colour_bit(*c);
                        }
                    }
                    let at = bin_index(ri, gi, bi);
                    table[at] = mask;
                    let mut lv = 0u8;
                    for (j, (bit, levels)) in marker_levels.iter().enumerate() {
                        if mask & bit != 0 {
                            for (k, l) in levels.iter().enumerate() {
                                lv |= (l.contains(h, s, v) as u8) << (4 * j + k);
                            }
                        }
                    }
                    level_table[at] = lv;
                }
            }
        }
        let mut counts = vec![[0u8; 5]; 1 << 15];
        for (at, &m) in table.iter().enumerate() {
            let bin = |k: u32| (at >> (k * LUT_BITS)) & (levels - 1);
            let c = &mut counts[((bin(2) >> 1) << 10) | ((bin(1) >> 1) << 5) | (bin(0) >> 1)];
            for (k, n) in c.iter_mut().enumerate() {
                *n += (m >> k) & 1;
            }
        }
        let mut coarse = vec![0u8; COARSE_LEN];
        for (o, c) in coarse.iter_mut().zip(&counts) {
            for (k, &n) in c.iter().enumerate() {
                *o |= ((n >= COARSE_VOTES) as u8) << k;
            }
        }
        (table, level_table, coarse)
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

    /// The default thresholds' table with its fine (or coarse) entries
    /// replaced by random bytes, so that any wrong index shows.
    fn random_entries(next: &mut impl FnMut() -> u64, coarse: bool) -> ColourLut {
        let mut lut = ColourLut::from_ranges(ColourName::ALL.map(Calibration::default_colour));
        let entries: &mut [u8] = if coarse {
            &mut lut.coarse[..]
        } else {
            &mut lut.table[..]
        };
        for t in entries.iter_mut() {
            *t = next() as u8;
        }
        lut
    }

    #[test]
    fn vector_table_build_is_the_bin_by_bin_one() {
        let mut bits = xorshift(0x2545_f491_4f6c_dd1d);
        let mut next = |n: u16| (bits() % n as u64) as u16;
        // random ranges: hues that wrap (min above max, or max past 180),
        // bounds at 0 and 255, empty ones
        let mut random = || -> [HsvRange; 5] {
            std::array::from_fn(|_| {
                let (h0, h1) = (next(181), next(240));
                let (s0, s1, v0, v1) = (next(256), next(256), next(256), next(256));
                HsvRange {
                    min: [h0, s0.min(s1), v0.min(v1)],
                    max: [h1, s0.max(s1), v0.max(v1)],
                }
            })
        };
        let defaults = ColourName::ALL.map(Calibration::default_colour);
        let whole = [HsvRange {
            min: [0, 0, 0],
            max: [180, 255, 255],
        }; 5];
        // hue bands from 0 (a hue of exactly 180 is 0), to 179, and one
        // through 180
        let band = |lo: u16, hi: u16| HsvRange {
            min: [lo, 40, 30],
            max: [hi, 255, 250],
        };
        let bands = [
            band(0, 12),
            band(13, 40),
            band(90, 130),
            band(140, 179),
            band(160, 200),
        ];
        let sets = [defaults, whole, bands, random(), random(), random()];
        let gains = [
            [1.0, 1.0, 1.0],
            [0.6, 0.65, 0.7],
            [1.3, 1.2, 1.35],
            [0.45, 1.1, 2.5],
            [0.0, f64::NAN, 1.0],
        ];
        for (i, ranges) in sets.into_iter().enumerate() {
            // every gain on the first three sets, one each on the others
            let gs = if i < 3 { &gains[..] } else { &gains[i - 1..i] };
            for &g in gs {
                let (table, levels, coarse) = build_bin_by_bin(ranges, g);
                for wide in [false, true] {
                    let lut = ColourLut::build(ranges, g, wide);
                    let first = |a: &[u8], b: &[u8]| a.iter().zip(b).position(|(p, q)| p != q);
                    assert_eq!(
                        first(&lut.table[..], &table),
                        None,
                        "classes {ranges:?} {g:?}"
                    );
                    assert_eq!(
                        first(&lut.levels[..], &levels),
                        None,
                        "levels {ranges:?} {g:?}"
                    );
                    assert_eq!(
                        first(&lut.coarse[..], &coarse),
                        None,
                        "coarse {ranges:?} {g:?}"
                    );
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn wide_coarse_classes_are_those_of_each_cell() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut next = xorshift(0x2545_f491_4f6c_dd1d);
        let lut = random_entries(&mut next, true);
        for n in 0..60usize {
            // bytes of every value, a few stray ones past the last cell,
            // and a class buffer as long as the cells or one shorter
            let rgb: Vec<u8> = (0..6 * n + (n % 6)).map(|_| next() as u8).collect();
            for m in [n, n.saturating_sub(1)] {
                let mut want: Vec<u8> = rgb
                    .chunks_exact(6)
                    .take(m)
                    .map(|p| lut.classify_coarse(p[0], p[1], p[2]))
                    .collect();
                want.push(7);
                let mut got = vec![7u8; m + 1];
                // SAFETY: AVX2 checked above
                #[allow(unsafe_code)]
                unsafe {
                    classify_cells_avx2(&rgb, &lut, &mut got[..m])
                };
                assert_eq!(got, want, "{n} cells, {m} classes");
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn wide_smoothed_classes_are_those_of_the_formula() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut next = xorshift(0x9e37_79b9_7f4a_7c15);
        let lut = random_entries(&mut next, false);
        for n in 0..80usize {
            // vertical sums of every value (up to 4 x 255), pixels from
            // x0 = 1 to 3 with both neighbours, and one or two pixels more
            // in the row; a class buffer as long as the pixels or shorter
            let x0 = 1 + (n % 3);
            let width = x0 + n + 1 + (n % 2);
            let v: Vec<u16> = (0..3 * width).map(|_| (next() % 1021) as u16).collect();
            for m in [n, n.saturating_sub(1)] {
                let bin = |i: usize| ((v[i - 3] + 2 * v[i] + v[i + 3] + 8) >> 6) as u32;
                let mut want: Vec<u8> = (x0..x0 + m)
                    .map(|p| {
                        lut.classify_index(table_index(bin(3 * p), bin(3 * p + 1), bin(3 * p + 2)))
                    })
                    .collect();
                want.push(7);
                let mut got = vec![7u8; m + 1];
                // SAFETY: AVX2 checked above
                #[allow(unsafe_code)]
                unsafe {
                    classify_smoothed_avx2(&v, x0, &lut, &mut got[..m])
                };
                assert_eq!(got, want, "{n} pixels from {x0}, {m} classes");
            }
        }
    }

    /// [`rgb_to_hsv`] as OpenCV's floating-point formula states it (the
    /// reference the integer version is tested against).
    fn rgb_to_hsv_float(r: u8, g: u8, b: u8) -> [u16; 3] {
        let (r, g, b) = (r as i32, g as i32, b as i32);
        let v = r.max(g).max(b);
        let min = r.min(g).min(b);
        let d = v - min;
        let s = if v == 0 { 0 } else { (255 * d + v / 2) / v };
        let h = if d == 0 {
            0.0
        } else if v == r {
            60.0 * (g - b) as f32 / d as f32
        } else if v == g {
            120.0 + 60.0 * (b - r) as f32 / d as f32
        } else {
            240.0 + 60.0 * (r - g) as f32 / d as f32
        };
        let h = if h < 0.0 { h + 360.0 } else { h };
        let h = ((h / 2.0).round() as u16) % 180;
        [h, s as u16, v as u16]
    }

    #[test]
    fn integer_hsv_equals_the_floating_point_formula_for_every_colour() {
        for r in 0..=255u8 {
            for g in 0..=255u8 {
                for b in 0..=255u8 {
                    assert_eq!(
                        rgb_to_hsv(r, g, b),
                        rgb_to_hsv_float(r, g, b),
                        "rgb {r} {g} {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn hsv_matches_opencv_reference_values() {
        // cv2.cvtColor(np.uint8([[[b, g, r]]]), cv2.COLOR_BGR2HSV)
        assert_eq!(rgb_to_hsv(255, 0, 0), [0, 255, 255]);
        assert_eq!(rgb_to_hsv(0, 255, 0), [60, 255, 255]);
        assert_eq!(rgb_to_hsv(0, 0, 255), [120, 255, 255]);
        assert_eq!(rgb_to_hsv(255, 255, 0), [30, 255, 255]);
        assert_eq!(rgb_to_hsv(0, 0, 0), [0, 0, 0]);
        assert_eq!(rgb_to_hsv(128, 128, 128), [0, 0, 128]);
        // pale blue centre dot of pitch1 (BGR 150,146,110)
        assert_eq!(rgb_to_hsv(110, 146, 150), [93, 68, 150]);
        // magenta-ish pink wraps near 180
        let [h, _, _] = rgb_to_hsv(255, 0, 10);
        assert_eq!(h, 179);
    }

    #[test]
    fn lut_agrees_with_thresholds_away_from_edges() {
        let cal = Calibration::default();
        let lut = ColourLut::new(&cal);
        assert_eq!(lut.classify(250, 10, 10), colour_bit(ColourName::Red));
        assert_eq!(lut.classify(230, 220, 30), colour_bit(ColourName::Yellow));
        assert_eq!(
            lut.classify(20, 60, 220),
            0,
            "hue 114 is outside blue 80..110"
        );
        assert_eq!(lut.classify(20, 150, 220), colour_bit(ColourName::Blue));
        assert_eq!(lut.classify(40, 220, 40), colour_bit(ColourName::Green));
        assert_eq!(lut.classify(120, 120, 120), 0);
        assert_eq!(lut.classify(0, 0, 0), 0);
    }

    #[test]
    fn lut_follows_new_thresholds() {
        let mut cal = Calibration::default();
        cal.colours.insert(
            ColourName::Blue,
            HsvRange {
                min: [100, 50, 50],
                max: [130, 255, 255],
            },
        );
        let lut = ColourLut::new(&cal);
        assert_eq!(lut.classify(20, 60, 220), colour_bit(ColourName::Blue));
    }

    #[test]
    fn level_bits_are_the_stricter_ranges_of_each_bin() {
        let cal = Calibration::default();
        let ranges = ColourName::ALL.map(|c| cal.colour(c));
        let lut = ColourLut::from_ranges(ranges);
        let half = 1u8 << (SHIFT - 1);
        let mut seen = [[0usize; RESEG_LEVELS]; 2];
        for (j, c) in [ColourName::Pink, ColourName::Green]
            .into_iter()
            .enumerate()
        {
            let levels = reseg_levels(cal.colour(c));
            for at in 0..LUT_SIZE {
                let bin = |k: u32| ((at >> (k * LUT_BITS)) & ((1 << LUT_BITS) - 1)) as u8;
                let (r, g, b) = (bin(2), bin(1), bin(0));
                let [h, s, v] = rgb_to_hsv(r << SHIFT | half, g << SHIFT | half, b << SHIFT | half);
                let lv = lut.levels_bins(r, g, b);
                for (k, l) in levels.iter().enumerate() {
                    let want = l.contains(h, s, v);
                    assert_eq!(lv >> (4 * j + k) & 1 == 1, want, "{c:?} level {k} bin {at}");
                    seen[j][k] += want as usize;
                }
            }
        }
        // every level is reached, and is smaller than the one before
        for s in seen {
            assert!(
                s[RESEG_LEVELS - 1] > 0 && s.windows(2).all(|w| w[0] > w[1]),
                "{s:?}"
            );
        }
        // a compensated table's levels lie inside its classes
        let dim = ColourLut::compensated(ranges, [0.6, 0.65, 0.7]);
        for at in 0..LUT_SIZE {
            let (m, lv) = (dim.table[at], dim.levels[at]);
            assert!(lv & 0x0f == 0 || m & colour_bit(ColourName::Pink) != 0);
            assert!(lv & 0xf0 == 0 || m & colour_bit(ColourName::Green) != 0);
        }
    }
}
