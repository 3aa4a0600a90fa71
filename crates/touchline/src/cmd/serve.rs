//! `touchline serve`: the web UI (live view / replay viewer, calibration
//! page). Glue only: arguments -> `web::App` + a `web::FrameSource`.

use std::io::Write;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

#[derive(Args)]
pub struct ServeArgs {
    /// Play a simulated match live in the browser (pause, step, speed).
    #[arg(long = "match", conflicts_with = "replay")]
    pub live_match: bool,
    /// Seed of the simulated match.
    #[arg(long, requires = "live_match")]
    pub seed: Option<u64>,
    /// Play back a replay file (from `touchline match --replay FILE`).
    #[arg(long, value_name = "FILE")]
    pub replay: Option<PathBuf>,
    /// Calibration file: read at start, written by the calibration page's
    /// "save" (atomically; the old file kept as FILE.bak).
    #[arg(long, value_name = "FILE", default_value = "calibration.toml")]
    pub calibration: PathBuf,
    /// TCP port (0: any free port; the address is printed).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Address to listen on. The default serves this machine only.
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub bind: IpAddr,
    /// A camera frame (PNG, JPEG) to calibrate on; without --match or
    /// --replay the live view shows it with vision's detections.
    #[arg(long, value_name = "FILE")]
    pub image: Option<PathBuf>,
}

pub fn run(args: ServeArgs) -> anyhow::Result<ExitCode> {
    // A simulated match sees through the simulator's camera: without a
    // calibration file yet, the page starts from that camera's calibration.
    let match_config = args.live_match.then(|| {
        let mut config = runner::MatchConfig::default();
        if let Some(seed) = args.seed {
            config.seed = seed;
        }
        config
    });
    let sim_camera = match &match_config {
        Some(config) => Some(sim::camera_calibration(&config.render).map_err(anyhow::Error::msg)?),
        None => None,
    };
    let replay = match &args.replay {
        Some(path) => Some(web::ReplaySource::open(path)?),
        None => None,
    };
    // The camera the frames were seen with (a sim match, or a replay's
    // calibration line) seeds the page when there is no calibration file yet.
    let camera = sim_camera.clone().or_else(|| {
        use web::FrameSource as _;
        replay.as_ref().and_then(|r| r.calibration())
    });
    let calibration = match camera {
        Some(cam) if !args.calibration.exists() => cam,
        _ => vision::Calibration::load_or_default(&args.calibration)?,
    };
    let app = web::App::new(args.calibration.clone(), calibration);
    let image = match &args.image {
        Some(path) => {
            let frame = web::Frame::load(path)?;
            app.set_calibration_frame(frame.clone(), format!("image {}", path.display()));
            Some((frame, path.display().to_string()))
        }
        None => None,
    };
    if let (Some(config), Some(camera)) = (match_config, sim_camera) {
        let live = runner::LiveMatch::spawn(config)?;
        app.play(Box::new(SimCamera { live, camera }));
    } else if let Some(replay) = replay {
        app.play(Box::new(replay));
    } else if let Some((frame, name)) = image {
        let cal = app.calibration_handle();
        app.play(Box::new(web::StillImageSource::new(frame, name, cal)));
    }
    let addr = SocketAddr::new(args.bind, args.port);
    app.serve(addr, |bound| {
        println!(
            "touchline: serving on http://{bound}/ (calibration page: http://{bound}/calibrate)"
        );
        let _ = std::io::stdout().flush();
    })
    .map_err(|e| serve_error(addr, e))?;
    Ok(ExitCode::SUCCESS)
}

/// What went wrong serving on `addr`, each part said once: a bind error
/// already names the address and the OS error.
pub(crate) fn serve_error(addr: SocketAddr, e: web::WebError) -> anyhow::Error {
    match e {
        web::WebError::Bind { .. } => anyhow::anyhow!("{e}"),
        e => anyhow::anyhow!("serving on {addr}: {e}"),
    }
}

/// A live simulated match, whose robots are projected to pixels with the
/// simulated camera's calibration (not the one edited on the page).
struct SimCamera {
    live: runner::LiveMatch,
    camera: vision::Calibration,
}

impl web::FrameSource for SimCamera {
    fn next_tick(&mut self) -> Result<Option<web::Tick>, web::SourceError> {
        self.live.next_tick()
    }
    fn capabilities(&self) -> web::Capabilities {
        self.live.capabilities()
    }
    fn frame_count(&self) -> Option<u64> {
        self.live.frame_count()
    }
    fn kind(&self) -> &'static str {
        self.live.kind()
    }
    fn name(&self) -> String {
        self.live.name()
    }
    fn calibration(&self) -> Option<vision::Calibration> {
        Some(self.camera.clone())
    }
}
