//! `touchline match`: a simulated 2-a-side match, both teams driven by
//! Touchline through the whole chain (glue: arguments -> `runner::Match`).

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

#[derive(Args)]
pub struct MatchArgs {
    /// Seed of the match: the same seed plays the same match, bit for bit.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Match length, seconds of simulated time (two halves).
    #[arg(
        long,
        default_value_t = 180.0,
        value_name = "SECONDS",
        allow_negative_numbers = true
    )]
    pub duration: f64,
    /// Chance that a radio line (packet or ack) is lost, 0 <= P < 1.
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "P",
        allow_negative_numbers = true
    )]
    pub radio_loss: f64,
    /// Camera frames per simulated second (1 to 240).
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub fps: f64,
    /// Write a replay (JSON lines, one web::TickInfo per frame) for
    /// `touchline serve --replay FILE`.
    #[arg(long, value_name = "FILE")]
    pub replay: Option<PathBuf>,
    /// Print one JSON object instead of the text summary (no progress bar).
    #[arg(long)]
    pub json: bool,
}

/// The arguments, checked, as the runner's configuration.
pub fn config(args: &MatchArgs) -> anyhow::Result<runner::MatchConfig> {
    if !(args.duration.is_finite() && args.duration > 0.0) {
        anyhow::bail!(
            "--duration must be a positive number of seconds, got {}",
            args.duration
        );
    }
    if args.duration > 24.0 * 3600.0 {
        anyhow::bail!("--duration {} s is more than a day", args.duration);
    }
    if !(args.radio_loss.is_finite() && (0.0..1.0).contains(&args.radio_loss)) {
        anyhow::bail!(
            "--radio-loss must be at least 0 and less than 1, got {}",
            args.radio_loss
        );
    }
    let config = runner::MatchConfig {
        seed: args.seed,
        duration: Duration::from_secs_f64(args.duration),
        radio_loss: args.radio_loss,
        fps: args.fps,
        ..runner::MatchConfig::default()
    };
    config.validate()?;
    Ok(config)
}

pub fn run(args: MatchArgs) -> anyhow::Result<ExitCode> {
    let config = config(&args)?;
    let mut game = runner::Match::new(config.clone())?;
    let mut replay = match &args.replay {
        Some(path) => Some(
            runner::replay::ReplayWriter::create(path)
                .with_context(|| format!("cannot write the replay {}", path.display()))?,
        ),
        None => None,
    };
    let total_ms = config.duration.as_millis() as u64;
    let bar = if args.json || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(Some(total_ms), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:40} {msg} (eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    };
    let mut replay_error: Option<anyhow::Error> = None;
    while let Some(report) = game.step_frame() {
        if let (Some(w), None) = (replay.as_mut(), replay_error.as_ref()) {
            let tick = runner::tick::tick_info(&game, &report);
            if let Err(e) = w.write(&tick) {
                replay_error = Some(anyhow::Error::new(e).context("writing the replay"));
            }
        }
        if report.frame % 15 == 0 {
            let s = game.sim().score();
            bar.set_position(report.time.as_millis() as u64);
            bar.set_message(format!(
                "{:>5.1} s  yellow {} - {} blue",
                report.time.as_secs_f64(),
                s[0],
                s[1]
            ));
        }
    }
    bar.finish_and_clear();
    if let Some(e) = replay_error {
        return Err(e);
    }
    if let Some(w) = replay {
        let path = w.finish().context("finishing the replay")?;
        if !args.json {
            eprintln!("replay written to {}", path.display());
        }
    }
    let summary = game.summary();
    let mut out = std::io::stdout().lock();
    if args.json {
        let text = serde_json::to_string(&summary).context("encoding the summary")?;
        writeln!(out, "{text}")?;
    } else {
        write!(out, "{}", summary.to_text())?;
    }
    Ok(ExitCode::SUCCESS)
}
