//! Crop and enlarge part of a PNG (for looking at plates):
//! `cargo run -p sim --example crop -- IN.png X Y W H SCALE OUT.png`.
fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 8 {
        eprintln!("usage: crop IN X Y W H SCALE OUT");
        std::process::exit(2);
    }
    let n = |i: usize| a[i].parse::<u32>().expect("number");
    let img = image::open(&a[1]).expect("image").to_rgb8();
    let (x, y, w, h, s) = (n(2), n(3), n(4), n(5), n(6));
    let mut out = image::RgbImage::new(w * s, h * s);
    for (ox, oy, p) in out.enumerate_pixels_mut() {
        let (sx, sy) = (
            (x + ox / s).min(img.width() - 1),
            (y + oy / s).min(img.height() - 1),
        );
        *p = *img.get_pixel(sx, sy);
    }
    out.save(&a[7]).expect("save");
}
