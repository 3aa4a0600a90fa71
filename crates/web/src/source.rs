//! Where ticks come from. The server does not know what a match is: it
//! plays any [`FrameSource`]. The runner implements it for a live simulated
//! match and for the real pitch; this module has the sources that need only
//! vision: a still image ([`StillImageSource`]) and a replay file of
//! [`TickInfo`] lines ([`ReplaySource`]).

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use vision::Calibration;

use crate::message::TickInfo;
use crate::vision_adapter::DetectorCache;

/// An 8-bit RGB frame, row-major, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgb: Arc<[u8]>,
}

impl Frame {
    /// Checks that `rgb` holds exactly `width * height * 3` bytes.
    pub fn new(width: u32, height: u32, rgb: impl Into<Arc<[u8]>>) -> Result<Self, SourceError> {
        let rgb = rgb.into();
        let expected = width as usize * height as usize * 3;
        if width == 0 || height == 0 || rgb.len() != expected {
            return Err(SourceError::Frame(format!(
                "frame {width}x{height} needs {expected} RGB bytes, got {}",
                rgb.len()
            )));
        }
        Ok(Frame { width, height, rgb })
    }

    /// Decode an image file (PNG, JPEG).
    pub fn load(path: &Path) -> Result<Self, SourceError> {
        let img = image::open(path)
            .map_err(|e| SourceError::Frame(format!("cannot read image {}: {e}", path.display())))?
            .to_rgb8();
        let (w, h) = img.dimensions();
        Frame::new(w, h, img.into_raw())
    }

    /// RGB of pixel (x, y); `None` off the image.
    pub fn pixel(&self, x: i64, y: i64) -> Option<[u8; 3]> {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        Some([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }
}

/// One tick: what the page shows for one camera frame.
#[derive(Clone, Debug)]
pub struct Tick {
    pub info: TickInfo,
    /// The camera (or rendered) frame, if the source has one.
    pub frame: Option<Frame>,
}

/// Why a source gave no tick. `Io`'s message includes the OS error's text,
/// so `source()` does not also return it (an error chain printer would
/// print it twice).
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error("{0}")]
    Frame(String),
    #[error("{path}:{line}: {message}")]
    Replay {
        path: String,
        line: usize,
        message: String,
    },
    #[error("cannot read {path}: {error}")]
    Io { path: String, error: std::io::Error },
    #[error("this source cannot {0}")]
    Unsupported(&'static str),
    #[error("{0}")]
    Other(String),
}

/// What the player may do with a source.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capabilities {
    /// Ticks may be held back (pause, step, speed). A real camera cannot.
    pub pausable: bool,
    /// [`FrameSource::seek`] works (replays).
    pub seekable: bool,
    /// `next_tick` itself waits for the next frame (a camera): the player
    /// must not add its own pacing.
    pub self_paced: bool,
}

impl Default for Capabilities {
    fn default() -> Self {
        Capabilities {
            pausable: true,
            seekable: false,
            self_paced: false,
        }
    }
}

/// A stream of ticks: a simulated match, a replay, a camera.
///
/// Rules: `next_tick` returns ticks in frame order, `Ok(None)` once the
/// source has ended (and from then on); a source that is not
/// [`Capabilities::self_paced`] returns as fast as it can and the player
/// paces it by [`TickInfo::time_ms`]. It runs on the player's own thread,
/// so it may block and may be slow.
pub trait FrameSource: Send {
    fn next_tick(&mut self) -> Result<Option<Tick>, SourceError>;

    fn capabilities(&self) -> Capabilities {
        Capabilities::default()
    }

    /// Move so that the next `next_tick` returns frame `frame` (clamped to
    /// the last frame).
    fn seek(&mut self, _frame: u64) -> Result<(), SourceError> {
        Err(SourceError::Unsupported("seek"))
    }

    /// Number of frames, if known.
    fn frame_count(&self) -> Option<u64> {
        None
    }

    /// `"match"`, `"replay"`, `"image"`, `"live"`.
    fn kind(&self) -> &'static str;

    /// File name or short description.
    fn name(&self) -> String {
        String::new()
    }

    /// The calibration this source's frames were seen with (a simulated
    /// camera's, say). The server projects pitch mm to pixels with it;
    /// `None`: with the calibration being edited on the calibration page.
    fn calibration(&self) -> Option<Calibration> {
        None
    }
}

