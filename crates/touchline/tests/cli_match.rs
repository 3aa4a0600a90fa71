//! `touchline match`, `bench` and `play` end to end.

#[path = "../../comms/tests/support/fake_stick.rs"]
mod fake_stick;

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::{Arc, Mutex};

use fake_stick::{FakeStick, FirmwareLog, FirmwareRobot, StickBehaviour};
use protocol::DeviceId;

fn touchline(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_touchline"))
        .args(args)
        .output()
        .expect("run touchline")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("touchline-cli-match-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `touchline sim render` of `n` frames of scene seed `seed` into
/// `dir/frames` (PNG files, `truth.json`, `calibration.toml`).
fn render_frames(dir: &std::path::Path, seed: u64, n: u32) -> PathBuf {
    let frames = dir.join("frames");
    let out = touchline(&[
        "sim",
        "render",
        "--seed",
        &seed.to_string(),
        "--frames",
        &n.to_string(),
        "--out",
        frames.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    frames
}

/// A fake radio stick in data mode whose robot 1 runs the real firmware
/// core, with the log of what that firmware did.
fn robot_stick() -> (FakeStick, Arc<Mutex<FirmwareLog>>) {
    let (robot, log) = FirmwareRobot::new(DeviceId::ROBOT_1);
    let stick = FakeStick::start(
        StickBehaviour {
            data_mode: true,
            ..StickBehaviour::default()
        },
        robot,
    );
    (stick, log)
}

#[test]
fn match_json_has_the_promised_fields() {
    let out = touchline(&["match", "--duration", "2", "--seed", "4", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert!(
        v["score"]["yellow"].is_u64() && v["score"]["blue"].is_u64(),
        "{v}"
    );
    // the clock runs to the whole duration, not to the last 2 ms step before it
    assert_eq!(v["sim_seconds"].as_f64(), Some(2.0), "{v}");
    assert!(v["wall_seconds"].as_f64().unwrap() > 0.0);
    assert_eq!(v["frames"], 60);
    assert!(v["vision"]["median_us"].as_f64().unwrap() > 0.0);
    assert!(v["vision"]["detection_rate"].as_f64().unwrap() > 0.5, "{v}");
    for k in ["sent", "resent", "acked", "lost"] {
        assert!(v["radio"][k].is_u64(), "radio.{k}: {v}");
    }
    assert!(v["radio"]["sent"].as_u64().unwrap() > 0);
    assert!(v["goals"].is_array() && v["possession"]["free"].is_f64());
    assert!(v["planner"]["yellow"]["attacker"]["runs"].as_u64().unwrap() > 0);
    assert!(v["planner"]["blue"]["defender"]["goals"].is_object());
}

#[test]
fn match_text_summary_and_replay_the_viewer_opens() {
    let dir = tmp("replay");
    let path = dir.join("m.jsonl");
    let p = path.to_str().unwrap();
    let out = touchline(&["match", "--duration", "1", "--replay", p]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.starts_with("score: yellow "), "{stdout}");
    for word in [
        "vision: median",
        "radio: sent",
        "yellow attacker:",
        "blue defender:",
    ] {
        assert!(stdout.contains(word), "{word}: {stdout}");
    }
    let mut src = web::ReplaySource::open(&path).expect("a replay web plays");
    use web::FrameSource;
    assert_eq!(src.frame_count(), Some(30));
    let t = src.next_tick().unwrap().unwrap();
    assert_eq!(t.info.frame, 0);
    assert_eq!(t.info.robots.len(), 4);
    assert!(t.info.detections.ball.is_some());
    assert!(!dir.join("m.jsonl.tmp").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn match_refuses_bad_arguments() {
    for (args, word) in [
        (&["match", "--duration", "0"][..], "--duration"),
        (&["match", "--duration=-3"][..], "--duration"),
        (&["match", "--radio-loss", "1"][..], "--radio-loss"),
        (&["match", "--radio-loss", "nan"][..], "--radio-loss"),
        (&["match", "--fps", "0"][..], "fps"),
    ] {
        let out = touchline(args);
        assert!(!out.status.success(), "{args:?}");
        let e = text(&out.stderr);
        assert!(e.contains(word), "{args:?}: {e}");
        assert!(!e.contains("panicked"), "{e}");
    }
    let out = touchline(&[
        "match",
        "--duration",
        "1",
        "--replay",
        "/nonexistent/dir/r.jsonl",
    ]);
    assert!(!out.status.success());
    let e = text(&out.stderr);
    assert!(e.contains("replay"), "{e}");
    assert_eq!(e.matches("(os error").count(), 1, "{e}");
}

#[test]
fn serve_replay_of_a_missing_file_says_the_os_error_once() {
    let dir = tmp("serve-missing");
    let missing = dir.join("nothing.jsonl");
    let out = touchline(&["serve", "--replay", missing.to_str().unwrap()]);
    assert!(!out.status.success());
    let e = text(&out.stderr);
    assert!(e.contains("nothing.jsonl"), "{e}");
    assert_eq!(e.matches("(os error").count(), 1, "{e}");
    // a replay that is a directory
    let out = touchline(&["serve", "--replay", dir.to_str().unwrap()]);
    assert!(!out.status.success());
    let e = text(&out.stderr);
    assert_eq!(e.matches("(os error").count(), 1, "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bench_prints_every_stage() {
    let out = touchline(&["bench", "--frames", "5", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["frames"], 5);
    for k in ["render", "vision", "predictor", "physics", "radio"] {
        assert!(
            v["stages"][k]["median_us"].as_f64().unwrap() > 0.0,
            "{k}: {v}"
        );
    }
    let out = touchline(&["bench", "--frames", "0"]);
    assert!(!out.status.success());
}

/// Simulator frames as image files -> vision -> planners -> serial link
/// through a pseudo-terminal -> a fake stick -> the real firmware core.
#[test]
fn play_drives_a_robot_over_the_serial_link_from_image_files() {
    let dir = tmp("play");
    let frames = render_frames(&dir, 3, 8);
    let (stick, log) = robot_stick();
    let port = stick.path.to_string_lossy().into_owned();
    let cal = frames.join("calibration.toml");
    let pattern = format!("{}/*.png", frames.display());
    let out = touchline(&[
        "play",
        "--camera",
        &pattern,
        "--radio",
        &port,
        "--team",
        "yellow",
        "--calibration",
        cal.to_str().unwrap(),
        "--fps",
        "20",
    ]);
    let stderr = text(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("frames: 8"), "{stderr}");
    assert!(stderr.contains("attacker: "), "{stderr}");
    // Random scenes: the pink yellow robot is in some of them, so the
    // attacker planned and its programs reached robot 1's firmware.
    let sent_line = stderr
        .lines()
        .find(|l| l.starts_with("radio: sent"))
        .unwrap();
    assert!(!sent_line.starts_with("radio: sent 0,"), "{stderr}");
    assert!(log.lock().unwrap().programs >= 1, "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A video through ffmpeg: a stand-in ffmpeg (TOUCHLINE_FFMPEG) records
/// its arguments and writes rendered frames as raw RGB, 20 a second, as
/// ffmpeg's rawvideo output of a video does; then one that stops in the
/// middle of a frame.
#[test]
fn play_reads_a_video_through_ffmpeg() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tmp("ffmpeg");
    let frames = render_frames(&dir, 3, 8);
    let mut raw = Vec::new();
    for k in 0..8 {
        let img = vision::load_rgb(&frames.join(format!("{k:04}.png"))).unwrap();
        assert_eq!(img.dimensions(), (640, 480));
        raw.extend_from_slice(img.as_raw());
    }
    std::fs::write(dir.join("whole.rgb"), &raw).unwrap();
    // eight frames and a half
    raw.extend_from_slice(&vec![0u8; 640 * 480 * 3 / 2]);
    std::fs::write(dir.join("cut.rgb"), &raw).unwrap();
    let fake = |name: &str, stream: &str| {
        let path = dir.join(name);
        std::fs::write(
            &path,
            format!(
                "#!/bin/sh\nprintf '%s\\n' \"$@\" > '{}'\n\
                 for i in 0 1 2 3 4 5 6 7 8; do\n\
                 dd if='{}' bs={} skip=$i count=1 2>/dev/null; sleep 0.05\n\
                 done\n",
                dir.join(format!("{name}.args")).display(),
                dir.join(stream).display(),
                640 * 480 * 3
            ),
        )
        .unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
        path
    };
    let video = dir.join("clip.mp4");
    std::fs::write(&video, b"a video file").unwrap();
    let cal = frames.join("calibration.toml");
    let play = |ffmpeg: &std::path::Path| {
        let (stick, log) = robot_stick();
        let out = Command::new(env!("CARGO_BIN_EXE_touchline"))
            .args([
                "play",
                "--camera",
                video.to_str().unwrap(),
                "--radio",
                &stick.path.to_string_lossy(),
                "--team",
                "yellow",
                "--calibration",
                cal.to_str().unwrap(),
                "--fps",
                "20",
            ])
            .env("TOUCHLINE_FFMPEG", ffmpeg)
            .output()
            .expect("run touchline play");
        let programs = log.lock().unwrap().programs;
        (out, programs)
    };
    let (out, programs) = play(&fake("ffmpeg-whole", "whole.rgb"));
    let stderr = text(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("frames: 8"), "{stderr}");
    assert!(programs >= 1, "{stderr}");
    // what play asked of ffmpeg: the video, as raw RGB at the
    // calibration's camera size, to stdout
    let args = std::fs::read_to_string(dir.join("ffmpeg-whole.args")).unwrap();
    let args: Vec<&str> = args.lines().collect();
    let at = |a: &str| {
        args.iter()
            .position(|x| *x == a)
            .unwrap_or_else(|| panic!("{a} in {args:?}"))
    };
    assert_eq!(args[at("-i") + 1], video.to_str().unwrap(), "{args:?}");
    assert_eq!(args[at("-f") + 1], "rawvideo", "{args:?}");
    assert_eq!(args[at("-pix_fmt") + 1], "rgb24", "{args:?}");
    assert_eq!(args[at("-s") + 1], "640x480", "{args:?}");
    assert_eq!(args.last(), Some(&"-"), "{args:?}");
    // a video file at its own frame rate
    assert!(at("-re") < at("-i"), "{args:?}");
    // a stream that ends in the middle of a frame is an error that says so
    let (out, _) = play(&fake("ffmpeg-cut", "cut.rgb"));
    let stderr = text(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("ffmpeg stopped in the middle of a frame"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    // an ffmpeg that is not there is named
    let (out, _) = play(&dir.join("no-such-ffmpeg"));
    let stderr = text(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("no-such-ffmpeg"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn play_errors_are_clear() {
    let dir = tmp("play-err");
    let frames = dir.join("frames");
    let out = touchline(&[
        "sim",
        "render",
        "--frames",
        "1",
        "--out",
        frames.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let cal = frames.join("calibration.toml");
    let cal = cal.to_str().unwrap();
    let f = frames.to_str().unwrap();
    // no such port
    let out = touchline(&[
        "play",
        "--camera",
        f,
        "--radio",
        "/dev/nonexistent-stick",
        "--team",
        "blue",
        "--calibration",
        cal,
    ]);
    assert!(!out.status.success());
    let e = text(&out.stderr);
    assert!(e.contains("cannot use the radio stick"), "{e}");
    assert_eq!(e.matches("/dev/nonexistent-stick").count(), 1, "{e}");
    assert_eq!(e.matches("No such file or directory").count(), 1, "{e}");
    // no such camera
    let out = touchline(&[
        "play",
        "--camera",
        "/nonexistent/cam.mp4",
        "--radio",
        "/dev/null",
        "--team",
        "blue",
        "--calibration",
        cal,
    ]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("no such file"),
        "{}",
        text(&out.stderr)
    );
    // a video needs ffmpeg (missing here, or it fails to decode this non-video)
    let video = dir.join("clip.mp4");
    std::fs::write(&video, b"not a video").unwrap();
    let out = touchline(&[
        "play",
        "--camera",
        video.to_str().unwrap(),
        "--radio",
        "/dev/nonexistent-stick",
        "--team",
        "blue",
        "--calibration",
        cal,
    ]);
    assert!(!out.status.success());
    let e = text(&out.stderr);
    assert!(
        e.contains("ffmpeg") || e.contains("nonexistent-stick"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    // no such calibration: named, the OS error said once
    let out = touchline(&[
        "play",
        "--camera",
        f,
        "--radio",
        "/dev/nonexistent-stick",
        "--team",
        "blue",
        "--calibration",
        dir.join("nope.toml").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let e = text(&out.stderr);
    assert!(e.contains("nope.toml"), "{e}");
    assert_eq!(e.matches("(os error").count(), 1, "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// One HTTP/1.1 GET on `addr`; the status code and the body.
fn http_get(addr: &str, path: &str) -> std::io::Result<(u16, String)> {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(addr)?;
    s.set_read_timeout(Some(std::time::Duration::from_secs(5)))?;
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )?;
    let mut resp = String::new();
    s.read_to_string(&mut resp)?;
    let code = resp
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = resp
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    Ok((code, body))
}

/// `play --serve`: while the real-pitch loop runs (simulator frames, a fake
/// stick on a pseudo-terminal), the web UI answers and plays it as a live
/// source, with the loop's ticks.
#[test]
fn play_serve_shows_the_loop_on_the_web_ui() {
    use std::io::BufRead;
    use std::process::Stdio;
    use std::time::{Duration, Instant};
    let dir = tmp("play-serve");
    let frames = render_frames(&dir, 3, 6);
    let (stick, _log) = robot_stick();
    let port = stick.path.to_string_lossy().into_owned();
    let cal = frames.join("calibration.toml");
    let pattern = format!("{}/*.png", frames.display());
    let mut child = Command::new(env!("CARGO_BIN_EXE_touchline"))
        .args([
            "play",
            "--camera",
            &pattern,
            "--radio",
            &port,
            "--team",
            "yellow",
            "--calibration",
            cal.to_str().unwrap(),
            "--fps",
            "2",
            "--duration",
            "60",
            "--serve",
            "--port",
            "0",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run touchline play --serve");
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split("http://")
        .nth(1)
        .and_then(|r| r.split('/').next())
        .map(str::to_string);
    let Some(addr) = addr else {
        let _ = child.kill();
        let out = child.wait_with_output().unwrap();
        panic!("no address in {line:?}: {}", text(&out.stderr));
    };
    assert!(addr.starts_with("127.0.0.1:"), "{line}");
    // Bounded: the status says live, and a tick from the loop arrives.
    let deadline = Instant::now() + Duration::from_secs(20);
    let (mut status, mut tick) = (None, None);
    while Instant::now() < deadline && (status.is_none() || tick.is_none()) {
        if status.is_none() {
            if let Ok((200, body)) = http_get(&addr, "/api/status") {
                let v: serde_json::Value = serde_json::from_str(&body).unwrap();
                if v["source"] == "live" {
                    status = Some(v);
                }
            }
        }
        if tick.is_none() {
            if let Ok((200, body)) = http_get(&addr, "/api/tick") {
                tick = Some(serde_json::from_str::<serde_json::Value>(&body).unwrap());
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = child.kill();
    let out = child.wait_with_output().unwrap();
    let stderr = text(&out.stderr);
    let status = status.unwrap_or_else(|| panic!("no live status; {stderr}"));
    assert_eq!(status["can_pause"], false, "{status}");
    assert!(
        status["name"].as_str().unwrap().contains("frames"),
        "{status}"
    );
    let tick = tick.unwrap_or_else(|| panic!("no tick; {stderr}"));
    assert!(tick["frame"].is_u64(), "{tick}");
    assert_eq!(tick["width"], 640, "{tick}");
    assert!(
        tick["stats"]["stages_us"]["vision"].as_f64().unwrap() > 0.0,
        "{tick}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    drop(stick);
    std::fs::remove_dir_all(&dir).unwrap();
}
