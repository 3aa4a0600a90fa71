use std::process::ExitCode;

use clap::Subcommand;

#[derive(Subcommand)]
pub enum CalibrateCmd {
    /// Set colour thresholds from clicks on an image (spec 2.2).
    Colours(super::calibrate_colours::ColoursArgs),
    /// Fit the lens model from chessboard images.
    Camera(super::calibrate_camera::CameraArgs),
}

pub fn run(cmd: CalibrateCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        CalibrateCmd::Colours(a) => super::calibrate_colours::run(a),
        CalibrateCmd::Camera(a) => super::calibrate_camera::run(a),
    }
}
