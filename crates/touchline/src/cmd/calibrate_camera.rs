use std::process::ExitCode;

use clap::Args;

#[derive(Args)]
pub struct CameraArgs {}

pub fn run(_args: CameraArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("this subcommand is not implemented yet")
}
