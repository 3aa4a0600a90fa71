//! `touchline bench`: time the loop's stages on this machine (glue:
//! arguments -> `runner::bench`).

use std::io::Write;
use std::process::ExitCode;

use clap::Args;

#[derive(Args)]
pub struct BenchArgs {
    /// Frames of a simulated match to time (30 per simulated second).
    #[arg(long, default_value_t = 900)]
    pub frames: u64,
    /// Seed of the match.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let report = runner::bench::run(args.frames, args.seed)?;
    let mut out = std::io::stdout().lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        write!(out, "{}", report.to_text())?;
    }
    Ok(ExitCode::SUCCESS)
}
