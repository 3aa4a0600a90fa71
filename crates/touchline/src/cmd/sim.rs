use std::process::ExitCode;

use clap::Subcommand;

#[derive(Subcommand)]
pub enum SimCmd {
    /// Not implemented yet.
    Todo,
}

pub fn run(_cmd: SimCmd) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`touchline sim` is not implemented yet")
}
