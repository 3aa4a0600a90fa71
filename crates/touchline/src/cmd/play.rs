use std::process::ExitCode;

use clap::Args;

#[derive(Args)]
pub struct PlayArgs {}

pub fn run(_args: PlayArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("this subcommand is not implemented yet")
}
