//! `touchline sim render` end to end.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_touchline"))
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("touchline-cli-sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(cmd: &mut Command) -> (Output, String, String) {
    let out = cmd.output().unwrap();
    let so = String::from_utf8_lossy(&out.stdout).into_owned();
    let se = String::from_utf8_lossy(&out.stderr).into_owned();
    (out, so, se)
}

#[test]
fn render_writes_frames_truth_and_calibration_deterministically() {
    let a = tmpdir("a");
    let b = tmpdir("b");
    for d in [&a, &b] {
        let (out, so, se) = run(bin()
            .args(["sim", "render", "--seed", "7", "--frames", "3", "--out"])
            .arg(d));
        assert!(out.status.success(), "{so} {se}");
        assert!(so.contains("wrote 3 frames"), "{so}");
    }
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("truth.json")).unwrap()).unwrap();
    let list = truth.as_array().unwrap();
    assert_eq!(list.len(), 3);
    for (k, f) in list.iter().enumerate() {
        let name = f["image"].as_str().unwrap();
        assert_eq!(name, format!("{k:04}.png"));
        let png = std::fs::read(a.join(name)).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert_eq!(
            png,
            std::fs::read(b.join(name)).unwrap(),
            "same seed, same frame"
        );
        for r in f["robots"].as_array().unwrap() {
            assert!(["yellow", "blue"].contains(&r["team"].as_str().unwrap()));
            assert!(["pink", "green"].contains(&r["role"].as_str().unwrap()));
            assert_eq!(r["px"].as_array().unwrap().len(), 2);
            let h = r["heading_deg"].as_f64().unwrap();
            assert!((0.0..360.0).contains(&h));
            assert_eq!(r["pitch_mm"].as_array().unwrap().len(), 2);
        }
        assert!(f["ball"].is_null() || f["ball"]["px"].is_array());
    }
    let cal = vision::Calibration::load(&a.join("calibration.toml")).unwrap();
    assert!(cal.pitch.corners_px.is_some());
    assert_eq!(
        std::fs::read(a.join("truth.json")).unwrap(),
        std::fs::read(b.join("truth.json")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn bad_render_arguments_are_clear_errors() {
    let d = tmpdir("bad");
    let (out, _, se) = run(bin()
        .args(["sim", "render", "--frames", "0", "--out"])
        .arg(&d));
    assert!(!out.status.success());
    assert!(se.contains("frames"), "{se}");
    let (out, _, se) = run(bin()
        .args(["sim", "render", "--frames", "1", "--width", "10", "--out"])
        .arg(&d));
    assert!(!out.status.success());
    assert!(se.contains("frame size"), "{se}");
    let (out, _, se) = run(bin()
        .args(["sim", "render", "--frames", "1", "--cast", "1,2", "--out"])
        .arg(&d));
    assert!(!out.status.success());
    assert!(se.contains("R,G,B"), "{se}");
    // the output path is an existing file
    std::fs::write(&d, b"x").unwrap();
    let (out, _, se) = run(bin()
        .args(["sim", "render", "--frames", "1", "--out"])
        .arg(&d));
    assert!(!out.status.success());
    assert!(se.contains("not a directory"), "{se}");
    assert!(!se.contains("panicked"), "{se}");
    // a directory that cannot be created (its parent is a file): the OS
    // error said once
    let (out, _, se) = run(bin()
        .args(["sim", "render", "--frames", "1", "--out"])
        .arg(d.join("sub")));
    assert!(!out.status.success());
    assert!(se.contains("cannot create output directory"), "{se}");
    assert_eq!(se.matches("(os error").count(), 1, "{se}");
    let _ = std::fs::remove_file(&d);
}
