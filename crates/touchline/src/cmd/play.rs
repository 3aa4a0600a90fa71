//! `touchline play`: one team on a real pitch. Camera frames (ffmpeg pipe
//! or image files) -> vision -> world -> planners -> comms manager ->
//! serial radio stick. This module is the real-time loop (the only place
//! that reads the clock); the loop's parts are `runner::pitch`.

use std::io::Write;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{RecvTimeoutError, TrySendError, sync_channel};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::{Args, ValueEnum};
use comms::{Clock, CommsConfig, SerialConfig, SerialLink, StickConfig, setup_stick};

use super::radio::on_port;

#[derive(Clone, Copy, ValueEnum)]
pub enum TeamArg {
    Yellow,
    Blue,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SideArg {
    Left,
    Right,
}

#[derive(Args)]
pub struct PlayArgs {
    /// Frames: a V4L2 camera (/dev/video0) or a video file, read through
    /// ffmpeg (which must be installed; TOUCHLINE_FFMPEG=PROGRAM runs
    /// another one); or a directory of PNG/JPEG files, a pattern like
    /// 'frames/*.png', or one image file.
    #[arg(long, value_name = "DEVICE_OR_FILE")]
    pub camera: String,
    /// Serial port of the radio stick, e.g. /dev/ttyACM0.
    #[arg(long, value_name = "PORT")]
    pub radio: String,
    /// Our team's plate colour.
    #[arg(long, value_enum)]
    pub team: TeamArg,
    /// The goal we defend (default: yellow left, blue right).
    #[arg(long, value_enum)]
    pub defend: Option<SideArg>,
    /// Calibration file (colours, camera, pitch), e.g. from `touchline
    /// calibrate` or the web UI.
    #[arg(long, value_name = "FILE")]
    pub calibration: PathBuf,
    /// Set the radio stick up first on this channel (AT commands, as
    /// `touchline radio setup`); without it the stick must already be set up.
    #[arg(long, value_name = "N")]
    pub stick_channel: Option<u8>,
    /// Frames per second for image files (a camera or video sets its own pace).
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub fps: f64,
    /// Stop after this many seconds (default: when the input ends).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Also serve the web UI (as `touchline serve`): its live view shows
    /// this loop's frames, detections, robots and decisions; the
    /// calibration page edits --calibration. The server runs on its own
    /// thread; ticks the page is too slow for are dropped. Ctrl-C stops.
    #[arg(long)]
    pub serve: bool,
    /// Web UI TCP port (0: any free port; the address is printed).
    #[arg(long, default_value_t = 8080, requires = "serve")]
    pub port: u16,
    /// Web UI address to listen on. The default serves this machine only.
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST), requires = "serve")]
    pub bind: IpAddr,
}

struct WallClock(Instant);

impl Clock for WallClock {
    fn now(&mut self) -> Duration {
        self.0.elapsed()
    }
    fn sleep(&mut self, d: Duration) {
        std::thread::sleep(d);
    }
}

/// Ticks buffered for the web UI; more are dropped, never waited for.
const FEED_CAPACITY: usize = 2;

