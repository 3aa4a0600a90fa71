//! The predictor on the simulator's ground truth: frames rendered by the
//! sim's camera, detected by the real vision code, fed to the world, and
//! compared with where the objects really were. Objects are hidden from the
//! world for some frames.

use std::f64::consts::{FRAC_PI_2, TAU};
use std::time::Duration;

use sim::{RenderParams, Renderer, Scene, SceneRobot};
use vision::{Detector, Geometry, Role, Team};
use world::{Player, PredictorParams, Side, Vec2, World, WorldParams, angle_diff};

const FRAMES: u32 = 90;
const FRAME: Duration = Duration::from_millis(40);

/// Our attacker drives a circle of 500 mm radius at 400 mm/s; the ball
/// rolls across at 300 mm/s; the others stand.
fn scene(t: f64) -> Scene {
    let w = 400.0 / 500.0;
    let a = w * t;
    Scene {
        robots: vec![
            SceneRobot {
                team: Team::Yellow,
                role: Role::Pink,
                mm: [1500.0 + 500.0 * a.cos(), 1100.0 + 500.0 * a.sin()],
                heading: (a + FRAC_PI_2).rem_euclid(TAU),
                grabber_opening: 0.0,
            },
            SceneRobot {
                team: Team::Blue,
                role: Role::Green,
                mm: [2600.0, 1100.0],
                heading: 3.0,
                grabber_opening: 0.0,
            },
        ],
        ball: Some([400.0 + 300.0 * t, 300.0]),
    }
}

/// Renders, detects (adding `jitter_mm` of position noise to each robot
/// detection, seeded), hides, tracks; returns (raw rms, smoothed rms,
/// worst heading error) for our attacker over the frames it was seen.
fn run(jitter_mm: f64) -> (f64, f64, f64) {
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    // Sum of 12 uniforms minus 6: near-Gaussian, unit variance.
    let mut gauss = move || (0..12).map(|_| uniform()).sum::<f64>() - 6.0;
    let mut renderer = Renderer::new(RenderParams::default()).unwrap();
    let cal = renderer.calibration().clone();
    let mut detector = Detector::new(&cal).unwrap();
    let geometry = Geometry::new(&cal).unwrap();
    let params = WorldParams {
        predictor: PredictorParams {
            latency: Duration::ZERO,
            ..PredictorParams::default()
        },
        ..WorldParams::default()
    };
    let mut world = World::new(params, Team::Yellow, Side::Left);
    let attacker = world.our(Player::Attacker);
    let mut buf = Vec::new();
    let (mut raw_sq, mut smooth_sq, mut n) = (0.0, 0.0, 0u32);
    let mut heading_err: f64 = 0.0;
    let mut detected = 0;
    for i in 0..FRAMES {
        let t = (FRAME * i).as_secs_f64();
        let s = scene(t);
        let truth_pos = Vec2::from_array(s.robots[0].mm);
        let truth_heading = s.robots[0].heading;
        renderer.render_into(&s, &mut buf);
        let mut det = detector.detect_rgb(640, 480, &buf).unwrap();
        for r in &mut det.robots {
            r.pitch_mm[0] += jitter_mm * gauss();
            r.pitch_mm[1] += jitter_mm * gauss();
        }
        // Hidden for 6 frames every 30 (a hand over the pitch).
        let hidden = i % 30 >= 24;
        if hidden {
            det.robots
                .retain(|r| (r.team, r.role) != (Team::Yellow, Role::Pink));
            det.ball = None;
        }
        let raw = det
            .robots
            .iter()
            .find(|r| (r.team, r.role) == (Team::Yellow, Role::Pink))
            .map(|r| Vec2::from_array(r.pitch_mm));
        world.update_positions_mapped(&det, FRAME * i, &|p| geometry.px_to_pitch(p));
        let est = world.robot(attacker).expect("tracked through the gaps");
        if hidden {
            // Predicted, within a plate of the truth.
            assert!(
                est.pos.distance(truth_pos) < 70.0,
                "frame {i}: {:.0} mm off",
                est.pos.distance(truth_pos)
            );
            assert!(world.ball().is_some(), "ball kept through the gap");
        } else if let Some(raw) = raw {
            detected += 1;
            if i >= 10 {
                raw_sq += raw.distance(truth_pos).powi(2);
                smooth_sq += est.pos.distance(truth_pos).powi(2);
                n += 1;
                heading_err = heading_err.max(angle_diff(est.heading, truth_heading).abs());
            }
        }
    }
    assert!(
        detected as f64 > 0.9 * (FRAMES as f64 * 0.8),
        "detected {detected}"
    );
    let (raw, smooth) = ((raw_sq / n as f64).sqrt(), (smooth_sq / n as f64).sqrt());
    eprintln!(
        "jitter {jitter_mm} mm: raw rms {raw:.2} mm, smoothed rms {smooth:.2} mm, worst heading error {:.1} deg",
        heading_err.to_degrees()
    );
    (raw, smooth, heading_err)
}

#[test]
fn on_clean_rendered_frames_smoothing_costs_under_a_millimetre() {
    // The simulator's camera is sub-millimetre accurate (no plate jitter):
    // nothing to smooth away, and the filter's lag on a curve must stay small.
    let (raw, smooth, heading) = run(0.0);
    assert!(
        smooth < raw + 1.0,
        "raw {raw:.2} mm, smoothed {smooth:.2} mm"
    );
    assert!(
        heading < 10f64.to_radians(),
        "heading off by {:.1} deg",
        heading.to_degrees()
    );
}

#[test]
fn with_real_camera_jitter_smoothed_error_is_below_raw_error() {
    // 5 mm (one pixel) of jitter per axis, as the 2016 camera showed.
    let (raw, smooth, _) = run(5.0);
    assert!(
        smooth < 0.85 * raw,
        "raw {raw:.2} mm, smoothed {smooth:.2} mm"
    );
}