/// One still image, served again and again (5 per second) with vision's
/// detections under the calibration being edited: calibrate on the
/// calibration page and watch the detections change in the live view.
pub struct StillImageSource {
    frame: Frame,
    name: String,
    calibration: Arc<Mutex<Calibration>>,
    frame_no: u64,
    detector: DetectorCache,
}

impl StillImageSource {
    pub const INTERVAL_MS: f64 = 200.0;

    pub fn new(frame: Frame, name: String, calibration: Arc<Mutex<Calibration>>) -> Self {
        StillImageSource {
            frame,
            name,
            calibration,
            frame_no: 0,
            detector: DetectorCache::default(),
        }
    }
}

impl FrameSource for StillImageSource {
    fn next_tick(&mut self) -> Result<Option<Tick>, SourceError> {
        let cal = self
            .calibration
            .lock()
            .map_err(|_| SourceError::Other("calibration lock poisoned".into()))?
            .clone();
        let started = Instant::now();
        let (detections, events) = match self.detector.detect(&self.frame, &cal) {
            Ok(d) => (d, Vec::new()),
            Err(e) => (vision::Detections::default(), vec![format!("vision: {e}")]),
        };
        let vision_us = started.elapsed().as_secs_f64() * 1e6;
        let mut info = TickInfo {
            frame: self.frame_no,
            time_ms: self.frame_no as f64 * Self::INTERVAL_MS,
            width: self.frame.width,
            height: self.frame.height,
            pitch_size_mm: Some(cal.pitch.size_mm),
            detections,
            events,
            ..TickInfo::default()
        };
        info.stats.stages_us.insert("vision".into(), vision_us);
        self.frame_no += 1;
        Ok(Some(Tick {
            info,
            frame: Some(self.frame.clone()),
        }))
    }

    fn kind(&self) -> &'static str {
        "image"
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

/// The sending half of [`LiveSource`]: a control loop that runs on its own
/// (the real pitch, `touchline play --serve`) pushes its ticks here.
#[derive(Clone)]
pub struct LiveFeed {
    tx: std::sync::mpsc::SyncSender<Tick>,
}

impl LiveFeed {
    /// Hand a tick to the web UI without ever blocking the control loop:
    /// `false` if the UI is behind (the tick is dropped) or gone.
    pub fn push(&self, tick: Tick) -> bool {
        self.tx.try_send(tick).is_ok()
    }
}

/// Ticks pushed by another thread through a [`LiveFeed`]. Self-paced and
/// not pausable: the pitch does not wait for the viewer.
pub struct LiveSource {
    rx: std::sync::mpsc::Receiver<Tick>,
    name: String,
}

/// A feed and the source that plays it; `capacity` ticks are buffered.
pub fn live_feed(capacity: usize, name: impl Into<String>) -> (LiveFeed, LiveSource) {
    let (tx, rx) = std::sync::mpsc::sync_channel(capacity.max(1));
    (
        LiveFeed { tx },
        LiveSource {
            rx,
            name: name.into(),
        },
    )
}

impl FrameSource for LiveSource {
    fn next_tick(&mut self) -> Result<Option<Tick>, SourceError> {
        // Every feed dropped: the loop has finished.
        Ok(self.rx.recv().ok())
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            pausable: false,
            seekable: false,
            self_paced: true,
        }
    }

