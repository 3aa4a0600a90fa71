//! The loop on a real pitch: camera frames in, radio programs out, for one
//! team. The same [`TeamController`] as in simulation; only the ends
//! differ (frames from [`FrameInput`], the link a `comms::SerialLink`).
//!
//! Time is an input here too: the binary's real-time loop passes the time
//! since it started.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use comms::Link;
use vision::{Calibration, Detections, Detector, Geometry, Team};
use world::Side;

use crate::RunnerError;
use crate::stats::median;
use crate::team::{TeamConfig, TeamController};

/// Image files the camera input accepts (by extension).
pub const IMAGE_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

fn is_image(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// `*` matches any run of characters, `?` one character.
fn wildcard(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    let (mut pi, mut ni, mut star, mut mark) = (0, 0, None, 0);
    while ni < n.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == n[ni]) {
            pi += 1;
            ni += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some(pi);
            mark = ni;
            pi += 1;
        } else if let Some(s) = star {
            pi = s + 1;
            mark += 1;
            ni = mark;
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|c| *c == '*')
}

/// The environment variable naming the ffmpeg program to run (default:
/// `ffmpeg` on the PATH).
pub const FFMPEG_ENV: &str = "TOUCHLINE_FFMPEG";

/// Where frames come from.
pub enum FrameInput {
    /// Image files, in name order.
    Images { paths: Vec<PathBuf>, next: usize },
    /// Raw RGB frames from `ffmpeg -i INPUT -f rawvideo -pix_fmt rgb24 -`,
    /// scaled to the calibration's camera size (`-re` for a video file:
    /// at its own frame rate).
    Ffmpeg {
        child: Child,
        out: ChildStdout,
        width: u32,
        height: u32,
        input: String,
    },
}

impl FrameInput {
    /// `spec`: a directory of images, a file pattern with `*` (e.g.
    /// `frames/*.png`), one image file, a V4L2 device (`/dev/video0`) or a
    /// video file. Devices and videos are read through ffmpeg, scaled to
    /// `size` (the calibration's camera size).
    pub fn open(spec: &str, size: [u32; 2]) -> Result<Self, RunnerError> {
        let path = Path::new(spec);
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.contains('*') || name.contains('?') {
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            };
            let paths = list_dir(&dir, |n| wildcard(name, n))?;
            if paths.is_empty() {
                return Err(RunnerError::Io(format!("no files match {spec}")));
            }
            return Ok(FrameInput::Images { paths, next: 0 });
        }
        if path.is_dir() {
            let paths = list_dir(path, |n| is_image(Path::new(n)))?;
            if paths.is_empty() {
                return Err(RunnerError::Io(format!(
                    "no image files ({}) in the directory {spec}",
                    IMAGE_EXTENSIONS.join(", ")
                )));
            }
            return Ok(FrameInput::Images { paths, next: 0 });
        }
        if !path.exists() {
            return Err(RunnerError::Io(format!(
                "camera {spec}: no such file, directory or device"
            )));
        }
        if is_image(path) {
            return Ok(FrameInput::Images {
                paths: vec![path.to_path_buf()],
                next: 0,
            });
        }
        Self::ffmpeg(spec, size)
    }

    fn ffmpeg(input: &str, size: [u32; 2]) -> Result<Self, RunnerError> {
        // `TOUCHLINE_FFMPEG` names another ffmpeg (not on the PATH, or a
        // wrapper)
        let program = std::env::var_os(FFMPEG_ENV)
            .filter(|p| !p.is_empty())
            .unwrap_or_else(|| "ffmpeg".into());
        let mut cmd = Command::new(&program);
        cmd.args(["-hide_banner", "-loglevel", "error", "-nostdin"]);
        if input.starts_with("/dev/video") {
            cmd.args(["-f", "v4l2"]);
        } else {
            // a recorded video plays at its own frame rate, as a camera
            // would deliver it (not as fast as it decodes)
            cmd.arg("-re");
        }
        cmd.args(["-i", input, "-f", "rawvideo", "-pix_fmt", "rgb24"])
            .args(["-s", &format!("{}x{}", size[0], size[1]), "-"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        let mut child = cmd.spawn().map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound && program == "ffmpeg" {
                RunnerError::Io(format!(
                    "camera {input}: reading video files and cameras needs ffmpeg on the PATH, \
                     which was not found (install it, e.g. `apt install ffmpeg`), or pass a \
                     directory of image files"
                ))
            } else {
                RunnerError::Io(format!(
                    "camera {input}: cannot start {}: {e}",
                    program.to_string_lossy()
                ))
            }
        })?;
        let out = child
            .stdout
            .take()
            .ok_or_else(|| RunnerError::Io("ffmpeg has no stdout".into()))?;
        Ok(FrameInput::Ffmpeg {
            child,
            out,
            width: size[0],
            height: size[1],
            input: input.to_string(),
        })
    }

    /// The next frame into `rgb`; its size, or `None` at the end of the
    /// input.
    pub fn next_frame(&mut self, rgb: &mut Vec<u8>) -> Result<Option<[u32; 2]>, RunnerError> {
        match self {
            FrameInput::Images { paths, next } => {
                let Some(p) = paths.get(*next) else {
                    return Ok(None);
                };
                *next += 1;
                let img = vision::load_rgb(p).map_err(|e| RunnerError::Io(e.to_string()))?;
                let (w, h) = img.dimensions();
                rgb.clear();
                rgb.extend_from_slice(img.as_raw());
                Ok(Some([w, h]))
            }
            FrameInput::Ffmpeg {
                out,
                width,
                height,
                input,
                ..
            } => {
                let n = *width as usize * *height as usize * 3;
                rgb.resize(n, 0);
                let mut got = 0;
                while got < n {
                    match out.read(&mut rgb[got..]) {
                        Ok(0) => break,
                        Ok(k) => got += k,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                        Err(e) => {
                            return Err(RunnerError::Io(format!("camera {input}: {e}")));
                        }
                    }
                }
                if got == 0 {
                    return Ok(None);
                }
                if got < n {
                    return Err(RunnerError::Io(format!(
                        "camera {input}: ffmpeg stopped in the middle of a frame ({got} of {n} bytes)"
                    )));
                }
                Ok(Some([*width, *height]))
            }
        }
    }

    /// Frames left, if known (image files).
    pub fn remaining(&self) -> Option<usize> {
        match self {
            FrameInput::Images { paths, next } => Some(paths.len() - *next),
            FrameInput::Ffmpeg { .. } => None,
        }
    }
}

