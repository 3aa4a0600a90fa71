use std::process::ExitCode;

use clap::Subcommand;

#[derive(Subcommand)]
pub enum CalibrateCmd {
    /// Not implemented yet.
    Todo,
}

pub fn run(_cmd: CalibrateCmd) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`touchline calibrate` is not implemented yet")
}