    fn kind(&self) -> &'static str {
        "live"
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

/// A replay file: one [`TickInfo`] JSON object per line (blank lines and
/// lines starting with `#` skipped). A line's optional `image` names a frame
/// image relative to the file's directory.
pub struct ReplaySource {
    path: PathBuf,
    ticks: Vec<TickInfo>,
    next: usize,
    /// From a `{"type": "calibration", "calibration": {..}}` line: the
    /// camera the replay was seen with.
    calibration: Option<Calibration>,
}

impl ReplaySource {
    /// Reads and checks the whole file; an error names the line.
    pub fn open(path: &Path) -> Result<Self, SourceError> {
        let text = std::fs::read_to_string(path).map_err(|error| SourceError::Io {
            path: path.display().to_string(),
            error,
        })?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, SourceError> {
        let mut ticks: Vec<TickInfo> = Vec::new();
        let mut calibration = None;
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let err = |message: String| SourceError::Replay {
                path: path.display().to_string(),
                line: i + 1,
                message,
            };
            let mut v: serde_json::Value =
                serde_json::from_str(line).map_err(|e| err(format!("not JSON: {e}")))?;
            if let Some(map) = v.as_object_mut() {
                match map.remove("type") {
                    None => {}
                    Some(serde_json::Value::String(t)) if t == "tick" => {}
                    Some(serde_json::Value::String(t)) if t == "calibration" => {
                        let c: Calibration = map
                            .remove("calibration")
                            .ok_or_else(|| err("calibration line without \"calibration\"".into()))
                            .and_then(|v| {
                                serde_json::from_value(v)
                                    .map_err(|e| err(format!("not a calibration: {e}")))
                            })?;
                        c.validate().map_err(|e| err(format!("calibration: {e}")))?;
                        calibration = Some(c);
                        continue;
                    }
                    Some(other) => {
                        return Err(err(format!(
                            "type {other} is not \"tick\" or \"calibration\""
                        )));
                    }
                }
            }
            let t: TickInfo =
                serde_json::from_value(v).map_err(|e| err(format!("not a tick: {e}")))?;
            if let Some(prev) = ticks.last() {
                if t.time_ms < prev.time_ms {
                    return Err(err(format!(
                        "time_ms {} goes back from {}",
                        t.time_ms, prev.time_ms
                    )));
                }
            }
            ticks.push(t);
        }
        if ticks.is_empty() {
            return Err(SourceError::Replay {
                path: path.display().to_string(),
                line: 0,
                message: "no ticks in the file".into(),
            });
        }
        Ok(ReplaySource {
            path: path.to_path_buf(),
            ticks,
            next: 0,
            calibration,
        })
    }
}

impl FrameSource for ReplaySource {
    fn next_tick(&mut self) -> Result<Option<Tick>, SourceError> {
        let Some(info) = self.ticks.get(self.next).cloned() else {
            return Ok(None);
        };
        self.next += 1;
        let frame = match &info.image {
            Some(rel) => {
                let dir = self.path.parent().unwrap_or(Path::new("."));
                Some(Frame::load(&dir.join(rel))?)
            }
            None => None,
        };
        Ok(Some(Tick { info, frame }))
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            pausable: true,
            seekable: true,
            self_paced: false,
        }
    }

    fn seek(&mut self, frame: u64) -> Result<(), SourceError> {
        // Frame numbers need not start at 0 or be dense: find the first at or after.
        self.next = self
            .ticks
            .iter()
            .position(|t| t.frame >= frame)
            .unwrap_or(self.ticks.len() - 1);
        Ok(())
    }

    fn frame_count(&self) -> Option<u64> {
        Some(self.ticks.len() as u64)
    }