/// Start the web UI on its own thread, playing a live feed; returns once it
/// listens (or failed to). `stop` is set when the server ends on Ctrl-C.
fn start_server(
    args: &PlayArgs,
    calibration: &vision::Calibration,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<web::LiveFeed> {
    let app = web::App::new(args.calibration.clone(), calibration.clone());
    let (feed, source) = web::live_feed(FEED_CAPACITY, format!("pitch: {}", args.camera));
    app.play(Box::new(source));
    let addr = SocketAddr::new(args.bind, args.port);
    let (tx, rx) = std::sync::mpsc::channel::<Result<SocketAddr, String>>();
    let failed = tx.clone();
    std::thread::Builder::new()
        .name("web".into())
        .spawn(move || {
            match app.serve(addr, move |bound| {
                let _ = tx.send(Ok(bound));
            }) {
                // Ctrl-C: the server has taken the signal; end the loop.
                Ok(()) => stop.store(true, Ordering::SeqCst),
                Err(e) => {
                    let e = super::serve::serve_error(addr, e);
                    if failed.send(Err(e.to_string())).is_err() {
                        eprintln!("touchline: web UI stopped: {e}");
                    }
                }
            }
        })
        .context("cannot start the web UI thread")?;
    match rx.recv_timeout(Duration::from_secs(10)) {
        Ok(Ok(bound)) => {
            println!(
                "touchline: serving on http://{bound}/ (calibration page: http://{bound}/calibrate)"
            );
            let _ = std::io::stdout().flush();
            Ok(feed)
        }
        Ok(Err(e)) => anyhow::bail!("{e}"),
        Err(_) => anyhow::bail!("serving on {addr}: the web UI did not start"),
    }
}

/// How often the loop wakes up to poll the radio and run due planners.
const TICK: Duration = Duration::from_millis(2);

pub fn run(args: PlayArgs) -> anyhow::Result<ExitCode> {
    if !(args.fps.is_finite() && (1.0..=240.0).contains(&args.fps)) {
        anyhow::bail!("--fps must be 1 to 240, got {}", args.fps);
    }
    let limit = match args.duration {
        Some(d) if !(d.is_finite() && d > 0.0) => {
            anyhow::bail!("--duration must be a positive number of seconds, got {d}")
        }
        Some(d) => Some(Duration::from_secs_f64(d)),
        None => None,
    };
    // its errors name the file
    let calibration = vision::Calibration::load(&args.calibration)?;
    let team = match args.team {
        TeamArg::Yellow => vision::Team::Yellow,
        TeamArg::Blue => vision::Team::Blue,
    };
    let side = match (args.defend, team) {
        (Some(SideArg::Left), _) | (None, vision::Team::Yellow) => world::Side::Left,
        (Some(SideArg::Right), _) | (None, vision::Team::Blue) => world::Side::Right,
    };
    let size = [calibration.camera.width, calibration.camera.height];
    let mut input = runner::pitch::FrameInput::open(&args.camera, size)?;

    let mut clock = WallClock(Instant::now());
    let mut link =
        SerialLink::open(SerialConfig::new(args.radio.clone()), clock.now()).map_err(|e| {
            let on = on_port(&args.radio, &e);
            anyhow::Error::new(e).context(format!("cannot use the radio stick{on}"))
        })?;
    if let Some(channel) = args.stick_channel {
        let config = StickConfig::new(channel);
        config.validate()?;
        setup_stick(&mut link, config, &mut clock, Duration::from_millis(2)).map_err(|e| {
            let on = on_port(&args.radio, &e);
            anyhow::Error::new(e).context(format!("set-up of the radio stick{on} failed"))
        })?;
        eprintln!("radio stick on {} set up on channel {channel}", args.radio);
    }
    // A new sequence number range per run: the robots drop a repeat of the
    // last number they executed, and they may still remember the last run's.
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let team_config = runner::TeamConfig {
        comms: CommsConfig {
            first_sequence: (wall.as_millis() % 60_000) as u16 + 1,
            seed: wall.as_nanos() as u64,
            ..CommsConfig::default()
        },
        ..runner::TeamConfig::default()
    };
    let mut pitch =
        runner::pitch::PitchController::new(&calibration, team, side, link, team_config)?;
    let stop = Arc::new(AtomicBool::new(false));
    let feed = if args.serve {
        Some(start_server(&args, &calibration, stop.clone())?)
    } else {
        None
    };

    // Frames arrive on their own thread (reading a camera blocks); the
    // loop keeps only the newest if it falls behind.
    let (tx, rx) = sync_channel::<Result<(Vec<u8>, [u32; 2]), String>>(1);
    let paced = input.remaining().is_some();
    let period = Duration::from_secs_f64(1.0 / args.fps);
    let reader = std::thread::spawn(move || {
        let start = Instant::now();
        let mut n: u32 = 0;
        loop {
            if paced {
                let due = period * n;
                let now = start.elapsed();
                if due > now {
                    std::thread::sleep(due - now);
                }
            }
            let mut rgb = Vec::new();
            let item = match input.next_frame(&mut rgb) {
                Ok(Some(s)) => Ok((rgb, s)),
                Ok(None) => return,
                Err(e) => Err(e.to_string()),
            };
            let failed = item.is_err();
            match tx.try_send(item) {
                Ok(()) | Err(TrySendError::Full(_)) => {}
                Err(TrySendError::Disconnected(_)) => return,
            }
            if failed {
                return;
            }
            n += 1;
        }
    });

    let started = clock.now();
    let mut ended = false;
    while !ended {
        let now = clock.now();
        if limit.is_some_and(|l| now - started >= l) || stop.load(Ordering::SeqCst) {
            break;
        }
        let mut seen = None;
        match rx.recv_timeout(TICK) {
            Ok(Ok((rgb, size))) => {
                pitch.on_frame(size, &rgb, clock.now());
                seen = Some((rgb, size));
            }
            Ok(Err(e)) => anyhow::bail!("camera {}: {e}", args.camera),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => ended = true,
        }
        let now = clock.now();
        pitch.poll(now);
        pitch.plan(now);
        // The web UI gets the frame with this loop's decisions on it; a
        // full feed drops it (push never blocks).
        if let (Some(feed), Some((rgb, size))) = (&feed, seen) {
            if let Some(info) = pitch.tick_info() {
                let frame = web::Frame::new(size[0], size[1], rgb).ok();
                feed.push(web::Tick { info, frame });
            }
        }
    }
    drop(feed);
    // Give the last programs a moment to be acked.
    let until = clock.now() + Duration::from_millis(300);
    while clock.now() < until {
        pitch.poll(clock.now());
        std::thread::sleep(TICK);
    }
    drop(rx);
    let _ = reader.join();
    eprint!("{}", pitch.report());
    Ok(ExitCode::SUCCESS)
}
