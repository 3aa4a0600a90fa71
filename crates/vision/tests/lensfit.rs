//! Camera calibration: chessboard detection and the lens fit, on synthetic
//! renders through a known camera and on the real 2016 chessboard frames.

use std::path::{Path, PathBuf};

use vision::CameraModel;
use vision::lensfit::{
    FitOptions, GreyImage, PatternSize, Pose, board_points, calibrate, find_chessboard, project,
};

const PATTERN: PatternSize = PatternSize::BOARD_9X6;

fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

fn chessboard_files() -> Vec<PathBuf> {
    let dir = shared().join("data/chessboards");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    v.sort();
    v
}

/// The 2016 camera of REFERENCE.md.
fn camera_2016() -> CameraModel {
    CameraModel {
        fx: 430.49,
        fy: 441.06,
        cx: 335.19,
        cy: 242.62,
        k1: -0.1566,
        k2: 0.0474,
        p1: 0.0040,
        p2: -0.0006,
        k3: -0.0087,
    }
}

fn rot(axis: [f64; 3], deg: f64) -> [f64; 3] {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let a = deg.to_radians();
    [axis[0] / n * a, axis[1] / n * a, axis[2] / n * a]
}

/// Render a 9 x 6-square board (square = 1 unit, corner (i, j) of the
/// pattern at (i, j); white margin of half a square) seen through `cam` at
/// `pose`, on a mid-grey background, 4 x 4 supersampled, with a little
/// deterministic noise. The ray of each raw pixel comes from undistorting
/// it, so the image is what the model predicts.
fn render(cam: &CameraModel, pose: &Pose, w: usize, h: usize) -> GreyImage {
    let r = rodrigues(pose.rvec);
    let t = pose.tvec;
    let background = 120.0f32;
    let mut data = vec![background; w * h];
    // only pixels near the board's outline need rays
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for k in 0..=40 {
        let s = k as f64 / 40.0;
        for p in [
            [-1.5 + 10.0 * s, -1.5],
            [-1.5 + 10.0 * s, 5.5],
            [-1.5, -1.5 + 7.0 * s],
            [8.5, -1.5 + 7.0 * s],
        ] {
            if let Some(q) = project(cam, pose, p) {
                x0 = x0.min(q[0]);
                y0 = y0.min(q[1]);
                x1 = x1.max(q[0]);
                y1 = y1.max(q[1]);
            }
        }
    }
    let clampx = |v: f64| (v.max(0.0) as usize).min(w - 1);
    let clampy = |v: f64| (v.max(0.0) as usize).min(h - 1);
    let nrm = [r[0][2], r[1][2], r[2][2]];
    let dist = nrm[0] * t[0] + nrm[1] * t[1] + nrm[2] * t[2];
    for y in clampy(y0 - 3.0)..=clampy(y1 + 3.0) {
        for x in clampx(x0 - 3.0)..=clampx(x1 + 3.0) {
            let mut acc = 0.0;
            for sy in 0..4 {
                for sx in 0..4 {
                    let ideal = cam.undistort_px([
                        x as f64 - 0.375 + 0.25 * sx as f64,
                        y as f64 - 0.375 + 0.25 * sy as f64,
                    ]);
                    let d = [
                        (ideal[0] - cam.cx) / cam.fx,
                        (ideal[1] - cam.cy) / cam.fy,
                        1.0,
                    ];
                    // board plane: n . X = n . t, n = third column of R
                    let denom = nrm[0] * d[0] + nrm[1] * d[1] + nrm[2] * d[2];
                    let mut v = background;
                    let s = dist / denom;
                    if denom.abs() > 1e-9 && s > 0.0 {
                        let pc = [d[0] * s - t[0], d[1] * s - t[1], d[2] * s - t[2]];
                        // board coordinates: R^T (P - t)
                        let bx = r[0][0] * pc[0] + r[1][0] * pc[1] + r[2][0] * pc[2];
                        let by = r[0][1] * pc[0] + r[1][1] * pc[1] + r[2][1] * pc[2];
                        if (-1.5..8.5).contains(&bx) && (-1.5..5.5).contains(&by) {
                            v = 235.0;
                            let dark = (bx.floor() as i64 + by.floor() as i64).rem_euclid(2) == 0;
                            if (-1.0..8.0).contains(&bx) && (-1.0..5.0).contains(&by) && dark {
                                v = 25.0;
                            }
                        }
                    }
                    acc += v;
                }
            }
            data[y * w + x] = acc / 16.0;
        }
    }
    let mut seed: u32 = 12345;
    for v in &mut data {
        seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
        let n = ((seed >> 16) & 0xff) as f32 / 255.0 - 0.5;
        *v = (*v + 6.0 * n).clamp(0.0, 255.0).round();
    }
    GreyImage {
        width: w,
        height: h,
        data,
    }
}

