//! `touchline calibrate colours`: colour thresholds from clicks (spec 2.2).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use vision::RgbFrame;
use vision::calibration::write_atomic;
use vision::click::{
    Click, S_MARGIN, V_MARGIN, fit_clicks, set_colours_in_toml, set_lighting_in_toml,
};

#[derive(Args)]
pub struct ColoursArgs {
    /// Calibration file (TOML) to update; created if missing. Its other
    /// sections and keys are kept.
    #[arg(long)]
    pub calibration: PathBuf,
    /// The frame clicked on.
    #[arg(long)]
    pub image: PathBuf,
    /// COLOUR=X,Y (red, yellow, blue, pink, green; pixel x right, y down).
    /// Several clicks on one colour widen its range.
    #[arg(long = "click", required = true, value_parser = parse_click)]
    pub clicks: Vec<Click>,
}

fn parse_click(s: &str) -> Result<Click, String> {
    s.parse()
}

pub fn run(a: ColoursArgs) -> anyhow::Result<ExitCode> {
    let origin = a.calibration.display().to_string();
    let text = if a.calibration.exists() {
        std::fs::read_to_string(&a.calibration).with_context(|| format!("cannot read {origin}"))?
    } else {
        String::new()
    };
    let img = vision::load_rgb(&a.image)?;
    let frame = RgbFrame::from_image(&img)?;
    let fits = fit_clicks(&frame, &a.clicks).with_context(|| format!("{origin} left unchanged"))?;
    let out = set_colours_in_toml(&text, &fits, &origin)?;
    // the light the thresholds are for: the clicked frame's floor
    let cal = vision::Calibration::from_toml_str(&out, &origin)?;
    let floor = vision::adapt::floor_reference(&cal, frame)
        .with_context(|| format!("{origin} left unchanged"))?;
    let out = set_lighting_in_toml(&out, floor, &origin)?;
    write_atomic(&a.calibration, out.as_bytes(), false)
        .with_context(|| format!("cannot write {origin}"))?;
    for (c, f) in &fits {
        println!(
            "{}: min = {:?}, max = {:?} (from {} click(s), {} pixel(s); S min {:.0}%, V min {:.0}% of the dullest clicked)",
            c.name(),
            f.range.min,
            f.range.max,
            f.clicks,
            f.pixels,
            S_MARGIN * 100.0,
            V_MARGIN * 100.0
        );
    }
    println!(
        "lighting: floor_rgb = {floor:?} (the clicked frame's pitch floor; frames of other \
         brightness are compensated against it)"
    );
    println!("wrote {origin}");
    Ok(ExitCode::SUCCESS)
}
