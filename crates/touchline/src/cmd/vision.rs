//! `touchline vision detect`: robots and ball in image files, one JSON
//! object per image per line.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Subcommand};
use serde::Serialize;
use vision::{Calibration, Detector, RgbFrame};

#[derive(Subcommand)]
pub enum VisionCmd {
    /// Detect robots and ball in image files (PNG, JPEG). Prints one JSON
    /// object per image per line; an unreadable image (missing, truncated,
    /// corrupt) gives a line with an "error" field and exit code 1 after all
    /// images.
    Detect(DetectArgs),
}

#[derive(Args)]
pub struct DetectArgs {
    /// Calibration file (TOML). It must exist: an empty file means all the
    /// built-in defaults; `touchline calibrate colours` creates one.
    #[arg(long)]
    pub calibration: PathBuf,
    /// Images to process.
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
}

#[derive(Serialize)]
struct Robot {
    team: vision::Team,
    role: vision::Role,
    px: [f64; 2],
    heading_deg: f64,
    pitch_mm: [f64; 2],
    confidence: f64,
}

#[derive(Serialize)]
struct Ball {
    px: [f64; 2],
    pitch_mm: [f64; 2],
}

#[derive(Serialize)]
struct Line<'a> {
    image: &'a str,
    width: usize,
    height: usize,
    elapsed_us: u64,
    robots: Vec<Robot>,
    ball: Option<Ball>,
}

#[derive(Serialize)]
struct ErrorLine<'a> {
    image: &'a str,
    error: String,
}

fn round(v: f64, places: i32) -> f64 {
    let f = 10f64.powi(places);
    (v * f).round() / f
}

fn r2(p: [f64; 2], places: i32) -> [f64; 2] {
    [round(p[0], places), round(p[1], places)]
}

pub fn run(cmd: VisionCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        VisionCmd::Detect(a) => detect(a),
    }
}

fn detect(a: DetectArgs) -> anyhow::Result<ExitCode> {
    if !a.calibration.exists() {
        anyhow::bail!(
            "calibration file {} does not exist (an empty file gives the built-in defaults; \
             `touchline calibrate colours` creates one)",
            a.calibration.display()
        );
    }
    let cal = Calibration::load(&a.calibration)?;
    let mut detector = Detector::new(&cal).context("calibration unusable for detection")?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut failed = false;
    for path in &a.images {
        let name = path.to_string_lossy();
        let result = vision::load_rgb(path).and_then(|img| {
            let frame = RgbFrame::from_image(&img)?;
            // crop and pixel map are set up once per frame size, not timed
            detector.frame_geometry(frame.width(), frame.height())?;
            let t = Instant::now();
            let d = detector.detect(frame)?;
            let elapsed_us = t.elapsed().as_micros() as u64;
            Ok((img.width() as usize, img.height() as usize, elapsed_us, d))
        });
        let line = match result {
            Ok((width, height, elapsed_us, d)) => serde_json::to_string(&Line {
                image: &name,
                width,
                height,
                elapsed_us,
                robots: d
                    .robots
                    .iter()
                    .map(|r| Robot {
                        team: r.team,
                        role: r.role,
                        px: r2(r.px, 2),
                        heading_deg: round(r.heading_deg, 2) % 360.0,
                        pitch_mm: r2(r.pitch_mm, 1),
                        confidence: round(r.confidence, 3),
                    })
                    .collect(),
                ball: d.ball.map(|b| Ball {
                    px: r2(b.px, 2),
                    pitch_mm: r2(b.pitch_mm, 1),
                }),
            })?,
            Err(e) => {
                failed = true;
                serde_json::to_string(&ErrorLine {
                    image: &name,
                    error: e.to_string(),
                })?
            }
        };
        writeln!(out, "{line}")?;
    }
    out.flush()?;
    Ok(if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