fn rodrigues(w: [f64; 3]) -> [[f64; 3]; 3] {
    let th = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    if th < 1e-12 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let k = [w[0] / th, w[1] / th, w[2] / th];
    let (s, c) = th.sin_cos();
    let v = 1.0 - c;
    [
        [
            c + k[0] * k[0] * v,
            k[0] * k[1] * v - k[2] * s,
            k[0] * k[2] * v + k[1] * s,
        ],
        [
            k[1] * k[0] * v + k[2] * s,
            c + k[1] * k[1] * v,
            k[1] * k[2] * v - k[0] * s,
        ],
        [
            k[2] * k[0] * v - k[1] * s,
            k[2] * k[1] * v + k[0] * s,
            c + k[2] * k[2] * v,
        ],
    ]
}

/// Synthetic views: boards about 25 to 30 units away (squares of about 15
/// to 20 px), tilted up to 35 degrees, spread over the image.
fn synthetic_poses() -> Vec<Pose> {
    let z = 26.0;
    let specs: [([f64; 3], f64, [f64; 2]); 10] = [
        ([1.0, 0.0, 0.0], 30.0, [-12.0, -8.0]),
        ([0.0, 1.0, 0.0], 30.0, [4.0, -8.0]),
        ([1.0, 1.0, 0.0], -35.0, [-12.0, 4.0]),
        ([1.0, -1.0, 0.2], 30.0, [4.0, 4.0]),
        ([0.0, 0.0, 1.0], 20.0, [-4.0, -3.0]),
        ([1.0, 0.3, 0.0], -25.0, [-18.0, -3.0]),
        ([0.2, 1.0, 0.0], -30.0, [10.0, -2.0]),
        ([1.0, 0.0, 0.5], 35.0, [-5.0, -12.0]),
        ([0.5, 1.0, 0.0], 25.0, [-6.0, 8.0]),
        ([1.0, 1.0, 1.0], 20.0, [9.0, 7.0]),
    ];
    specs
        .iter()
        .map(|&(axis, deg, [tx, ty])| Pose {
            rvec: rot(axis, deg),
            tvec: [tx, ty, z],
        })
        .collect()
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// How far apart two models put the undistorted positions of the raw
/// pixels (every 20 px in the ranges), after the best homography from one
/// set to the other: what changes for positions on a plane (the pitch)
/// once each model gets its own pitch homography. Pixels.
fn worst_plane_difference(
    a: &CameraModel,
    b: &CameraModel,
    xs: std::ops::RangeInclusive<usize>,
    ys: std::ops::RangeInclusive<usize>,
) -> f64 {
    let mut pa = Vec::new();
    let mut pb = Vec::new();
    for y in ys.step_by(20) {
        for x in xs.clone().step_by(20) {
            let p = [x as f64, y as f64];
            pa.push(a.undistort_px(p));
            pb.push(b.undistort_px(p));
        }
    }
    let h = vision::lensfit::fit::homography(&pb, &pa).expect("homography");
    pa.iter()
        .zip(&pb)
        .map(|(p, q)| {
            let w = h[2][0] * q[0] + h[2][1] * q[1] + h[2][2];
            let u = (h[0][0] * q[0] + h[0][1] * q[1] + h[0][2]) / w;
            let v = (h[1][0] * q[0] + h[1][1] * q[1] + h[1][2]) / w;
            (u - p[0]).hypot(v - p[1])
        })
        .fold(0.0, f64::max)
}

/// In a module named `lensfit` so that `cargo test -p vision lensfit` runs
/// them.
mod lensfit {
    use super::*;

    #[test]
    fn synthetic_board_is_detected_in_order_and_sub_pixel() {
        let cam = camera_2016();
        let object = board_points(PATTERN, 1.0);
        // some of the views, and the board turned in its plane by 90, 180 and
        // 270 degrees: the order must follow the board, not the image
        let mut poses: Vec<Pose> = synthetic_poses().into_iter().take(4).collect();
        for (deg, t) in [
            (90.0, [2.0, -4.0, 26.0]),
            (180.0, [4.0, 2.0, 26.0]),
            (270.0, [-2.0, 4.0, 26.0]),
        ] {
            poses.push(Pose {
                rvec: rot([0.1, 0.0, 1.0], deg),
                tvec: t,
            });
        }
        for (k, pose) in poses.iter().enumerate() {
            let img = render(&cam, pose, 640, 480);
            let found = find_chessboard(&img, PATTERN).unwrap_or_else(|e| panic!("view {k}: {e}"));
            assert_eq!(found.len(), 40);
            let mut worst = 0.0f64;
            for (p, o) in found.iter().zip(&object) {
                let truth = project(&cam, pose, *o).unwrap();
                worst = worst.max((p[0] - truth[0]).hypot(p[1] - truth[1]));
            }
            eprintln!("synthetic view {k}: worst corner error {worst:.3} px");
            if std::env::var("LENSFIT_DEBUG").is_ok() {
                for (p, o) in found.iter().zip(&object) {
                    let t = project(&cam, pose, *o).unwrap();
                    eprint!("({:+.2},{:+.2}) ", p[0] - t[0], p[1] - t[1]);
                }
                eprintln!();
            }
            assert!(worst < 0.25, "view {k}: worst corner error {worst:.3} px");
        }
    }

    #[test]
    fn synthetic_fit_recovers_the_camera() {
        let cam = camera_2016();
        let object = board_points(PATTERN, 1.0);
        let poses = synthetic_poses();
        let views: Vec<Vec<[f64; 2]>> = poses
            .iter()
            .enumerate()
            .map(|(k, pose)| {
                let img = render(&cam, pose, 640, 480);
                find_chessboard(&img, PATTERN).unwrap_or_else(|e| panic!("view {k}: {e}"))
            })
            .collect();
        let fit = calibrate(&object, &views, 640, 480, &FitOptions::default()).unwrap();
        let c = fit.camera;
        eprintln!("synthetic fit: {c:?} rms {:.4}", fit.rms);
        assert!(fit.rms < 0.15, "rms {}", fit.rms);
        // tilted views pin the focal length down
        assert!(fit.std_dev[0] < 0.01 * c.fx, "fx +- {}", fit.std_dev[0]);
        assert!((c.fx - cam.fx).abs() < 0.01 * cam.fx, "fx {}", c.fx);
        assert!((c.fy - cam.fy).abs() < 0.01 * cam.fy, "fy {}", c.fy);
        assert!((c.cx - cam.cx).abs() < 3.0, "cx {}", c.cx);
        assert!((c.cy - cam.cy).abs() < 3.0, "cy {}", c.cy);
        assert!((c.k1 - cam.k1).abs() < 0.02, "k1 {}", c.k1);
        // the model as a whole, over the part of the image the views cover
        let worst = worst_plane_difference(&cam, &c, 80..=560, 60..=420);
        eprintln!("worst plane difference {worst:.3} px");
        assert!(
            worst < 0.5,
            "positions on a plane differ by up to {worst:.2} px"
        );
    }

    #[test]
    fn fit_on_exact_points_is_exact() {
        // no detection in the loop: the fit alone must reach the true model
        let cam = camera_2016();
        let object = board_points(PATTERN, 1.0);
        let views: Vec<Vec<[f64; 2]>> = synthetic_poses()
            .iter()
            .map(|p| {
                object
                    .iter()
                    .map(|o| project(&cam, p, *o).unwrap())
                    .collect()
            })
            .collect();
        let fit = calibrate(&object, &views, 640, 480, &FitOptions::default()).unwrap();
        let c = fit.camera;
        assert!(fit.rms < 1e-6, "rms {}", fit.rms);
        for (a, b) in [
            (c.fx, cam.fx),
            (c.fy, cam.fy),
            (c.cx, cam.cx),
            (c.cy, cam.cy),
            (c.k1, cam.k1),
            (c.k2, cam.k2),
            (c.p1, cam.p1),
            (c.p2, cam.p2),
            (c.k3, cam.k3),
        ] {
            assert!((a - b).abs() < 1e-4 * b.abs().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn held_focal_and_k3_stay_put() {
        let cam = CameraModel {
            k3: 0.0,
            ..camera_2016()
        };
        let object = board_points(PATTERN, 1.0);
        let views: Vec<Vec<[f64; 2]>> = synthetic_poses()
            .iter()
            .map(|p| {
                object
                    .iter()
                    .map(|o| project(&cam, p, *o).unwrap())
                    .collect()
            })
            .collect();
        let mut o = FitOptions {
            focal: Some([cam.fx, cam.fy]),
            ..FitOptions::default()
        };
        o.fixed[8] = true;
        let fit = calibrate(&object, &views, 640, 480, &o).unwrap();
        let c = fit.camera;
        assert_eq!((c.fx, c.fy, c.k3), (cam.fx, cam.fy, 0.0));
        assert_eq!(
            (fit.std_dev[0], fit.std_dev[1], fit.std_dev[8]),
            (0.0, 0.0, 0.0)
        );
        assert!(fit.rms < 1e-6, "rms {}", fit.rms);
        assert!(
            (c.cx - cam.cx).abs() < 1e-4 && (c.k1 - cam.k1).abs() < 1e-6,
            "{c:?}"
        );
        o.focal = Some([-1.0, 400.0]);
        assert!(calibrate(&object, &views, 640, 480, &o).is_err());
    }

    #[test]
    fn blank_and_partial_images_report_no_board() {
        let blank = GreyImage {
            width: 640,
            height: 480,
            data: vec![128.0; 640 * 480],
        };
        let e = find_chessboard(&blank, PATTERN).unwrap_err();
        assert!(e.to_string().contains("no chessboard"), "{e}");
        let short = GreyImage {
            width: 640,
            height: 480,
            data: vec![0.0; 100],
        };
        let e = find_chessboard(&short, PATTERN).unwrap_err();
        assert!(e.to_string().contains("buffer"), "{e}");
        let tiny = GreyImage::from_luma8(8, 8, &[0; 64]).unwrap();
        assert!(find_chessboard(&tiny, PATTERN).is_err());
        // a board with two of its corner columns off the image
        let cam = camera_2016();
        let pose = Pose {
            rvec: [0.0, 0.0, 0.0],
            tvec: [-24.0, -3.0, 26.0],
        };
        let object = board_points(PATTERN, 1.0);
        let outside = object
            .iter()
            .filter(|o| project(&cam, &pose, **o).unwrap()[0] < 0.0)
            .count();
        assert!(
            (5..40).contains(&outside),
            "{outside} corners outside the image"
        );
        let img = render(&cam, &pose, 640, 480);
        let e = find_chessboard(&img, PATTERN).unwrap_err();
        assert!(e.to_string().contains("no chessboard"), "{e}");
    }

    #[test]
    fn too_few_views_is_an_error() {
        let object = board_points(PATTERN, 1.0);
        let e = calibrate(
            &object,
            &[object.clone(), object.clone()],
            640,
            480,
            &FitOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("at least 3"), "{e}");
    }

    #[test]
    fn real_frames_detect_and_fit() {
        let files = chessboard_files();
        assert!(files.len() >= 40, "{} chessboard images", files.len());
        let t = std::time::Instant::now();
        let cal =
            vision::lensfit::calibrate_images(&files, PATTERN, &FitOptions::default()).unwrap();
        let elapsed = t.elapsed();
        for im in &cal.images {
            if let Err(e) = &im.corners {
                eprintln!("skipped {}: {e}", im.path.display());
            }
        }
        let c = cal.fit.camera;
        let worst_view = cal.fit.per_view_rms.iter().copied().fold(0.0, f64::max);
        let old = camera_2016();
        let plane = worst_plane_difference(&old, &c, 20..=620, 20..=460);
        eprintln!(
            "real frames: {}/{} boards, rms {:.4} px (worst view {worst_view:.3}), {c:?}, {elapsed:.2?}; \
             vs 2016: plane positions differ by up to {plane:.2} px",
            cal.used.len(),
            files.len(),
            cal.fit.rms,
        );
        // every sample frame has its board found
        assert_eq!(cal.used.len(), files.len());
        // ... in the documented order: (i, j) right-handed on screen, and the
        // square beyond corner (0, 0) dark (lighter squares beside it)
        for im in &cal.images {
            let c = im.corners.as_ref().unwrap();
            let n = PATTERN.cols;
            let (o, di, dj) = (c[0], sub(c[1], c[0]), sub(c[n], c[0]));
            assert!(di[0] * dj[1] - di[1] * dj[0] > 0.0, "{}", im.path.display());
            let grey = vision::lensfit::load_grey(&im.path).unwrap();
            let at = |a: f64, b: f64| {
                grey.sample(o[0] + a * di[0] + b * dj[0], o[1] + a * di[1] + b * dj[1])
            };
            let beyond = at(-0.5, -0.5);
            let beside = (at(0.5, -0.5) + at(-0.5, 0.5)) / 2.0;
            assert!(
                beyond + 40.0 < beside,
                "{}: {beyond} vs {beside}",
                im.path.display()
            );
        }
        assert!(cal.fit.rms < 0.3, "rms {}", cal.fit.rms);
        assert!(worst_view < 0.4, "worst view rms {worst_view}");
        // A sane model, near the 2016 team's fit of (we think) the same
        // frames. The focal length is loosely determined by these views (see
        // below) and k1, k2 follow it (the distortion in pixels goes with
        // k1 / f^2), so every parameter is compared within 3 standard
        // deviations of the fit, and the model as a whole through the
        // positions it gives on a plane.
        let sd = cal.fit.std_dev;
        let bounds = [150.0, 150.0, 10.0, 10.0, 0.15, 0.1, 0.005, 0.005, 0.05];
        let got = [c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.p1, c.p2, c.k3];
        let want = [
            old.fx, old.fy, old.cx, old.cy, old.k1, old.k2, old.p1, old.p2, old.k3,
        ];
        for i in 0..9 {
            assert!(
                sd[i] > 0.0 && sd[i] < bounds[i],
                "parameter {i}: +- {}",
                sd[i]
            );
            assert!(
                (got[i] - want[i]).abs() < 3.0 * sd[i],
                "parameter {i}: {} vs 2016 {} (+- {})",
                got[i],
                want[i],
                sd[i]
            );
        }
        assert!(
            ((c.fy / c.fx) - (old.fy / old.fx)).abs() < 0.005,
            "aspect {}",
            c.fy / c.fx
        );
        let k1_px = |m: &CameraModel| m.k1 / (m.fx * m.fx);
        assert!(
            (k1_px(&c) / k1_px(&old) - 1.0).abs() < 0.1,
            "k1 / fx^2: {} vs 2016 {}",
            k1_px(&c),
            k1_px(&old)
        );
        assert!(
            plane < 1.5,
            "positions on the pitch plane differ from the 2016 model's by {plane:.2} px"
        );

        // The views all lie on (nearly) one plane seen almost square on, so the
        // focal length is weakly determined: held at the 2016 value the fit is
        // almost as good.
        let views: Vec<Vec<[f64; 2]>> = cal
            .images
            .iter()
            .filter_map(|i| i.corners.clone().ok())
            .collect();
        let mut held = FitOptions {
            initial: Some(old),
            ..FitOptions::default()
        };
        held.fixed[0] = true;
        held.fixed[1] = true;
        let t = std::time::Instant::now();
        let fit_held = calibrate(&board_points(PATTERN, 1.0), &views, 640, 480, &held).unwrap();
        eprintln!("fit with fx, fy held: {:.2?}", t.elapsed());
        eprintln!("standard deviations of the free fit: {:?}", cal.fit.std_dev);
        eprintln!(
            "fx, fy held at the 2016 values: rms {:.5} px, {:?}",
            fit_held.rms, fit_held.camera
        );
        assert!(
            fit_held.rms >= cal.fit.rms - 1e-6,
            "the free fit is not the optimum"
        );
        assert!(fit_held.rms < cal.fit.rms + 0.002);
    }

    #[test]
    fn camera_section_is_written_keeping_the_rest() {
        let dir = std::env::temp_dir().join(format!("lensfit-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cam = vision::calibration::CameraConfig {
            width: 640,
            height: 480,
            fx: 452.80519,
            fy: 463.87,
            cx: 336.15,
            cy: 244.92,
            distortion: [-0.17, 0.045, 0.0034, -0.0011, -0.0025],
        };
        // missing file: created
        let fresh = dir.join("fresh.toml");
        let _ = std::fs::remove_file(&fresh);
        vision::lensfit::write_camera_section(&fresh, &cam).unwrap();
        let back = vision::Calibration::load(&fresh).unwrap();
        assert!((back.camera.fx - 452.8052).abs() < 1e-9 && back.camera.distortion[0] == -0.17);
        // existing file: other sections and keys kept
        let kept = dir.join("kept.toml");
        std::fs::write(
            &kept,
            "[camera]\nnote = \"lab\"\nfx = 1.0\n\n[plate]\nheading_offset_deg = 38\n\n[colours.red]\nmin = [170, 100, 80]\nmax = [190, 255, 255]\n\n[mine]\nx = 3\n",
        )
        .unwrap();
        vision::lensfit::write_camera_section(&kept, &cam).unwrap();
        let text = std::fs::read_to_string(&kept).unwrap();
        let table: toml::Table = text.parse().unwrap();
        assert_eq!(table["camera"]["note"].as_str(), Some("lab"));
        assert_eq!(table["mine"]["x"].as_integer(), Some(3));
        let back = vision::Calibration::load(&kept).unwrap();
        assert_eq!(back.plate.heading_offset_deg, 38.0);
        assert_eq!(back.colour(vision::ColourName::Red).min, [170, 100, 80]);
        assert_eq!((back.camera.width, back.camera.cy), (640, 244.92));
        // bad files: error, untouched
        for (name, bad) in [
            ("bad.toml", "[camera\nfx = 3"),
            ("notable.toml", "camera = 5\n"),
            ("invalid.toml", "[camera]\nfx = -1.0\n"),
        ] {
            let p = dir.join(name);
            std::fs::write(&p, bad).unwrap();
            let e = vision::lensfit::write_camera_section(&p, &cam).unwrap_err();
            assert!(e.to_string().contains(name), "{e}");
            assert_eq!(std::fs::read_to_string(&p).unwrap(), bad);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn image_errors_are_reported_per_image() {
        let dir = std::env::temp_dir().join(format!("lensfit-img-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let junk = dir.join("junk.png");
        std::fs::write(&junk, b"not a png").unwrap();
        let missing = dir.join("missing.png");
        let board = chessboard_files()[0].clone();
        let e =
            vision::lensfit::calibrate_images(&[], PATTERN, &FitOptions::default()).unwrap_err();
        assert!(e.to_string().contains("no images"), "{e}");
        let e = vision::lensfit::calibrate_images(
            &[junk.clone(), missing.clone(), board],
            PATTERN,
            &FitOptions::default(),
        )
        .unwrap_err();
        let vision::lensfit::LensfitError::TooFewBoards { found, images, .. } = e else {
            panic!("{e}");
        };
        assert_eq!(found, 1);
        assert!(
            images[0]
                .corners
                .as_ref()
                .unwrap_err()
                .contains("unreadable")
        );
        assert!(
            images[1]
                .corners
                .as_ref()
                .unwrap_err()
                .contains("unreadable")
        );
        assert!(images[2].corners.is_ok());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn real_frame_survives_dimming_noise_and_jpeg() {
        let path = chessboard_files()
            .into_iter()
            .find(|p| p.ends_with("s3000_9x6.png"))
            .expect("s3000_9x6.png");
        let clean = vision::lensfit::load_grey(&path).unwrap();
        let reference = find_chessboard(&clean, PATTERN).unwrap();
        let rgb = image::open(&path).unwrap().to_rgb8();
        let (w, h) = rgb.dimensions();
        let mut seed: u32 = 7;
        let mut noisy = rgb.clone();
        for p in noisy.pixels_mut() {
            for c in p.0.iter_mut() {
                seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
                let n = ((seed >> 16) & 0xff) as f32 / 255.0 - 0.5;
                *c = (*c as f32 * 0.55 + 16.0 * n).clamp(0.0, 255.0) as u8;
            }
        }
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 60)
            .encode_image(&noisy)
            .unwrap();
        let decoded = image::load_from_memory(&jpeg).unwrap().to_rgb8();
        let grey = GreyImage::from_rgb8(w as usize, h as usize, decoded.as_raw()).unwrap();
        let found = find_chessboard(&grey, PATTERN).expect("board in the dimmed, noisy JPEG");
        let worst = found
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
            .fold(0.0, f64::max);
        eprintln!("dimmed + noise + JPEG 60: corners within {worst:.3} px of the clean frame's");
        assert!(worst < 0.5, "corners moved by up to {worst:.3} px");
    }

    #[test]
    fn board_found_at_double_resolution() {
        // a real frame scaled to 1280 x 960 (squares about 36 px)
        let path = chessboard_files()
            .into_iter()
            .find(|p| p.ends_with("1000_9x6.png"))
            .expect("1000_9x6.png");
        let small = vision::lensfit::load_grey(&path).unwrap();
        let reference = find_chessboard(&small, PATTERN).unwrap();
        let (w, h) = (small.width * 2, small.height * 2);
        let mut data = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                // pixel centres: big (x, y) is small ((x - 0.5) / 2, (y - 0.5) / 2)
                data.push(small.sample((x as f64 - 0.5) / 2.0, (y as f64 - 0.5) / 2.0) as f32);
            }
        }
        let big = GreyImage {
            width: w,
            height: h,
            data,
        };
        let found = find_chessboard(&big, PATTERN).expect("board at 1280 x 960");
        let d: Vec<f64> = found
            .iter()
            .zip(&reference)
            .map(|(a, b)| ((a[0] + 0.5) / 2.0 - 0.5 - b[0]).hypot((a[1] + 0.5) / 2.0 - 0.5 - b[1]))
            .collect();
        let worst = d.iter().copied().fold(0.0, f64::max);
        let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
        eprintln!(
            "1280 x 960: corners {rms:.3} px rms, {worst:.3} px at worst (640 x 480 pixels) from the original's"
        );
        assert!(rms < 0.25 && worst < 0.6, "rms {rms}, worst {worst}");
    }
}
