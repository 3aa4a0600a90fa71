use std::process::ExitCode;

use clap::Args;

#[derive(Args)]
pub struct ColoursArgs {}

pub fn run(_args: ColoursArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("this subcommand is not implemented yet")
}