impl Drop for FrameInput {
    fn drop(&mut self) {
        if let FrameInput::Ffmpeg { child, .. } = self {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn list_dir(dir: &Path, keep: impl Fn(&str) -> bool) -> Result<Vec<PathBuf>, RunnerError> {
    let rd = std::fs::read_dir(dir)
        .map_err(|e| RunnerError::Io(format!("cannot list {}: {e}", dir.display())))?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(&keep))
        .collect();
    v.sort();
    Ok(v)
}

/// One team on a real pitch: detector + team controller.
pub struct PitchController<L: Link> {
    detector: Detector,
    geometry: Geometry,
    team: TeamController<L>,
    detections: Detections,
    frames: u64,
    vision_us: Vec<f64>,
    vision_errors: u64,
    pitch_size_mm: [f64; 2],
    /// The last frame: its time and size.
    last_frame: Option<(Duration, [u32; 2])>,
    /// Smoothed frame rate from the frames' times.
    fps: Option<f64>,
    /// Time of the last poll and the last planner run, microseconds.
    radio_us: f64,
    planner_us: f64,
}

impl<L: Link> PitchController<L> {
    pub fn new(
        calibration: &Calibration,
        team: Team,
        side: Side,
        link: L,
        config: TeamConfig,
    ) -> Result<Self, RunnerError> {
        let detector = Detector::new(calibration)
            .map_err(|e| RunnerError::Config(format!("calibration: {e}")))?;
        let geometry = Geometry::new(calibration)
            .map_err(|e| RunnerError::Config(format!("calibration: {e}")))?;
        Ok(PitchController {
            detector,
            geometry,
            team: TeamController::new(team, side, link, config)?,
            detections: Detections::default(),
            frames: 0,
            vision_us: Vec::new(),
            vision_errors: 0,
            pitch_size_mm: calibration.pitch.size_mm,
            last_frame: None,
            fps: None,
            radio_us: 0.0,
            planner_us: 0.0,
        })
    }

    /// Detect a frame taken at `now` and update the world model. A frame
    /// vision cannot use (wrong size...) is counted and skipped.
    pub fn on_frame(&mut self, size: [u32; 2], rgb: &[u8], now: Duration) -> &Detections {
        let t0 = Instant::now();
        match self
            .detector
            .detect_rgb(size[0] as usize, size[1] as usize, rgb)
        {
            Ok(d) => self.detections = d,
            Err(e) => {
                tracing::warn!("vision: {e}");
                self.vision_errors += 1;
                self.detections = Detections::default();
            }
        }
        self.vision_us.push(t0.elapsed().as_secs_f64() * 1e6);
        self.team
            .observe(&self.detections, now, Some(&self.geometry));
        self.frames += 1;
        if let Some((prev, _)) = self.last_frame {
            let dt = now.saturating_sub(prev).as_secs_f64();
            if dt > 0.0 {
                let rate = 1.0 / dt;
                self.fps = Some(match self.fps {
                    Some(f) => 0.9 * f + 0.1 * rate,
                    None => rate,
                });
            }
        }
        self.last_frame = Some((now, size));
        &self.detections
    }

    /// Radio: acks, messages, resends.
    pub fn poll(&mut self, now: Duration) {
        let t0 = Instant::now();
        self.team.poll(now);
        self.radio_us = t0.elapsed().as_secs_f64() * 1e6;
    }

    /// Run the planners that are due.
    pub fn plan(&mut self, now: Duration) -> [bool; 2] {
        let t0 = Instant::now();
        let ran = self.team.plan_due(now);
        if ran.iter().any(|r| *r) {
            self.planner_us = t0.elapsed().as_secs_f64() * 1e6;
        }
        ran
    }

    /// What the web UI's live view shows for the last frame (`None`
    /// before the first): its detections, our robots as the world model
    /// sees them with the planners' last decisions and programs, the ball
    /// and its predicted path, the frame rate and the last stage times.
    /// The frame image is the caller's (it owns the pixels).
    pub fn tick_info(&self) -> Option<web::TickInfo> {
        let (time, size) = self.last_frame?;
        let mut stages_us = std::collections::BTreeMap::new();
        if let Some(v) = self.vision_us.last() {
            stages_us.insert("vision".to_string(), *v);
        }
        stages_us.insert("planner".to_string(), self.planner_us);
        stages_us.insert("radio".to_string(), self.radio_us);
        let mut info = crate::tick::TickParts {
            frame: self.frames - 1,
            time,
            size,
            pitch_size_mm: self.pitch_size_mm,
            score: [0, 0],
            clock: Some(web::Clock {
                elapsed_s: time.as_secs_f64(),
                duration_s: None,
                half: None,
            }),
            detections: &self.detections,
            robots: crate::tick::our_robots(&self.team),
            ball: crate::tick::ball_state(self.team.world()),
            fps: self.fps.unwrap_or(0.0),
            stages_us,
            events: Vec::new(),
        }
        .into_tick();
        if self.fps.is_none() {
            info.stats.fps = None;
        }
        Some(info)
    }

    pub fn team(&self) -> &TeamController<L> {
        &self.team
    }

    pub fn detections(&self) -> &Detections {
        &self.detections
    }

    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Median vision time per frame, microseconds.
    pub fn vision_median_us(&self) -> f64 {
        median(&self.vision_us)
    }

    pub fn vision_errors(&self) -> u64 {
        self.vision_errors
    }

    /// A short report for the end of a session.
    pub fn report(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let st = self.team.comms_stats();
        let _ = writeln!(
            s,
            "frames: {} (vision median {:.0} us, {} refused)",
            self.frames,
            self.vision_median_us(),
            self.vision_errors
        );
        let _ = writeln!(
            s,
            "radio: sent {}, resent {}, acked {}, superseded {}, robot errors {}",
            st.sent,
            st.resent,
            st.acked,
            st.superseded,
            self.team.radio().robot_errors.values().sum::<u64>()
        );
        for (name, p) in ["attacker", "defender"].iter().zip(self.team.planners()) {
            let st = p.stats();
            let acts = st
                .actions
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ");
            let _ = writeln!(s, "{name}: {} runs; {acts}", st.runs);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards() {
        assert!(wildcard("*.png", "a.png"));
        assert!(wildcard("f?-*.png", "f1-0003.png"));
        assert!(!wildcard("*.png", "a.jpg"));
        assert!(wildcard("*", ""));
        assert!(!wildcard("a*b", "ac"));
    }

    #[test]
    fn missing_camera_and_empty_directory_are_clear_errors() {
        let e = FrameInput::open("/nonexistent/cam.mp4", [640, 480])
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("no such file"), "{e}");
        let dir = std::env::temp_dir().join(format!("runner-cam-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = FrameInput::open(dir.to_str().unwrap(), [640, 480])
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("no image files"), "{e}");
        let pat = format!("{}/*.png", dir.display());
        let e = FrameInput::open(&pat, [640, 480])
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("no files match"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn image_directory_yields_frames_in_name_order() {
        let dir = std::env::temp_dir().join(format!("runner-img-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, v) in [("b.png", 20u8), ("a.png", 10u8)] {
            let img = image::RgbImage::from_pixel(4, 3, image::Rgb([v, v, v]));
            img.save(dir.join(name)).unwrap();
        }
        std::fs::write(dir.join("notes.txt"), "x").unwrap();
        let mut input = FrameInput::open(dir.to_str().unwrap(), [640, 480]).unwrap();
        assert_eq!(input.remaining(), Some(2));
        let mut rgb = Vec::new();
        assert_eq!(input.next_frame(&mut rgb).unwrap(), Some([4, 3]));
        assert_eq!(rgb[0], 10);
        assert_eq!(input.next_frame(&mut rgb).unwrap(), Some([4, 3]));
        assert_eq!(rgb[0], 20);
        assert_eq!(input.next_frame(&mut rgb).unwrap(), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
