//! `touchline sim render`: random legal scenes rendered by the simulator's
//! camera, with ground truth and the matching calibration, for testing
//! vision.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Subcommand};

#[derive(Subcommand)]
pub enum SimCmd {
    /// Render K random legal scenes (0-4 robots, maybe a ball) as PNG frames
    /// into DIR, with DIR/truth.json (ground truth, one object per frame, in
    /// the terms of `touchline vision detect`) and DIR/calibration.toml (the
    /// simulated camera's calibration, colour thresholds fitted to the
    /// renderer's palette).
    Render(RenderArgs),
}

#[derive(Args)]
pub struct RenderArgs {
    /// Seed of the scenes, carpet and noise: the same seed writes the same files.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of frames, 1..=100000.
    #[arg(long)]
    pub frames: usize,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Frame width, px (64..=4096).
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    /// Frame height, px (48..=4096).
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Gaussian noise standard deviation, 8-bit levels (0 = none).
    #[arg(long, default_value_t = 4.0, allow_negative_numbers = true)]
    pub noise: f32,
    /// Brightness factor (0.55 = -45%, 1.35 = +35%).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub brightness: f32,
    /// Colour cast: per-channel gains R,G,B, e.g. 1.1,1.0,0.9.
    #[arg(long, value_parser = parse_cast, default_value = "1,1,1")]
    pub cast: [f32; 3],
}

fn parse_cast(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("expected three gains R,G,B, got {s:?}"));
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .trim()
            .parse::<f32>()
            .map_err(|e| format!("{p:?} is not a number: {e}"))?;
    }
    Ok(out)
}

pub fn run(cmd: SimCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        SimCmd::Render(a) => render(a),
    }
}

fn render(a: RenderArgs) -> anyhow::Result<ExitCode> {
    let params = sim::RenderParams {
        width: a.width,
        height: a.height,
        noise_sigma: a.noise,
        brightness: a.brightness,
        colour_cast: a.cast,
        ..sim::RenderParams::default()
    };
    let s = sim::dataset::write_frames(&a.out, a.seed, a.frames, params)?;
    println!(
        "wrote {} frames ({} robots, {} balls), truth.json and calibration.toml to {}",
        s.frames,
        s.robots,
        s.balls,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
