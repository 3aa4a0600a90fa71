use std::process::ExitCode;

use clap::Subcommand;

#[derive(Subcommand)]
pub enum PacketCmd {
    /// Not implemented yet.
    Todo,
}

pub fn run(_cmd: PacketCmd) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`touchline packet` is not implemented yet")
}
