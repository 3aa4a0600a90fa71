//! Which robots does vision miss in a simulated match, and why?
//!
//! ```text
//! cargo run --release -p runner --example robot_misses -- [--seed N] [--duration S] [--verbose]
//! ```
//!
//! Plays the match; for every robot of the ground truth that the match's
//! detection count misses (no detection of its team and role within
//! `MATCH_RADIUS_MM`), re-renders the frame's scene without noise in
//! variants (the whole scene; only this robot; this robot and the ball;
//! all robots, no ball) and runs a fresh detector on each, and measures how
//! much of the robot's plate dots the other robots cover. Prints a table
//! of misses by cause.

use std::collections::BTreeMap;
use std::time::Duration;

use runner::{Match, MatchConfig};
use sim::{RenderParams, Renderer, Scene};
use vision::{Detections, Detector, Role, Team};

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn found(det: &Detections, team: Team, role: Role, mm: [f64; 2]) -> bool {
    det.robots
        .iter()
        .find(|d| d.team == team && d.role == role)
        .is_some_and(|d| dist(d.pitch_mm, mm) <= runner::stats::MATCH_RADIUS_MM)
}

fn main() {
    let mut seed = 0u64;
    let mut duration = 30.0f64;
    let mut verbose = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seed" => seed = args.next().unwrap().parse().unwrap(),
            "--duration" => duration = args.next().unwrap().parse().unwrap(),
            "--verbose" => verbose = true,
            _ => panic!("unknown argument {a}"),
        }
    }
    let config = MatchConfig {
        seed,
        duration: Duration::from_secs_f64(duration),
        ..MatchConfig::default()
    };
    let mut game = Match::new(config.clone()).expect("config");
    let mut clean = Renderer::new(RenderParams {
        noise_sigma: 0.0,
        ..config.render.clone()
    })
    .unwrap();
    let cal = game.sim().calibration().clone();
    let mut det = Detector::new(&cal).unwrap();
    let (w, h) = (config.render.width as usize, config.render.height as usize);
    let mut causes: BTreeMap<String, u64> = BTreeMap::new();
    let (mut truth_n, mut miss_n) = (0u64, 0u64);
    const BINS: [f64; 6] = [0.0, 0.05, 0.1, 0.2, 0.5, 1.0];
    let mut bins = [[0u64; 2]; 6];
    let mut hidden_frames = 0u64;
    while game.step_frame().is_some() {
        let truth = game.truth().clone();
        let d = game.detections().clone();
        let scene: Scene = game.sim().scene();
        let hidden = runner::stats::hidden_dot_shares(&scene);
        let lim = runner::stats::HIDDEN_DOT_SHARE;
        hidden_frames += hidden.iter().any(|h| *h > lim) as u64;
        for (i, t) in truth.robots.iter().enumerate() {
            truth_n += 1;
            let bin = BINS.iter().position(|b| hidden[i] <= *b).unwrap();
            let ok = found(&d, t.team, t.role, t.pitch_mm);
            bins[bin][0] += 1;
            bins[bin][1] += ok as u64;
            if ok {
                continue;
            }
            miss_n += 1;
            let sr = scene.robots[i];
            assert_eq!((sr.team, sr.role), (t.team, t.role));
            assert!(
                dist(sr.mm, t.pitch_mm) < 1.0,
                "scene is not the rendered one"
            );
            let same = d
                .robots
                .iter()
                .find(|x| x.team == t.team && x.role == t.role);
            let other_role = d.robots.iter().find(|x| {
                x.team == t.team && x.role != t.role && dist(x.pitch_mm, t.pitch_mm) < 60.0
            });
            let kind = match (same, other_role) {
                (_, Some(_)) => "as the other role",
                (Some(_), None) => "same id elsewhere",
                (None, None) => "not reported",
            };
            let nearest = scene
                .robots
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, r)| dist(r.mm, sr.mm))
                .fold(f64::INFINITY, f64::min);
            let ball = scene.ball.map_or(f64::INFINITY, |b| dist(b, sr.mm));
            let wall = sr.mm[0]
                .min(sim::pitch::LENGTH_MM - sr.mm[0])
                .min(sr.mm[1])
                .min(sim::pitch::WIDTH_MM - sr.mm[1]);
            // variants
            let mut run = |s: &Scene| {
                let (rgb, _) = clean.render(s);
                let dd = det.detect_rgb(w, h, &rgb).unwrap();
                found(&dd, t.team, t.role, t.pitch_mm)
            };
            let full = run(&scene);
            let alone = run(&Scene {
                robots: vec![sr],
                ball: None,
            });
            let with_ball = run(&Scene {
                robots: vec![sr],
                ball: scene.ball,
            });
            let no_ball = run(&Scene {
                robots: scene.robots.clone(),
                ball: None,
            });
            // plate pixels changed by the other robots (drawn after or before)
            let (solo, _) = clean.render(&Scene {
                robots: vec![sr],
                ball: None,
            });
            let mut others = scene.robots.clone();
            others.remove(i);
            let (all_no_ball, _) = clean.render(&Scene {
                robots: scene.robots.clone(),
                ball: None,
            });
            let (others_only, _) = clean.render(&Scene {
                robots: others,
                ball: None,
            });
            let (empty, _) = clean.render(&Scene::default());
            // pixels where the solo plate differs from the empty pitch and
            // the full render differs from the solo render (hidden by others)
            let mut own = 0usize;
            let mut covered = 0usize;
            for p in 0..w * h {
                let o = p * 3;
                let diff = |a: &[u8], b: &[u8]| {
                    (0..3)
                        .map(|k| (a[o + k] as i32 - b[o + k] as i32).abs())
                        .max()
                        .unwrap()
                };
                if diff(&solo, &empty) > 8 {
                    own += 1;
                    if diff(&all_no_ball, &solo) > 8 && diff(&others_only, &empty) > 8 {
                        covered += 1;
                    }
                }
            }
            let cov = covered as f64 / own.max(1) as f64;
            let dots = dot_cover(&scene, i, &config.render, &mut clean);
            let worst = |which: usize| dots.iter().map(|d| d[which]).fold(0.0, f64::max);
            let dot_hidden = worst(0) > 0.05 || worst(1) > 0.05;
            let cause = if !alone {
                "missed alone (detector/pose)".to_string()
            } else if !with_ball {
                "missed with the ball only".to_string()
            } else if !no_ball {
                if dot_hidden {
                    format!(
                        "a dot covered by a neighbour's {}",
                        if worst(0) > 0.05 {
                            "plate"
                        } else {
                            "chassis/arm"
                        }
                    )
                } else if cov > 0.01 {
                    "neighbour covers the robot (not its dots)".to_string()
                } else {
                    "neighbour near (no cover)".to_string()
                }
            } else if !full {
                "ball + neighbours together".to_string()
            } else {
                "only with noise".to_string()
            };
            *causes.entry(format!("{cause} / {kind}")).or_default() += 1;
            if verbose {
                println!(
                    "f{:4} hidden {:.0}% {:?} {:?} at [{:.0},{:.0}] hd {:.0} {kind}; nearest robot {:.0} mm, ball {:.0} mm, wall {:.0} mm; covered {:.1}%; dots covered (plate, body) odd {:.0?} role {:.0?} {:.0?} {:.0?} centre {:.0?}; full {full} alone {alone} ball {with_ball} noball {no_ball}; det {:?}",
                    game.frames(),
                    100.0 * hidden[i],
                    t.team,
                    t.role,
                    sr.mm[0],
                    sr.mm[1],
                    sr.heading.to_degrees(),
                    nearest,
                    ball,
                    wall,
                    100.0 * cov,
                    dots[0].map(|v| 100.0 * v),
                    dots[1].map(|v| 100.0 * v),
                    dots[2].map(|v| 100.0 * v),
                    dots[3].map(|v| 100.0 * v),
                    dots[4].map(|v| 100.0 * v),
                    d.robots
                        .iter()
                        .filter(|x| x.team == t.team)
                        .map(|x| (x.role, x.pitch_mm.map(|v| v.round()), x.confidence))
                        .collect::<Vec<_>>()
                );
            }
        }
    }
    let s = game.summary();
    println!(
        "seed {seed} {duration} s: {truth_n} robots in truth, {miss_n} missed ({:.2}% found); summary robot rate {:.4}",
        100.0 * (1.0 - miss_n as f64 / truth_n as f64),
        s.vision.robot_detection_rate
    );
    println!("{hidden_frames} frames with a hidden plate");
    println!("largest hidden share of a dot (computed): robot-frames, found");
    for (k, b) in bins.iter().enumerate() {
        let lo = if k == 0 { -1.0 } else { BINS[k - 1] };
        println!(
            "  ({:>5.0}%, {:>3.0}%]: {:5} {:5} ({:.1}%)",
            100.0 * lo,
            100.0 * BINS[k],
            b[0],
            b[1],
            100.0 * b[1] as f64 / b[0].max(1) as f64
        );
    }
    for (k, v) in &causes {
        println!("{v:6}  {k}");
    }
}