    fn kind(&self) -> &'static str {
        "replay"
    }

    fn calibration(&self) -> Option<Calibration> {
        self.calibration.clone()
    }

    fn name(&self) -> String {
        self.path.display().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_checks_its_length_and_bounds() {
        assert!(Frame::new(2, 2, vec![0u8; 11]).is_err());
        assert!(Frame::new(0, 2, Vec::<u8>::new()).is_err());
        let f = Frame::new(2, 1, vec![1, 2, 3, 4, 5, 6]).unwrap();
        assert_eq!(f.pixel(1, 0), Some([4, 5, 6]));
        assert_eq!(f.pixel(2, 0), None);
        assert_eq!(f.pixel(-1, 0), None);
    }

    #[test]
    fn replay_plays_in_order_seeks_and_ends() {
        let text = "# comment\n{\"frame\":0,\"time_ms\":0}\n\n{\"type\":\"tick\",\"frame\":1,\"time_ms\":40,\"score\":{\"yellow\":1,\"blue\":0}}\n{\"frame\":2,\"time_ms\":80}\n";
        let mut r = ReplaySource::parse(text, Path::new("r.jsonl")).unwrap();
        assert_eq!(r.frame_count(), Some(3));
        assert_eq!(r.next_tick().unwrap().unwrap().info.frame, 0);
        let t = r.next_tick().unwrap().unwrap();
        assert_eq!(t.info.score.yellow, 1);
        assert!(t.frame.is_none());
        r.seek(0).unwrap();
        assert_eq!(r.next_tick().unwrap().unwrap().info.frame, 0);
        r.seek(99).unwrap();
        assert_eq!(r.next_tick().unwrap().unwrap().info.frame, 2);
        assert!(r.next_tick().unwrap().is_none());
        assert!(r.next_tick().unwrap().is_none());
    }

    #[test]
    fn live_feed_never_blocks_and_ends_when_dropped() {
        let (feed, mut src) = live_feed(2, "pitch");
        let tick = |f| Tick {
            info: TickInfo {
                frame: f,
                ..TickInfo::default()
            },
            frame: None,
        };
        assert!(feed.push(tick(0)) && feed.push(tick(1)));
        assert!(!feed.push(tick(2)), "a full feed must drop, not block");
        assert_eq!(src.next_tick().unwrap().unwrap().info.frame, 0);
        assert_eq!(src.next_tick().unwrap().unwrap().info.frame, 1);
        drop(feed);
        assert!(src.next_tick().unwrap().is_none());
        assert!(!src.capabilities().pausable && src.capabilities().self_paced);
    }

    #[test]
    fn replay_calibration_line_gives_the_camera() {
        let mut cal = Calibration::default();
        cal.pitch.corners_px = Some([[10.0, 10.0], [600.0, 12.0], [610.0, 470.0], [5.0, 460.0]]);
        let line = serde_json::json!({"type": "calibration", "calibration": cal}).to_string();
        let text = format!("{line}\n{{\"frame\":0}}\n");
        let r = ReplaySource::parse(&text, Path::new("r.jsonl")).unwrap();
        assert_eq!(r.calibration(), Some(cal));
        assert_eq!(r.frame_count(), Some(1));
        let r = ReplaySource::parse("{\"frame\":0}\n", Path::new("r.jsonl")).unwrap();
        assert_eq!(r.calibration(), None);
    }

    #[test]
    fn replay_errors_name_the_line() {
        let e = ReplaySource::parse("{\"frame\":0}\n{oops\n", Path::new("r.jsonl"))
            .err()
            .unwrap();
        assert!(e.to_string().starts_with("r.jsonl:2:"), "{e}");
        let e = ReplaySource::parse(
            "{\"frame\":0,\"time_ms\":50}\n{\"frame\":1,\"time_ms\":10}\n",
            Path::new("r.jsonl"),
        )
        .err()
        .unwrap();
        assert!(e.to_string().contains("goes back"), "{e}");
        let e = ReplaySource::parse("{\"type\":\"status\"}\n", Path::new("r.jsonl"))
            .err()
            .unwrap();
        assert!(e.to_string().contains("not \"tick\""), "{e}");
        let e = ReplaySource::parse(
            "{\"type\":\"calibration\",\"calibration\":{\"camera\":{\"fx\":-1}}}\n{\"frame\":0}\n",
            Path::new("r.jsonl"),
        )
        .err()
        .unwrap();
        assert!(e.to_string().contains("camera.fx"), "{e}");
        assert!(ReplaySource::parse("\n", Path::new("r.jsonl")).is_err());
    }

    #[test]
    fn replay_with_missing_image_is_an_error_not_a_panic() {
        let mut r = ReplaySource::parse(
            "{\"frame\":0,\"image\":\"nope.png\"}\n",
            Path::new("/nonexistent/r.jsonl"),
        )
        .unwrap();
        assert!(r.next_tick().is_err());
    }

    /// The OS error appears once in a printed error chain: in the message,
    /// not again as a `source()` (a chain printer prints both).
    #[test]
    fn unreadable_replay_says_the_os_error_once() {
        use std::error::Error as _;
        let path = Path::new("/nonexistent/touchline-replay.jsonl");
        let os = std::fs::read_to_string(path).unwrap_err().to_string();
        let e = ReplaySource::open(path).err().unwrap();
        assert!(matches!(e, SourceError::Io { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            format!("cannot read {}: {os}", path.display())
        );
        assert_eq!(e.to_string().matches(&os).count(), 1, "{e}");
        assert!(e.source().is_none(), "{:?}", e.source());
    }
}
