//! Renderer: geometry contract with vision, plate colours and heading,
//! options, determinism.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::render::rgb_to_hsv;
use sim::{RenderParams, Renderer, Scene, SceneRobot, random_scene};
use vision::{Calibration, ColourName, Geometry, Role, Team};

fn quiet() -> RenderParams {
    RenderParams {
        noise_sigma: 0.0,
        ..RenderParams::default()
    }
}

fn four_robots() -> Scene {
    let r = |team, role, mm, deg: f64| SceneRobot {
        team,
        role,
        mm,
        heading: deg.to_radians(),
        grabber_opening: 1.0,
    };
    Scene {
        robots: vec![
            r(Team::Yellow, Role::Pink, [400.0, 300.0], 10.0),
            r(Team::Yellow, Role::Green, [1500.0, 1100.0], 100.0),
            r(Team::Blue, Role::Pink, [2700.0, 1950.0], 200.0),
            r(Team::Blue, Role::Green, [2000.0, 600.0], 300.0),
        ],
        ball: Some([1000.0, 1500.0]),
    }
}

fn class_at(cal: &Calibration, rgb: &[u8], w: usize, x: usize, y: usize) -> Option<ColourName> {
    let i = (y * w + x) * 3;
    let [h, s, v] = rgb_to_hsv([rgb[i] as f32, rgb[i + 1] as f32, rgb[i + 2] as f32]);
    ColourName::ALL.into_iter().find(|c| {
        cal.colour(*c)
            .contains(h.round() as u16, s.round() as u16, v.round() as u16)
    })
}

#[test]
fn the_calibration_maps_truth_pixels_back_to_the_pitch_exactly() {
    let mut r = Renderer::new(RenderParams::default()).unwrap();
    // through the TOML text, as vision would read it
    let text = r.calibration().to_toml_string();
    let cal = Calibration::from_toml_str(&text, "sim").unwrap();
    let g = Geometry::new(&cal).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..20 {
        let scene = random_scene(&mut rng);
        let (_, truth) = r.render(&scene);
        for t in &truth.robots {
            let back = g.px_to_pitch(t.px);
            assert!(
                (back[0] - t.pitch_mm[0]).abs() < 1e-3 && (back[1] - t.pitch_mm[1]).abs() < 1e-3
            );
        }
        if let Some(b) = &truth.ball {
            let back = g.px_to_pitch(b.px);
            assert!(
                (back[0] - b.pitch_mm[0]).abs() < 1e-3 && (back[1] - b.pitch_mm[1]).abs() < 1e-3
            );
        }
    }
    // the floor corners are inside the frame, about 5 mm per pixel
    let c = cal.corners_px();
    assert!(
        c.iter()
            .all(|p| p[0] > 0.0 && p[0] < 639.0 && p[1] > 0.0 && p[1] < 479.0)
    );
    let mm_per_px = 3000.0 / (c[1][0] - c[0][0]);
    assert!((4.5..6.5).contains(&mm_per_px), "{mm_per_px}");
}

