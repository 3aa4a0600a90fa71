use std::process::ExitCode;

use clap::Subcommand;

#[derive(Subcommand)]
pub enum RadioCmd {
    /// Not implemented yet.
    Todo,
}

pub fn run(_cmd: RadioCmd) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`touchline radio` is not implemented yet")
}
