//! `touchline bench`: how long each stage of the loop takes on this
//! machine, measured inside a simulated match (the same code paths as
//! `touchline match`), as medians and 90th percentiles.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::RunnerError;
use crate::sim_match::{Match, MatchConfig};

/// Median and 90th percentile of one stage, microseconds of wall time.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StageFigures {
    pub median_us: f64,
    pub p90_us: f64,
    pub samples: usize,
}

fn figures(mut v: Vec<f64>) -> StageFigures {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return StageFigures::default();
    }
    v.sort_by(f64::total_cmp);
    let q = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
    StageFigures {
        median_us: crate::stats::median(&v),
        p90_us: q(0.9),
        samples: v.len(),
    }
}

/// What `touchline bench` prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchReport {
    pub frames: u64,
    pub sim_seconds: f64,
    pub wall_seconds: f64,
    /// Simulated seconds per wall second.
    pub speed: f64,
    /// Per frame: render, vision, predictor (both worlds), physics (all
    /// the simulation between two frames: physics, firmware, radio
    /// channel), radio (both comms managers' polls between two frames),
    /// planner (the planner runs between two frames, over the frames that
    /// had at least one).
    pub stages: BTreeMap<String, StageFigures>,
}

/// Play `frames` frames of a match of seed `seed` and time every stage.
pub fn run(frames: u64, seed: u64) -> Result<BenchReport, RunnerError> {
    if frames == 0 || frames > 1_000_000 {
        return Err(RunnerError::Config(format!(
            "frames = {frames} must be 1 to 1000000"
        )));
    }
    let config = MatchConfig {
        seed,
        duration: Duration::from_secs_f64(frames as f64 / 30.0 + 1.0),
        ..MatchConfig::default()
    };
    let mut game = Match::new(config)?;
    let mut samples: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let started = Instant::now();
    let mut n = 0;
    while n < frames {
        let Some(r) = game.step_frame() else { break };
        for (k, v) in r.stages_us {
            // Most frames have no planner run: time the frames that had.
            if k == "planner" && v == 0.0 {
                continue;
            }
            samples.entry(k).or_default().push(v);
        }
        n += 1;
    }
    let wall = started.elapsed().as_secs_f64();
    let sim_seconds = game.now().as_secs_f64();
    Ok(BenchReport {
        frames: n,
        sim_seconds,
        wall_seconds: wall,
        speed: if wall > 0.0 { sim_seconds / wall } else { 0.0 },
        stages: samples.into_iter().map(|(k, v)| (k, figures(v))).collect(),
    })
}

impl BenchReport {
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} frames ({:.1} s simulated) in {:.2} s: {:.1}x real time",
            self.frames, self.sim_seconds, self.wall_seconds, self.speed
        );
        let _ = writeln!(s, "{:<10} {:>10} {:>10}", "stage", "median us", "p90 us");
        for (k, f) in &self.stages {
            let _ = writeln!(s, "{:<10} {:>10.1} {:>10.1}", k, f.median_us, f.p90_us);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_times_every_stage_and_refuses_zero_frames() {
        let r = run(10, 0).unwrap();
        assert_eq!(r.frames, 10);
        for k in [
            "render",
            "vision",
            "predictor",
            "planner",
            "physics",
            "radio",
        ] {
            let f = &r.stages[k];
            let n = if k == "planner" { 1..=10 } else { 10..=10 };
            assert!(n.contains(&f.samples), "{k} {f:?}");
            assert!(f.p90_us >= f.median_us, "{k} {f:?}");
        }
        assert!(r.stages["vision"].median_us > 0.0);
        assert!(run(0, 0).is_err());
    }

    #[test]
    fn figures_of_known_samples() {
        let f = figures((1..=10).map(f64::from).collect());
        assert_eq!((f.median_us, f.p90_us, f.samples), (5.5, 9.0, 10));
        assert_eq!(figures(vec![]), StageFigures::default());
    }
}
