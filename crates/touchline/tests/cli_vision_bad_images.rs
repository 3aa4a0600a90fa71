//! `touchline vision detect` on truncated image files: the image crate's
//! decoders would turn them into partial frames; each gets an error line
//! naming the file and the problem, the good images are still processed,
//! and the exit code is 1 at the end.

use std::path::{Path, PathBuf};
use std::process::Command;

fn frames() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/frames")
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "touchline-cli-bad-images-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The first `percent`% of `src`, written to `dst`.
fn truncate(src: &Path, dst: &Path, percent: usize) {
    let bytes = std::fs::read(src).unwrap();
    std::fs::write(dst, &bytes[..bytes.len() * percent / 100]).unwrap();
}

#[test]
fn truncated_jpeg_and_png_get_error_lines_and_exit_1() {
    let d = tmpdir("truncated");
    let cal = d.join("cal.toml");
    std::fs::write(&cal, "").unwrap();
    let jpg = d.join("cut.jpg");
    truncate(&frames().join("blurred-7501adb.jpg"), &jpg, 60);
    let png = d.join("cut.png");
    truncate(&frames().join("pitch1.png"), &png, 60);
    // a PNG with all of its image data but no IEND chunk
    let png_end = d.join("no-iend.png");
    let whole = std::fs::read(frames().join("bg0.png")).unwrap();
    std::fs::write(&png_end, &whole[..whole.len() - 12]).unwrap();

    let out = Command::new(env!("CARGO_BIN_EXE_touchline"))
        .args(["vision", "detect", "--calibration"])
        .arg(&cal)
        .arg(frames().join("empty-pitch303.png"))
        .arg(&jpg)
        .arg(&png)
        .arg(&png_end)
        .output()
        .unwrap();
    let so = String::from_utf8_lossy(&out.stdout);
    let se = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{so}{se}");
    let lines: Vec<serde_json::Value> = so
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    assert_eq!(lines.len(), 4, "{so}");

    // the good frame: a detection line, no error
    assert!(lines[0].get("error").is_none(), "{so}");
    assert_eq!(lines[0]["width"], 640, "{so}");
    assert_eq!(lines[0]["height"], 480, "{so}");
    assert!(lines[0]["robots"].is_array(), "{so}");

    for (line, path, problem) in [
        (&lines[1], &jpg, "truncated JPEG: no end-of-image marker"),
        (&lines[2], &png, "truncated PNG"),
        (&lines[3], &png_end, "truncated PNG: no IEND chunk"),
    ] {
        let name = path.to_string_lossy();
        assert_eq!(line["image"], *name, "{so}");
        assert!(line.get("width").is_none(), "{so}");
        let e = line["error"].as_str().unwrap();
        assert!(e.contains(&*name) && e.contains(problem), "{e}");
    }
    std::fs::remove_dir_all(&d).ok();
}
