use std::process::ExitCode;

use clap::Subcommand;

#[derive(Subcommand)]
pub enum FirmwareCmd {
    /// Not implemented yet.
    Todo,
}

pub fn run(_cmd: FirmwareCmd) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`touchline firmware` is not implemented yet")
}
