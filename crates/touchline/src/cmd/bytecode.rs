use std::process::ExitCode;

use clap::Subcommand;

#[derive(Subcommand)]
pub enum BytecodeCmd {
    /// Not implemented yet.
    Todo,
}

pub fn run(_cmd: BytecodeCmd) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`touchline bytecode` is not implemented yet")
}
