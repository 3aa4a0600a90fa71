//! The player: one thread that pulls ticks from a [`FrameSource`], paces
//! them by source time and speed, obeys pause / step / seek, and publishes
//! each tick once (JSON + JPEG) to every connected page through the [`Hub`].

use std::sync::mpsc::{self, RecvTimeoutError, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::body::Bytes;
use tokio::sync::broadcast;
use vision::{Calibration, Geometry};

use crate::message::{Control, Status, TickInfo, tagged};
use crate::source::{Frame, FrameSource, Tick};

/// A tick as sent to pages: encoded once, shared by every connection.
#[derive(Debug)]
pub struct Published {
    pub frame: u64,
    /// The `"type": "tick"` text message.
    pub json: String,
    /// The frame image message (see the README's binary layout), if any.
    pub image: Option<Bytes>,
}

#[derive(Clone, Debug)]
pub enum Outgoing {
    Tick(Arc<Published>),
    /// A `"type": "status"` text message.
    Status(String),
}

/// Shared between the player thread and the websocket handlers.
pub struct Hub {
    pub tx: broadcast::Sender<Outgoing>,
    latest: Mutex<Option<Arc<Published>>>,
    /// The newest frame image and the index of its tick.
    latest_frame: Mutex<Option<(u64, Frame)>>,
    status: Mutex<Status>,
    controls: Mutex<Option<mpsc::Sender<Control>>>,
}

impl Default for Hub {
    fn default() -> Self {
        Hub::new()
    }
}

impl Hub {
    pub fn new() -> Self {
        let (tx, _) = broadcast::channel(16);
        Hub {
            tx,
            latest: Mutex::new(None),
            latest_frame: Mutex::new(None),
            status: Mutex::new(Status::default()),
            controls: Mutex::new(None),
        }
    }

    pub fn status(&self) -> Status {
        self.status.lock().map(|s| s.clone()).unwrap_or_default()
    }

    pub fn latest(&self) -> Option<Arc<Published>> {
        self.latest.lock().ok().and_then(|l| l.clone())
    }

    /// The newest frame image the source produced (for calibrating on it).
    pub fn latest_frame(&self) -> Option<Frame> {
        self.latest_frame
            .lock()
            .ok()
            .and_then(|l| l.as_ref().map(|(_, f)| f.clone()))
    }

    /// The latest tick, with its image message even if it was published
    /// while nobody watched (encoded now): what a page gets on connecting.
    pub fn latest_for_new_page(&self) -> Option<Arc<Published>> {
        let p = self.latest()?;
        if p.image.is_some() {
            return Some(p);
        }
        let frame = self.latest_frame.lock().ok().and_then(|l| {
            l.as_ref()
                .filter(|(n, _)| *n == p.frame)
                .map(|(_, f)| f.clone())
        });
        let Some(frame) = frame else {
            return Some(p);
        };
        let jpeg = crate::imaging::encode_jpeg(&frame).ok()?;
        let mut v: serde_json::Value = serde_json::from_str(&p.json).ok()?;
        v["has_image"] = serde_json::Value::Bool(true);
        let json = v.to_string();
        Some(Arc::new(Published {
            frame: p.frame,
            json,
            image: Some(Bytes::from(image_message(p.frame, &jpeg))),
        }))
    }

    fn set_status(&self, f: impl FnOnce(&mut Status)) {
        let msg = match self.status.lock() {
            Ok(mut s) => {
                f(&mut s);
                tagged("status", &*s)
            }
            Err(_) => return,
        };
        let _ = self.tx.send(Outgoing::Status(msg));
    }

    /// Pass a page's control to the player; refused if the source cannot
    /// do it.
    pub fn control(&self, c: Control) -> Result<(), String> {
        let st = self.status();
        if st.source == "none" {
            return Err(
                "no match source: start serve with --match, --replay FILE or --image FILE".into(),
            );
        }
        match c {
            Control::Seek { .. } if !st.can_seek => {
                return Err(format!("the {} source cannot seek", st.source));
            }
            Control::Pause | Control::Step | Control::Speed { .. } | Control::Play
                if !st.can_pause =>
            {
                return Err(format!(
                    "the {} source cannot be paused or sped up",
                    st.source
                ));
            }
            _ => {}
        }
        let guard = self
            .controls
            .lock()
            .map_err(|_| "player lock poisoned".to_string())?;
        match guard.as_ref() {
            Some(tx) => tx.send(c).map_err(|_| "the player has stopped".to_string()),
            None => Err("no player running".into()),
        }
    }
}

/// Start the player thread for `source`. Pixel positions missing from
/// ticks are filled in with the geometry of `calibration`.
pub fn spawn(
    mut source: Box<dyn FrameSource>,
    hub: Arc<Hub>,
    calibration: Arc<Mutex<Calibration>>,
) -> std::thread::JoinHandle<()> {
    let (tx, rx) = mpsc::channel();
    if let Ok(mut c) = hub.controls.lock() {
        *c = Some(tx);
    }
    let caps = source.capabilities();
    hub.set_status(|s| {
        s.source = source.kind().to_string();
        s.name = source.name();
        s.can_pause = caps.pausable;
        s.can_seek = caps.seekable;
        s.frames = source.frame_count();
        s.paused = false;
        s.ended = false;
        s.error = None;
    });
    std::thread::Builder::new()
        .name("web-player".into())
        .spawn(move || run(&mut *source, &hub, &calibration, rx))
        .expect("spawn the player thread")
}

struct Pending {
    tick: Tick,
}

/// Wall-clock instant at which source time `time_ms` was (or is) shown:
/// ticks are due at `at + (time - time_ms) / speed`, so per-tick work does
/// not add up to a slower clock.
#[derive(Clone, Copy)]
struct Anchor {
    at: Instant,
    time_ms: f64,
}

/// Further behind than this, the player drops the debt instead of rushing.
const MAX_LAG: Duration = Duration::from_millis(250);

fn run(
    source: &mut dyn FrameSource,
    hub: &Hub,
    calibration: &Mutex<Calibration>,
    rx: mpsc::Receiver<Control>,
) {
    let self_paced = source.capabilities().self_paced;
    let mut paused = false;
    let mut ended = false;
    let mut speed = 1.0f64;
    let mut pending: Option<Pending> = None;
    let mut anchor: Option<Anchor> = None;
    let mut fps = FpsMeter::default();
    let mut step = false;
    loop {
        if pending.is_none() && !ended && (!paused || step) {
            match source.next_tick() {
                Ok(Some(tick)) => pending = Some(Pending { tick }),
                Ok(None) => {
                    ended = true;
                    hub.set_status(|s| s.ended = true);
                }
                Err(e) => {
                    ended = true;
                    let msg = e.to_string();
                    tracing::warn!("source failed: {msg}");
                    hub.set_status(|s| s.error = Some(msg));
                }
            }
        }
        let ready = pending.is_some() && (step || !paused);
        let control = if ready {
            let now = Instant::now();
            let t = pending.as_ref().map_or(0.0, |p| p.tick.info.time_ms);
            let due = match anchor {
                _ if step || self_paced => now,
                None => now,
                Some(a) => {
                    let ahead_ms = t - a.time_ms;
                    if !(0.0..=2000.0 * speed).contains(&ahead_ms) {
                        // time jumped (seek, gap, restart): start the clock again
                        anchor = None;
                        now
                    } else {
                        let due = a.at + Duration::from_secs_f64(ahead_ms / 1000.0 / speed);
                        if now > due + MAX_LAG {
                            anchor = None;
                        }
                        due
                    }
                }
            };
            if due > now {
                match rx.recv_timeout(due - now) {
                    Ok(c) => Some(c),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => return,
                }
            } else {
                match rx.try_recv() {
                    Ok(c) => Some(c),
                    Err(TryRecvError::Empty) => None,
                    Err(TryRecvError::Disconnected) => return,
                }
            }
        } else {
            match rx.recv() {
                Ok(c) => Some(c),
                Err(_) => return,
            }
        };
        if let Some(c) = control {
            match c {
                Control::Play => paused = false,
                Control::Pause => paused = true,
                Control::Step => {
                    paused = true;
                    step = true;
                }
                Control::Speed { value } => {
                    speed = value.clamp(Control::MIN_SPEED, Control::MAX_SPEED)
                }
                Control::Seek { frame } => {
                    match source.seek(frame) {
                        Ok(()) => {
                            pending = None;
                            ended = false;
                            hub.set_status(|s| {
                                s.ended = false;
                                s.error = None;
                            });
                        }
                        Err(e) => hub.set_status(|s| s.error = Some(e.to_string())),
                    }
                    paused = true;
                    step = true;
                }
            }
            anchor = None;
            hub.set_status(|s| {
                s.paused = paused;
                s.speed = speed;
            });
            continue;
        }
        if let Some(p) = pending.take() {
            let now = Instant::now();
            if anchor.is_none() {
                anchor = Some(Anchor {
                    at: now,
                    time_ms: p.tick.info.time_ms,
                });
            }
            step = false;
            let display_fps = fps.tick(now);
            let cal = source
                .calibration()
                .unwrap_or_else(|| calibration.lock().map(|c| c.clone()).unwrap_or_default());
            publish(hub, p.tick, &cal, display_fps);
        }
    }
}

#[derive(Default)]
struct FpsMeter {
    times: std::collections::VecDeque<Instant>,
}

impl FpsMeter {
    fn tick(&mut self, now: Instant) -> Option<f64> {
        self.times.push_back(now);
        while self.times.len() > 30 {
            self.times.pop_front();
        }
        let first = *self.times.front()?;
        let span = now.duration_since(first).as_secs_f64();
        (self.times.len() > 1 && span > 0.0).then(|| (self.times.len() - 1) as f64 / span)
    }
}

fn publish(hub: &Hub, tick: Tick, cal: &Calibration, display_fps: Option<f64>) {
    let Tick { mut info, frame } = tick;
    if let Ok(g) = Geometry::new(cal) {
        fill_pixels(&mut info, &g);
    }
    if info.pitch_size_mm.is_none() {
        info.pitch_size_mm = Some(cal.pitch.size_mm);
    }
    info.stats.display_fps = display_fps;
    // No page connected: skip the JPEG (a new page gets the next frame's).
    let watched = hub.tx.receiver_count() > 0;
    let image =
        frame
            .as_ref()
            .filter(|_| watched)
            .and_then(|f| match crate::imaging::encode_jpeg(f) {
                Ok(jpeg) => Some(Bytes::from(image_message(info.frame, &jpeg))),
                Err(e) => {
                    tracing::warn!("{e}");
                    None
                }
            });
    if let Some(f) = frame
        .as_ref()
        .filter(|_| info.width == 0 || info.height == 0)
    {
        info.width = f.width;
        info.height = f.height;
    }
    if info.width == 0 || info.height == 0 {
        info.width = cal.camera.width;
        info.height = cal.camera.height;
    }
    info.has_image = image.is_some();
    info.image = None;
    let published = Arc::new(Published {
        frame: info.frame,
        json: tagged("tick", &info),
        image,
    });
    if let Some(f) = frame {
        if let Ok(mut l) = hub.latest_frame.lock() {
            *l = Some((published.frame, f));
        }
    }
    if let Ok(mut l) = hub.latest.lock() {
        *l = Some(published.clone());
    }
    let _ = hub.tx.send(Outgoing::Tick(published));
}

/// Binary websocket message: `TLF1`, frame index (u64 little-endian), JPEG.
pub fn image_message(frame: u64, jpeg: &[u8]) -> Vec<u8> {
    let mut m = Vec::with_capacity(12 + jpeg.len());
    m.extend_from_slice(b"TLF1");
    m.extend_from_slice(&frame.to_le_bytes());
    m.extend_from_slice(jpeg);
    m
}

/// Screen heading (vision convention) of a pitch heading at `mm`.
fn screen_heading(g: &Geometry, mm: [f64; 2], heading_deg: f64) -> ([f64; 2], f64) {
    let p = g.pitch_to_px(mm);
    let r = heading_deg.to_radians();
    let q = g.pitch_to_px([mm[0] + 100.0 * r.cos(), mm[1] + 100.0 * r.sin()]);
    let deg = (-(q[1] - p[1]))
        .atan2(q[0] - p[0])
        .to_degrees()
        .rem_euclid(360.0);
    (p, deg)
}

/// Fill in raw pixel positions the producer left out.
pub fn fill_pixels(info: &mut TickInfo, g: &Geometry) {
    for r in &mut info.robots {
        let (p, h) = screen_heading(g, r.pitch_mm, r.heading_deg);
        r.px.get_or_insert(p);
        r.heading_px_deg.get_or_insert(h);
    }
    if let Some(b) = &mut info.ball {
        b.px.get_or_insert_with(|| g.pitch_to_px(b.pitch_mm));
        if b.predicted_px.is_empty() {
            b.predicted_px = b.predicted_mm.iter().map(|&m| g.pitch_to_px(m)).collect();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::message::RobotState;
    use crate::source::{Capabilities, SourceError};
    use vision::{Role, Team};

    /// Ten ticks, 40 ms apart, each with one robot; records seeks.
    struct Counting {
        next: u64,
        end: u64,
    }

    impl FrameSource for Counting {
        fn next_tick(&mut self) -> Result<Option<Tick>, SourceError> {
            if self.next >= self.end {
                return Ok(None);
            }
            let info = TickInfo {
                frame: self.next,
                time_ms: self.next as f64 * 40.0,
                robots: vec![RobotState {
                    id: "1".into(),
                    team: Team::Yellow,
                    role: Role::Pink,
                    pitch_mm: [1500.0, 1100.0],
                    heading_deg: 90.0,
                    velocity_mm_s: None,
                    lost: false,
                    ours: true,
                    goal: Some("Score".into()),
                    action: None,
                    program: None,
                    px: None,
                    heading_px_deg: None,
                }],
                ..TickInfo::default()
            };
            self.next += 1;
            let frame = Frame::new(4, 2, vec![9u8; 24]).unwrap();
            Ok(Some(Tick {
                info,
                frame: Some(frame),
            }))
        }
        fn capabilities(&self) -> Capabilities {
            Capabilities {
                pausable: true,
                seekable: true,
                self_paced: false,
            }
        }
        fn seek(&mut self, frame: u64) -> Result<(), SourceError> {
            self.next = frame.min(self.end - 1);
            Ok(())
        }
        fn kind(&self) -> &'static str {
            "replay"
        }
    }

    fn next_tick(rx: &mut broadcast::Receiver<Outgoing>) -> (u64, serde_json::Value) {
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            assert!(Instant::now() < deadline, "no tick");
            match rx.try_recv() {
                Ok(Outgoing::Tick(p)) => return (p.frame, serde_json::from_str(&p.json).unwrap()),
                Ok(Outgoing::Status(_)) => {}
                Err(_) => std::thread::sleep(Duration::from_millis(2)),
            }
        }
    }

    #[test]
    fn plays_paced_fills_pixels_pauses_steps_seeks_and_ends() {
        let hub = Arc::new(Hub::new());
        let mut rx = hub.tx.subscribe();
        let cal = Arc::new(Mutex::new(Calibration::default()));
        let started = Instant::now();
        let _h = spawn(Box::new(Counting { next: 0, end: 10 }), hub.clone(), cal);
        let (f0, t0) = next_tick(&mut rx);
        assert_eq!(f0, 0);
        assert_eq!(t0["type"], "tick");
        assert_eq!(t0["has_image"], true);
        // The pitch centre of the default calibration is the image centre, heading up.
        let px = &t0["robots"][0]["px"];
        assert!((px[0].as_f64().unwrap() - 319.5).abs() < 2.0, "{px}");
        let h = t0["robots"][0]["heading_px_deg"].as_f64().unwrap();
        assert!((h - 90.0).abs() < 1.0, "{h}");
        for want in 1..4 {
            assert_eq!(next_tick(&mut rx).0, want);
        }
        // Paced by source time: frame 3 is 120 ms of source time after frame 0.
        assert!(started.elapsed() >= Duration::from_millis(110));
        hub.control(Control::Pause).unwrap();
        std::thread::sleep(Duration::from_millis(150));
        while rx.try_recv().is_ok() {}
        std::thread::sleep(Duration::from_millis(150));
        assert!(
            !matches!(rx.try_recv(), Ok(Outgoing::Tick(_))),
            "a paused player published a tick"
        );
        assert!(hub.status().paused);
        let before = hub.latest().unwrap().frame;
        hub.control(Control::Step).unwrap();
        assert_eq!(next_tick(&mut rx).0, before + 1);
        hub.control(Control::Seek { frame: 8 }).unwrap();
        assert_eq!(next_tick(&mut rx).0, 8);
        hub.control(Control::Speed { value: 20.0 }).unwrap();
        hub.control(Control::Play).unwrap();
        assert_eq!(next_tick(&mut rx).0, 9);
        let deadline = Instant::now() + Duration::from_secs(5);
        while !hub.status().ended {
            assert!(Instant::now() < deadline, "never ended");
            std::thread::sleep(Duration::from_millis(5));
        }
        assert!(hub.latest_frame().is_some());
    }

    #[test]
    fn speed_scales_the_clock_without_drift() {
        let hub = Arc::new(Hub::new());
        let mut rx = hub.tx.subscribe();
        let cal = Arc::new(Mutex::new(Calibration::default()));
        let _h = spawn(Box::new(Counting { next: 0, end: 40 }), hub.clone(), cal);
        hub.control(Control::Speed { value: 4.0 }).unwrap();
        let mut first = None;
        loop {
            let (f, _) = next_tick(&mut rx);
            if first.is_none() && f >= 1 {
                first = Some((f, Instant::now()));
            }
            if f == 39 {
                break;
            }
        }
        let (f0, t0) = first.unwrap();
        // (39 - f0) frames of 40 ms at 4x: 10 ms each.
        let want = (39 - f0) as f64 * 10.0;
        let took = t0.elapsed().as_secs_f64() * 1000.0;
        assert!(
            took > want * 0.8 && took < want * 2.0 + 50.0,
            "{took} ms for {want} ms"
        );
    }

    struct WithCamera(Counting);

    impl FrameSource for WithCamera {
        fn next_tick(&mut self) -> Result<Option<Tick>, SourceError> {
            self.0.next_tick()
        }
        fn kind(&self) -> &'static str {
            "match"
        }
        fn calibration(&self) -> Option<Calibration> {
            let mut c = Calibration::default();
            c.camera.distortion = [0.0; 5];
            c.pitch.corners_px = Some([[0.0, 0.0], [99.0, 0.0], [99.0, 49.0], [0.0, 49.0]]);
            Some(c)
        }
    }

    #[test]
    fn pixels_come_from_the_sources_own_calibration() {
        let hub = Arc::new(Hub::new());
        let mut rx = hub.tx.subscribe();
        // The page's calibration (image corners of 640 x 480) must not be used.
        let cal = Arc::new(Mutex::new(Calibration::default()));
        let _h = spawn(Box::new(WithCamera(Counting { next: 0, end: 1 })), hub, cal);
        let (_, t) = next_tick(&mut rx);
        let px = &t["robots"][0]["px"];
        assert!((px[0].as_f64().unwrap() - 49.5).abs() < 1e-6, "{px}");
        assert!((px[1].as_f64().unwrap() - 24.5).abs() < 1e-6, "{px}");
    }

    #[test]
    fn a_page_connecting_late_gets_the_image_of_an_unwatched_tick() {
        let hub = Arc::new(Hub::new());
        let cal = Arc::new(Mutex::new(Calibration::default()));
        // Nobody subscribed: ticks are published without images.
        let _h = spawn(Box::new(Counting { next: 0, end: 1 }), hub.clone(), cal);
        let deadline = Instant::now() + Duration::from_secs(5);
        while !hub.status().ended {
            assert!(Instant::now() < deadline);
            std::thread::sleep(Duration::from_millis(2));
        }
        let p = hub.latest().unwrap();
        assert!(p.image.is_none());
        let p = hub.latest_for_new_page().unwrap();
        let img = p.image.as_ref().unwrap();
        assert_eq!(&img[..4], b"TLF1");
        assert!(image::load_from_memory(&img[12..]).is_ok());
        let v: serde_json::Value = serde_json::from_str(&p.json).unwrap();
        assert_eq!(v["has_image"], true);
        assert_eq!(v["type"], "tick");
    }

    #[test]
    fn controls_without_a_source_or_capability_are_refused() {
        let hub = Hub::new();
        assert!(
            hub.control(Control::Pause)
                .unwrap_err()
                .contains("no match source")
        );
        hub.set_status(|s| {
            s.source = "live".into();
            s.can_pause = false;
        });
        assert!(
            hub.control(Control::Pause)
                .unwrap_err()
                .contains("cannot be paused")
        );
        assert!(
            hub.control(Control::Seek { frame: 1 })
                .unwrap_err()
                .contains("cannot seek")
        );
    }

    #[test]
    fn image_message_layout() {
        let m = image_message(0x0102, &[0xff, 0xd8]);
        assert_eq!(&m[..4], b"TLF1");
        assert_eq!(u64::from_le_bytes(m[4..12].try_into().unwrap()), 0x0102);
        assert_eq!(&m[12..], &[0xff, 0xd8]);
    }
}
