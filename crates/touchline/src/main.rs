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
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