#[test]
fn plates_have_the_right_colours_and_the_odd_dot_gives_the_heading() {
    let mut r = Renderer::new(quiet()).unwrap();
    let cal = r.calibration().clone();
    let scene = four_robots();
    let (rgb, truth) = r.render(&scene);
    assert_eq!(truth.robots.len(), 4);
    for (s, t) in scene.robots.iter().zip(&truth.robots) {
        let (cx, cy) = (t.px[0].round() as usize, t.px[1].round() as usize);
        let team = match s.team {
            Team::Yellow => ColourName::Yellow,
            Team::Blue => ColourName::Blue,
        };
        assert_eq!(class_at(&cal, &rgb, 640, cx, cy), Some(team), "{t:?}");
        let (many, odd) = match s.role {
            Role::Pink => (ColourName::Pink, ColourName::Green),
            Role::Green => (ColourName::Green, ColourName::Pink),
        };
        // the 40 x 40 window of the spec
        let (mut n_many, mut n_odd, mut sx, mut sy) = (0, 0, 0.0, 0.0);
        for y in cy - 20..cy + 20 {
            for x in cx - 20..cx + 20 {
                match class_at(&cal, &rgb, 640, x, y) {
                    Some(c) if c == many => n_many += 1,
                    Some(c) if c == odd => {
                        n_odd += 1;
                        sx += x as f64;
                        sy += y as f64;
                    }
                    _ => {}
                }
            }
        }
        assert!(n_many > 2 * n_odd && n_odd > 20, "{t:?}: {n_many} {n_odd}");
        let (ox, oy) = (sx / n_odd as f64, sy / n_odd as f64);
        let h = ((-(t.px[1] - oy)).atan2(t.px[0] - ox).to_degrees() + 45.0).rem_euclid(360.0);
        let err = ((h - t.heading_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
        assert!(err < 3.0, "{t:?}: heading from the rendered odd dot {h}");
        // the screen heading is the pitch heading, bent a little by the lens
        // towards the corners
        let pitch_deg = s.heading.to_degrees().rem_euclid(360.0);
        let err = ((pitch_deg - t.heading_deg + 540.0).rem_euclid(360.0) - 180.0).abs();
        assert!(err < 5.0, "{t:?} vs pitch heading {pitch_deg}");
    }
    let b = truth.ball.unwrap();
    assert_eq!(
        class_at(
            &cal,
            &rgb,
            640,
            b.px[0].round() as usize,
            b.px[1].round() as usize
        ),
        Some(ColourName::Red)
    );
}

#[test]
fn nothing_on_an_empty_noisy_pitch_matches_a_colour_threshold() {
    let mut r = Renderer::new(RenderParams::default()).unwrap();
    let cal = r.calibration().clone();
    let (rgb, truth) = r.render(&Scene::default());
    assert!(truth.robots.is_empty() && truth.ball.is_none());
    let g = Geometry::new(&cal).unwrap();
    let mut hits = 0;
    for y in 0..480 {
        for x in 0..640 {
            let q = g.px_to_pitch([x as f64, y as f64]);
            if sim::pitch::on_floor(q, 0.0) && class_at(&cal, &rgb, 640, x, y).is_some() {
                hits += 1;
            }
        }
    }
    assert_eq!(hits, 0);
}

#[test]
fn brightness_cast_noise_and_size_options_work() {
    let mean = |p: RenderParams| {
        let mut r = Renderer::new(p).unwrap();
        let (rgb, _) = r.render(&Scene::default());
        let mut m = [0.0f64; 3];
        for px in rgb.chunks(3) {
            for k in 0..3 {
                m[k] += px[k] as f64;
            }
        }
        m.map(|v| v / (rgb.len() / 3) as f64)
    };
    let base = mean(quiet());
    let dark = mean(RenderParams {
        brightness: 0.55,
        ..quiet()
    });
    for k in 0..3 {
        assert!((dark[k] / base[k] - 0.55).abs() < 0.02, "{base:?} {dark:?}");
    }
    let blue = mean(RenderParams {
        colour_cast: [0.8, 1.0, 1.2],
        ..quiet()
    });
    assert!(blue[2] / base[2] > 1.15 && blue[0] / base[0] < 0.85);
    // noise changes pixels, not the mean
    let mut r = Renderer::new(RenderParams::default()).unwrap();
    let mut q = Renderer::new(quiet()).unwrap();
    let (a, _) = r.render(&Scene::default());
    let (b, _) = q.render(&Scene::default());
    let diff = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert!(diff > a.len() / 2);
    let big = Renderer::new(RenderParams {
        width: 1280,
        height: 960,
        ..quiet()
    })
    .unwrap();
    assert_eq!(big.background().len(), 1280 * 960 * 3);
    let c = big.calibration().corners_px();
    assert!(c[1][0] > 1100.0);
}

#[test]
fn the_same_seed_renders_the_same_frames() {
    let frames = |seed| {
        let mut r = Renderer::new(RenderParams {
            seed,
            ..RenderParams::default()
        })
        .unwrap();
        let s = four_robots();
        (0..3).map(|_| r.render(&s).0).collect::<Vec<_>>()
    };
    let a = frames(5);
    assert_eq!(a, frames(5));
    assert_ne!(a[0], a[1], "noise differs frame to frame");
    assert_ne!(a, frames(6));
}

#[test]
fn bad_render_parameters_are_errors() {
    for p in [
        RenderParams {
            width: 0,
            ..RenderParams::default()
        },
        RenderParams {
            noise_sigma: f32::NAN,
            ..RenderParams::default()
        },
        RenderParams {
            brightness: -1.0,
            ..RenderParams::default()
        },
        RenderParams {
            colour_cast: [1.0, 9.0, 1.0],
            ..RenderParams::default()
        },
    ] {
        assert!(Renderer::new(p).is_err());
    }
}

#[test]
fn a_robots_arms_do_not_hide_a_neighbours_plate() {
    // robot a's open right arm (50-90 mm ahead, 80 mm aside) reaches under
    // b's plate: plates are on top, so the order the robots are drawn in
    // changes nothing, and b's plate is what it is alone
    let r = |mm, deg: f64, team, role| SceneRobot {
        team,
        role,
        mm,
        heading: deg.to_radians(),
        grabber_opening: 1.0,
    };
    let a = r([1000.0, 1000.0], 0.0, Team::Yellow, Role::Pink);
    let b = r([1150.0, 1080.0], 90.0, Team::Blue, Role::Green);
    let mut rd = Renderer::new(quiet()).unwrap();
    let ab = rd.render(&Scene {
        robots: vec![a, b],
        ball: None,
    });
    let ba = rd.render(&Scene {
        robots: vec![b, a],
        ball: None,
    });
    assert_eq!(ab.0, ba.0, "the drawing order shows");
    let alone = rd.render(&Scene {
        robots: vec![b],
        ball: None,
    });
    // b's plate: pixels within 60 mm of its centre (its square is 135 mm)
    let px = ab.1.robots[1].px;
    let w = 640usize;
    let mm_per_px = 3000.0 / 500.0;
    let reach = (60.0 / mm_per_px) as i64;
    let mut compared = 0;
    for dy in -reach..=reach {
        for dx in -reach..=reach {
            let (x, y) = (px[0].round() as i64 + dx, px[1].round() as i64 + dy);
            let o = (y as usize * w + x as usize) * 3;
            assert_eq!(ab.0[o..o + 3], alone.0[o..o + 3], "b's plate at ({x}, {y})");
            compared += 1;
        }
    }
    assert!(compared > 100);
}
