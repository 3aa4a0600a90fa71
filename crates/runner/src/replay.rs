//! Replay files: JSON lines, one `web::TickInfo` per frame, in the format
//! `touchline serve --replay FILE` plays (`web::ReplaySource`). No images
//! (a 640 x 480 frame is 900 kB); the viewer draws the pitch diagram, or
//! the frames can be re-rendered from the seed.
//!
//! Written to `FILE.tmp` as the match runs and renamed over `FILE` by
//! [`ReplayWriter::finish`], so a reader never sees half a replay and an
//! interrupted match leaves the old file in place.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use web::TickInfo;

/// Streams ticks to a temporary file; [`ReplayWriter::finish`] renames it.
pub struct ReplayWriter {
    path: PathBuf,
    tmp: PathBuf,
    out: Option<BufWriter<File>>,
    lines: u64,
}

impl ReplayWriter {
    /// Start writing the replay that will become `path`.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        if path.as_os_str().is_empty() || path.is_dir() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("{} is not a file name", path.display()),
            ));
        }
        // The file is renamed into place at the end: an existing device,
        // pipe or socket at `path` would be replaced by a regular file.
        if let Ok(meta) = std::fs::metadata(path) {
            if !meta.is_file() {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    format!("{} exists and is not a regular file", path.display()),
                ));
            }
        }
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        let file = File::create(&tmp)?;
        Ok(ReplayWriter {
            path: path.to_path_buf(),
            tmp,
            out: Some(BufWriter::new(file)),
            lines: 0,
        })
    }

    /// Append one tick (one line).
    pub fn write(&mut self, tick: &TickInfo) -> std::io::Result<()> {
        let Some(out) = self.out.as_mut() else {
            return Err(std::io::Error::other("replay already finished"));
        };
        serde_json::to_writer(&mut *out, tick).map_err(std::io::Error::other)?;
        out.write_all(b"\n")?;
        self.lines += 1;
        Ok(())
    }

    /// Lines written so far.
    pub fn lines(&self) -> u64 {
        self.lines
    }

    /// Flush, sync and move the file into place; returns its path.
    pub fn finish(mut self) -> std::io::Result<PathBuf> {
        let out = self
            .out
            .take()
            .ok_or_else(|| std::io::Error::other("replay already finished"))?;
        let file = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&self.tmp, &self.path)?;
        Ok(self.path.clone())
    }
}

impl Drop for ReplayWriter {
    fn drop(&mut self) {
        // Not finished (error, interrupted): leave no temporary file behind.
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_replay_to_a_device_is_refused_not_replaced() {
        let e = ReplayWriter::create(Path::new("/dev/null"))
            .err()
            .expect("refused");
        assert!(e.to_string().contains("not a regular file"), "{e}");
        assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
    }

    #[test]
    fn replay_appears_only_when_finished_and_parses_as_web_replay() {
        let dir = std::env::temp_dir().join(format!("runner-replay-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.jsonl");
        let _ = std::fs::remove_file(&path);
        let mut w = ReplayWriter::create(&path).unwrap();
        for f in 0..3 {
            let t = TickInfo {
                frame: f,
                time_ms: f as f64 * 33.0,
                ..TickInfo::default()
            };
            w.write(&t).unwrap();
        }
        assert!(!path.exists());
        assert_eq!(w.finish().unwrap(), path);
        let mut src = web::ReplaySource::open(&path).unwrap();
        use web::FrameSource;
        assert_eq!(src.frame_count(), Some(3));
        assert_eq!(src.next_tick().unwrap().unwrap().info.frame, 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn unfinished_replay_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("runner-replay-u-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.jsonl");
        {
            let mut w = ReplayWriter::create(&path).unwrap();
            w.write(&TickInfo::default()).unwrap();
        }
        assert!(!path.exists());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(ReplayWriter::create(&std::env::temp_dir()).is_err());
    }
}
