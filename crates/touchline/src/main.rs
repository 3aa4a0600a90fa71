//! `touchline`: the command line. Glue only: each subcommand parses its
//! arguments into a configuration and calls into the library crates.
//!
//! Each subcommand lives in its own module under `cmd/`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;

#[derive(Parser)]
#[command(name = "touchline", version, about = "Touchline: robot-football control system", long_about = None)]
struct Cli {
    /// Log filter (tracing env-filter syntax), e.g. "info" or "comms=debug".
    #[arg(long, global = true, default_value = "warn", env = "TOUCHLINE_LOG")]
    log: String,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Radio packets: checksum, encode, ack, decode.
    #[command(subcommand)]
    Packet(cmd::packet::PacketCmd),
    /// High-level bytecode: assemble and disassemble programs.
    #[command(subcommand)]
    Bytecode(cmd::bytecode::BytecodeCmd),
    /// Run the firmware core on a host model robot.
    #[command(subcommand)]
    Firmware(cmd::firmware::FirmwareCmd),
    /// Vision: detect robots and ball in frames.
    #[command(subcommand)]
    Vision(cmd::vision::VisionCmd),
    /// Calibration: colours (clicks) and camera (chessboards).
    #[command(subcommand)]
    Calibrate(cmd::calibrate::CalibrateCmd),
    /// Simulator tools: render frames with ground truth.
    #[command(subcommand)]
    Sim(cmd::sim::SimCmd),
    /// The radio stick: set-up, send, listen.
    #[command(subcommand)]
    Radio(cmd::radio::RadioCmd),
    /// Play a simulated 2-a-side match (the main job).
    Match(cmd::match_cmd::MatchArgs),
    /// Play on a real pitch: camera in, radio out.
    Play(cmd::play::PlayArgs),
    /// Serve the web UI (live view, replay viewer, calibration page).
    Serve(cmd::serve::ServeArgs),
    /// Measure the pipeline's stages on this machine.
    Bench(cmd::bench::BenchArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let filter = tracing_subscriber::EnvFilter::try_new(&cli.log)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let result = match cli.command {
        Command::Packet(c) => cmd::packet::run(c),
        Command::Bytecode(c) => cmd::bytecode::run(c),
        Command::Firmware(c) => cmd::firmware::run(c),
        Command::Vision(c) => cmd::vision::run(c),
        Command::Calibrate(c) => cmd::calibrate::run(c),
        Command::Sim(c) => cmd::sim::run(c),
        Command::Radio(c) => cmd::radio::run(c),
        Command::Match(a) => cmd::match_cmd::run(a),
        Command::Play(a) => cmd::play::run(a),
        Command::Serve(a) => cmd::serve::run(a),
        Command::Bench(a) => cmd::bench::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_text(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": ", as `{:#}` prints them, but
/// without a cause whose text is already in the message: many error types
/// print their source in their own message and also return it from
/// `source()`, which `{:#}` prints twice ("cannot read X: No such file or
/// directory (os error 2): No such file or directory (os error 2)").
fn error_text(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let s = cause.to_string();
        if s.is_empty() || text.contains(&s) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&s);
    }
    text
}

#[cfg(test)]
mod tests {
    use super::error_text;
    use anyhow::Context;

    /// An error that prints its source and also returns it.
    #[derive(Debug)]
    struct Read {
        path: String,
        source: std::io::Error,
    }

    impl std::fmt::Display for Read {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "cannot read {}: {}", self.path, self.source)
        }
    }

    impl std::error::Error for Read {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.source)
        }
    }

    fn not_found() -> std::io::Error {
        std::io::Error::from(std::io::ErrorKind::NotFound)
    }

    #[test]
    fn each_cause_is_printed_once() {
        let os = not_found().to_string();
        let e = anyhow::Error::new(Read {
            path: "x.toml".into(),
            source: not_found(),
        });
        assert_eq!(format!("{e:#}"), format!("cannot read x.toml: {os}: {os}"));
        assert_eq!(error_text(&e), format!("cannot read x.toml: {os}"));
        let e = e.context("calibration");
        assert_eq!(
            error_text(&e),
            format!("calibration: cannot read x.toml: {os}")
        );
        // causes that add something are all kept, in order
        let e: anyhow::Error = Err::<(), _>(not_found())
            .context("opening a")
            .context("loading b")
            .unwrap_err();
        assert_eq!(error_text(&e), format!("loading b: opening a: {os}"));
    }
}
