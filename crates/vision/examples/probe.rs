//! Print the HSV of the 3x3 pixels around points of a frame (a calibration
//! aid): `cargo run -p vision --example probe -- IMAGE X,Y [X,Y ...]`.
use vision::colour::rgb_to_hsv;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: probe IMAGE X,Y [X,Y ...]");
        std::process::exit(2);
    };
    let img = match vision::load_rgb(std::path::Path::new(path)) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    for a in &args[1..] {
        let Some((x, y)) = a.split_once(',') else {
            continue;
        };
        let (Ok(x), Ok(y)) = (x.parse::<f64>(), y.parse::<f64>()) else {
            continue;
        };
        let (x, y) = (x.round() as i64, y.round() as i64);
        print!("{x},{y}:");
        for dy in -1..=1 {
            for dx in -1..=1 {
                let (px, py) = (x + dx, y + dy);
                if px < 0 || py < 0 || px >= img.width() as i64 || py >= img.height() as i64 {
                    continue;
                }
                let p = img.get_pixel(px as u32, py as u32).0;
                let [h, s, v] = rgb_to_hsv(p[0], p[1], p[2]);
                print!(" {h}/{s}/{v}");
            }
        }
        println!();
    }
}