/// Per dot of robot `i` (odd, the three role dots counter-clockwise from
/// it, centre): the share of its pixels another robot's plate covers, and
/// the share its chassis or arms cover (noise-free renders; a pixel is
/// covered when the frame differs there from robot `i` drawn alone).
fn dot_cover(
    scene: &Scene,
    i: usize,
    render: &RenderParams,
    with_body: &mut Renderer,
) -> [[f64; 2]; 5] {
    let mut plates_only = Renderer::new(RenderParams {
        noise_sigma: 0.0,
        draw_chassis: false,
        ..render.clone()
    })
    .unwrap();
    let r = scene.robots[i];
    let solo = Scene {
        robots: vec![r],
        ball: None,
    };
    let all = Scene {
        robots: scene.robots.clone(),
        ball: None,
    };
    let (solo_p, _) = plates_only.render(&solo);
    let (all_p, _) = plates_only.render(&all);
    let (solo_b, _) = with_body.render(&solo);
    let (all_b, _) = with_body.render(&all);
    let g = with_body.geometry().clone();
    let w = render.width as usize;
    let h = render.height as usize;
    let c = g.pitch_to_px(r.mm);
    let mut n = [0usize; 5];
    let mut by_plate = [0usize; 5];
    let mut by_body = [0usize; 5];
    let diff = |a: &[u8], b: &[u8], o: usize| {
        (0..3)
            .map(|k| (a[o + k] as i32 - b[o + k] as i32).abs())
            .max()
            .unwrap()
    };
    let (fx, fy) = (r.heading.cos(), r.heading.sin());
    for y in (c[1] as i64 - 25).max(0)..(c[1] as i64 + 25).min(h as i64) {
        for x in (c[0] as i64 - 25).max(0)..(c[0] as i64 + 25).min(w as i64) {
            let q = g.px_to_pitch([x as f64, y as f64]);
            let (dx, dy) = (q[0] - r.mm[0], q[1] - r.mm[1]);
            let u = dx * fx + dy * fy;
            let v = -dx * fy + dy * fx;
            let mut which = None;
            if (u * u + v * v).sqrt() < 25.0 - 3.0 {
                which = Some(4);
            }
            for k in 0..4 {
                let a = 0.75 * std::f64::consts::PI + k as f64 * std::f64::consts::FRAC_PI_2;
                let (pu, pv) = (55.0 * a.cos(), 55.0 * a.sin());
                if ((u - pu).powi(2) + (v - pv).powi(2)).sqrt() < 22.5 - 3.0 {
                    which = Some(k);
                }
            }
            let Some(k) = which else { continue };
            let o = (y as usize * w + x as usize) * 3;
            n[k] += 1;
            if diff(&all_p, &solo_p, o) > 8 {
                by_plate[k] += 1;
            } else if diff(&all_b, &solo_b, o) > 8 {
                by_body[k] += 1;
            }
        }
    }
    std::array::from_fn(|k| {
        let n = n[k].max(1) as f64;
        [by_plate[k] as f64 / n, by_body[k] as f64 / n]
    })
}
