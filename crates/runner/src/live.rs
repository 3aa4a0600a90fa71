//! A simulated match as a `web::FrameSource`, for `touchline serve --match`.
//!
//! The simulator is single-threaded and not `Send` (its radio channels are
//! `Rc<RefCell<..>>`), while a `FrameSource` must be: so the match runs on
//! its own thread and hands each frame's tick (with the rendered image)
//! over a channel of [`LiveMatch::QUEUE`] ticks. The match thread blocks
//! when the viewer is paused or slow, so it never runs ahead by more than
//! the queue; dropping the source stops the thread.

use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use web::{Capabilities, Frame, FrameSource, SourceError, Tick};

use crate::RunnerError;
use crate::sim_match::{Match, MatchConfig};
use crate::tick::tick_info;

type Item = Result<Tick, String>;

/// A live simulated match, played as fast as the viewer takes its frames.
pub struct LiveMatch {
    rx: Receiver<Item>,
    calibration: vision::Calibration,
    thread: Option<JoinHandle<()>>,
    name: String,
    frames: u64,
    ended: bool,
}

impl LiveMatch {
    /// Ticks computed ahead of the viewer.
    pub const QUEUE: usize = 2;

    /// Check `config` and start the match thread.
    pub fn spawn(config: MatchConfig) -> Result<Self, RunnerError> {
        config.validate()?;
        let fps = config.fps;
        let name = format!(
            "seed {}, {:.0} s at {} fps",
            config.seed,
            config.duration.as_secs_f64(),
            fps
        );
        let frames = (config.duration.as_secs_f64() * fps).floor() as u64;
        // The simulated camera's calibration, for the viewer's projection.
        let calibration = sim::camera_calibration(&config.render).map_err(RunnerError::Config)?;
        let (tx, rx) = sync_channel(Self::QUEUE);
        let thread = std::thread::Builder::new()
            .name("touchline-match".into())
            .spawn(move || run(config, tx))
            .map_err(|e| RunnerError::Io(format!("cannot start the match thread: {e}")))?;
        Ok(LiveMatch {
            rx,
            calibration,
            thread: Some(thread),
            name,
            frames,
            ended: false,
        })
    }
}

fn run(config: MatchConfig, tx: SyncSender<Item>) {
    let mut game = match Match::new(config) {
        Ok(g) => g,
        Err(e) => {
            let _ = tx.send(Err(e.to_string()));
            return;
        }
    };
    let (w, h) = (game.config().render.width, game.config().render.height);
    while let Some(report) = game.step_frame() {
        let info = tick_info(&game, &report);
        let item = Frame::new(w, h, game.frame_rgb().to_vec())
            .map(|f| Tick {
                info,
                frame: Some(f),
            })
            .map_err(|e| e.to_string());
        if tx.send(item).is_err() {
            return; // the viewer is gone
        }
    }
}

impl FrameSource for LiveMatch {
    fn next_tick(&mut self) -> Result<Option<Tick>, SourceError> {
        if self.ended {
            return Ok(None);
        }
        match self.rx.recv() {
            Ok(Ok(t)) => Ok(Some(t)),
            Ok(Err(e)) => {
                self.ended = true;
                Err(SourceError::Other(format!("match: {e}")))
            }
            Err(_) => {
                // The thread finished the match (or died): collect it.
                self.ended = true;
                if let Some(t) = self.thread.take() {
                    if t.join().is_err() {
                        return Err(SourceError::Other("the match thread panicked".into()));
                    }
                }
                Ok(None)
            }
        }
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities {
            pausable: true,
            seekable: false,
            self_paced: false,
        }
    }

    fn frame_count(&self) -> Option<u64> {
        Some(self.frames)
    }

    fn kind(&self) -> &'static str {
        "match"
    }

    fn calibration(&self) -> Option<vision::Calibration> {
        Some(self.calibration.clone())
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn live_match_yields_ticks_with_frames_then_ends() {
        let mut src = LiveMatch::spawn(MatchConfig {
            seed: 5,
            duration: Duration::from_millis(500),
            ..MatchConfig::default()
        })
        .unwrap();
        assert_eq!(src.kind(), "match");
        let cal = src
            .calibration()
            .expect("the simulated camera's calibration");
        assert_eq!(cal.camera.width, 640);
        let mut n = 0;
        let mut last_time = -1.0;
        while let Some(t) = src.next_tick().unwrap() {
            assert_eq!(t.info.frame, n);
            assert!(t.info.time_ms > last_time);
            last_time = t.info.time_ms;
            let f = t.frame.expect("a rendered frame");
            assert_eq!((f.width, f.height), (640, 480));
            // the four robots as the two teams' worlds track them
            if n > 2 {
                assert_eq!(t.info.robots.len(), 4, "{:?}", t.info.robots);
                assert!(t.info.ball.is_some());
            }
            n += 1;
        }
        assert_eq!(n, 15);
        assert!(src.next_tick().unwrap().is_none());
    }

    #[test]
    fn dropping_the_source_stops_the_match() {
        let src = LiveMatch::spawn(MatchConfig::default()).unwrap();
        drop(src); // must not hang: the thread's send fails and it returns
        assert!(
            LiveMatch::spawn(MatchConfig {
                fps: 0.0,
                ..MatchConfig::default()
            })
            .is_err()
        );
    }
}
