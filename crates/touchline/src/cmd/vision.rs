use std::process::ExitCode;

use clap::Subcommand;

#[derive(Subcommand)]
pub enum VisionCmd {
    /// Not implemented yet.
    Todo,
}

pub fn run(_cmd: VisionCmd) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`touchline vision` is not implemented yet")
}
