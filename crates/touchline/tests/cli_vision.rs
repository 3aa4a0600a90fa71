//! `touchline vision detect` and `touchline calibrate colours` end to end,
//! on the real 2016 frames of `shared/data/frames`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_touchline"))
}

fn frames() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/frames")
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "touchline-cli-vision-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(cmd: &mut Command) -> (Output, String, String) {
    let out = cmd.output().unwrap();
    let so = String::from_utf8_lossy(&out.stdout).into_owned();
    let se = String::from_utf8_lossy(&out.stderr).into_owned();
    (out, so, se)
}

/// pitch1.png's labelled dots (labels.json): one click per colour.
const PITCH1_CLICKS: [&str; 5] = [
    "yellow=498,412",
    "blue=310,108",
    "pink=500,400",
    "green=488,411",
    "red=450,355",
];

fn calibrate_pitch1(cal: &Path) -> (Output, String, String) {
    let mut c = bin();
    c.args(["calibrate", "colours", "--calibration"])
        .arg(cal)
        .arg("--image")
        .arg(frames().join("pitch1.png"));
    for k in PITCH1_CLICKS {
        c.args(["--click", k]);
    }
    run(&mut c)
}

#[test]
fn calibrate_then_detect_pitch1_prints_the_contract_json() {
    let d = tmpdir("detect");
    let cal = d.join("cal.toml");
    let (out, so, se) = calibrate_pitch1(&cal);
    assert!(out.status.success(), "{so}{se}");
    for c in ["red", "yellow", "blue", "pink", "green"] {
        assert!(so.contains(&format!("{c}: min = [")), "{so}");
    }
    let (out, so, se) = run(bin()
        .args(["vision", "detect", "--calibration"])
        .arg(&cal)
        .arg(frames().join("pitch1.png"))
        .arg(frames().join("empty-pitch303.png")));
    assert!(out.status.success(), "{so}{se}");
    let lines: Vec<&str> = so.lines().collect();
    assert_eq!(lines.len(), 2, "{so}");
    // key order is part of the contract
    let l0 = lines[0];
    let order = [
        "\"image\"",
        "\"width\"",
        "\"height\"",
        "\"elapsed_us\"",
        "\"robots\"",
        "\"ball\"",
    ];
    let pos: Vec<usize> = order.iter().map(|k| l0.find(k).unwrap()).collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]), "{l0}");
    let v: serde_json::Value = serde_json::from_str(l0).unwrap();
    assert_eq!(v["width"], 640);
    assert_eq!(v["height"], 480);
    assert!(v["elapsed_us"].as_u64().is_some());
    let robots = v["robots"].as_array().unwrap();
    // labels: yellow pink at (498.2, 411.6) heading 43.9; blue green at
    // (310.2, 107.8) heading 337.1
    let find = |team: &str, role: &str| {
        robots
            .iter()
            .find(|r| r["team"] == team && r["role"] == role)
            .unwrap_or_else(|| panic!("no {team} {role} in {l0}"))
    };
    for (team, role, x, y, h) in [
        ("yellow", "pink", 498.2, 411.6, 43.9),
        ("blue", "green", 310.2, 107.8, 337.1),
    ] {
        let r = find(team, role);
        let px = r["px"].as_array().unwrap();
        let (rx, ry) = (px[0].as_f64().unwrap(), px[1].as_f64().unwrap());
        assert!(((rx - x).powi(2) + (ry - y).powi(2)).sqrt() <= 1.5, "{r}");
        let dh = (r["heading_deg"].as_f64().unwrap() - h).rem_euclid(360.0);
        assert!(dh.min(360.0 - dh) <= 8.0, "{r}");
        let c = r["confidence"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&c), "{r}");
        let keys: Vec<&String> = r.as_object().unwrap().keys().collect();
        assert_eq!(keys.len(), 6, "{r}");
        assert!(r["pitch_mm"].as_array().unwrap().len() == 2);
    }
    let ball = &v["ball"]["px"];
    let (bx, by) = (ball[0].as_f64().unwrap(), ball[1].as_f64().unwrap());
    assert!(
        ((bx - 450.0).powi(2) + (by - 355.2).powi(2)).sqrt() <= 2.0,
        "{l0}"
    );
    // the contract's keys exactly (the library's ball confidence is not
    // part of this output)
    let keys: Vec<&String> = v["ball"].as_object().unwrap().keys().collect();
    assert_eq!(keys, ["pitch_mm", "px"], "{l0}");
    let v1: serde_json::Value = serde_json::from_str(lines[1]).unwrap();
    assert_eq!(v1["robots"].as_array().unwrap().len(), 0, "{}", lines[1]);
    assert!(v1["ball"].is_null(), "{}", lines[1]);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn unreadable_image_gets_an_error_line_and_exit_1() {
    let d = tmpdir("unreadable");
    let cal = d.join("cal.toml");
    std::fs::write(&cal, "").unwrap();
    let junk = d.join("junk.png");
    std::fs::write(&junk, b"not an image").unwrap();
    let (out, so, se) = run(bin()
        .args(["vision", "detect", "--calibration"])
        .arg(&cal)
        .arg(&junk)
        .arg(d.join("missing.png"))
        .arg(frames().join("empty-pitch303.png")));
    assert_eq!(out.status.code(), Some(1), "{so}{se}");
    let lines: Vec<serde_json::Value> = so
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3, "{so}");
    assert!(
        lines[0]["error"].as_str().unwrap().contains("junk.png"),
        "{so}"
    );
    assert!(
        lines[1]["error"].as_str().unwrap().contains("missing.png"),
        "{so}"
    );
    assert_eq!(lines[2]["width"], 640, "{so}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn missing_or_invalid_calibration_is_a_clear_error() {
    let d = tmpdir("badcal");
    let (out, so, se) = run(bin()
        .args(["vision", "detect", "--calibration"])
        .arg(d.join("nope.toml"))
        .arg(frames().join("pitch1.png")));
    assert!(!out.status.success());
    assert!(so.is_empty(), "{so}");
    assert!(
        se.contains("nope.toml") && se.contains("does not exist"),
        "{se}"
    );
    let bad = d.join("bad.toml");
    std::fs::write(&bad, "[colours.red]\nmin = [1, 2]\n").unwrap();
    let (out, _, se) = run(bin()
        .args(["vision", "detect", "--calibration"])
        .arg(&bad)
        .arg(frames().join("pitch1.png")));
    assert!(!out.status.success());
    assert!(se.contains("bad.toml"), "{se}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn calibrate_colours_keeps_other_keys_and_refuses_bad_clicks() {
    let d = tmpdir("colours");
    let cal = d.join("cal.toml");
    let original = "note = \"room 3.D03\"\n\n[camera]\nfx = 431.0\nmodel = \"logitech\"\n\n\
                    [plate]\nheading_offset_deg = 38.0\n\n[colours.green]\nmin = [40, 126, 102]\n\
                    max = [70, 255, 255]\nchecked_by = \"ana\"\n";
    std::fs::write(&cal, original).unwrap();
    let (out, so, se) = calibrate_pitch1(&cal);
    assert!(out.status.success(), "{so}{se}");
    let text = std::fs::read_to_string(&cal).unwrap();
    for kept in [
        "note = \"room 3.D03\"",
        "model = \"logitech\"",
        "checked_by = \"ana\"",
    ] {
        assert!(text.contains(kept), "{kept} lost:\n{text}");
    }
    let c = vision::Calibration::load(&cal).unwrap();
    assert_eq!(c.camera.fx, 431.0);
    assert_eq!(c.plate.heading_offset_deg, 38.0);
    assert_ne!(c.colours[&vision::ColourName::Green].min[0], 40);
    assert_eq!(c.colours.len(), 5);
    let after = std::fs::read(&cal).unwrap();
    // a click on carpet, a click off the image, a bad click string: the
    // file is untouched
    for click in [
        "green=100,300",
        "green=640,10",
        "green=-1,10",
        "mauve=3,3",
        "red=3",
    ] {
        let (out, so, se) = run(bin()
            .args(["calibrate", "colours", "--calibration"])
            .arg(&cal)
            .arg("--image")
            .arg(frames().join("pitch1.png"))
            .args(["--click", "red=450,355", "--click", click]));
        assert!(!out.status.success(), "{click}: {so}{se}");
        assert!(!se.is_empty(), "{click}");
        assert_eq!(
            std::fs::read(&cal).unwrap(),
            after,
            "{click} changed the file"
        );
    }
    let (_, _, se) = run(bin()
        .args(["calibrate", "colours", "--calibration"])
        .arg(&cal)
        .arg("--image")
        .arg(frames().join("pitch1.png"))
        .args(["--click", "green=100,300"]));
    assert!(se.contains("not on green"), "{se}");
    // an invalid file is not overwritten
    std::fs::write(&cal, "[camera\n").unwrap();
    let (out, _, se) = calibrate_pitch1(&cal);
    assert!(!out.status.success());
    assert!(se.contains("cal.toml"), "{se}");
    assert_eq!(std::fs::read_to_string(&cal).unwrap(), "[camera\n");
    // a missing file is created
    let fresh = d.join("sub-new.toml");
    let (out, so, se) = calibrate_pitch1(&fresh);
    assert!(out.status.success(), "{so}{se}");
    assert!(vision::Calibration::load(&fresh).is_ok());
    std::fs::remove_dir_all(&d).ok();
}

/// `stderr` names `what` and carries one OS error text, not the same one
/// repeated by an error chain.
fn os_error_once(stderr: &str, what: &str) {
    assert!(stderr.contains(what), "{stderr}");
    assert_eq!(stderr.matches("(os error").count(), 1, "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn path_errors_say_the_os_error_once() {
    let d = tmpdir("paths");
    let cal = d.join("cal.toml");
    std::fs::write(&cal, "").unwrap();
    let pitch1 = frames().join("pitch1.png");
    // a calibration that is a directory
    let (out, so, se) = run(bin()
        .args(["vision", "detect", "--calibration"])
        .arg(&d)
        .arg(&pitch1));
    assert!(!out.status.success() && so.is_empty(), "{so}");
    os_error_once(&se, "Is a directory");
    let (out, _, se) = run(bin()
        .args(["calibrate", "colours", "--calibration"])
        .arg(&d)
        .arg("--image")
        .arg(&pitch1)
        .args(["--click", "red=450,355"]));
    assert!(!out.status.success());
    os_error_once(&se, "Is a directory");
    let (out, _, se) = run(bin()
        .args(["calibrate", "camera", "--calibration"])
        .arg(&d)
        .arg(frames().join("../chessboards/1000_9x6.png")));
    assert!(!out.status.success());
    os_error_once(&se, "Is a directory");
    // a missing image, and a calibration in a missing directory
    let (out, _, se) = run(bin()
        .args(["calibrate", "colours", "--calibration"])
        .arg(&cal)
        .arg("--image")
        .arg(d.join("missing.png"))
        .args(["--click", "red=450,355"]));
    assert!(!out.status.success());
    os_error_once(&se, "missing.png");
    let nowhere = d.join("cal.toml/cal.toml");
    let (out, _, se) = run(bin()
        .args(["calibrate", "colours", "--calibration"])
        .arg(&nowhere)
        .arg("--image")
        .arg(&pitch1)
        .args(["--click", "red=450,355"]));
    assert!(!out.status.success());
    os_error_once(&se, "cal.toml/cal.toml");
    std::fs::remove_dir_all(&d).ok();
}
