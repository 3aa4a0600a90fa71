//! `touchline calibrate camera --calibration FILE IMAGES...`: fit the lens
//! model (OpenCV's fx, fy, cx, cy; k1, k2, p1, p2, k3) to chessboard images
//! and write it to the `[camera]` section of FILE, keeping the rest.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::bail;
use clap::Args;
use vision::lensfit::{self, FitOptions, PatternSize};

#[derive(Args)]
pub struct CameraArgs {
    /// Calibration file (TOML) whose [camera] section is set; created if
    /// missing, every other section and key kept. Untouched on any error.
    #[arg(long)]
    pub calibration: PathBuf,
    /// Chessboard images (PNG or JPEG), all the same size. Images without a
    /// board are reported and skipped; at least 3 boards are needed.
    pub images: Vec<PathBuf>,
    /// Inner corners of the board, long side x short side (a board of
    /// 9 x 6 squares has 8 x 5).
    #[arg(long, default_value = "8x5", value_parser = parse_pattern)]
    pub pattern: PatternSize,
    /// Hold k3 at zero (OpenCV's CALIB_FIX_K3).
    #[arg(long)]
    pub fix_k3: bool,
    /// Hold p1 and p2 at zero (OpenCV's CALIB_ZERO_TANGENT_DIST).
    #[arg(long)]
    pub fix_tangential: bool,
    /// Hold the focal lengths at FX,FY pixels (e.g. 430.49,441.06, the 2016
    /// values) and fit the rest: for boards that all lie nearly parallel to
    /// the image, which determine the focal length only loosely.
    #[arg(long, value_name = "FX,FY", value_parser = parse_focal)]
    pub fix_focal: Option<[f64; 2]>,
    /// Fit and print, but do not write the file.
    #[arg(long)]
    pub dry_run: bool,
}

fn parse_focal(s: &str) -> Result<[f64; 2], String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}`: expected FX,FY, e.g. 430.49,441.06"))?;
    let fx: f64 = a.trim().parse().map_err(|_| format!("`{s}`: bad FX"))?;
    let fy: f64 = b.trim().parse().map_err(|_| format!("`{s}`: bad FY"))?;
    if !(fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0) {
        return Err(format!("`{s}`: focal lengths must be positive"));
    }
    Ok([fx, fy])
}

fn parse_pattern(s: &str) -> Result<PatternSize, String> {
    let (a, b) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}`: expected COLSxROWS, e.g. 8x5"))?;
    let cols: usize = a
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: bad column count"))?;
    let rows: usize = b
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: bad row count"))?;
    if rows < 2 || cols < 3 || cols < rows || cols > 64 {
        return Err(format!(
            "`{s}`: need 3..64 inner corners on the long side (given first) and at least 2 on the short"
        ));
    }
    Ok(PatternSize { cols, rows })
}

pub fn run(args: CameraArgs) -> anyhow::Result<ExitCode> {
    if args.images.is_empty() {
        bail!("no images given: touchline calibrate camera --calibration FILE IMAGES...");
    }
    // check the file before the work: an unreadable or invalid file, or a
    // missing directory, fails now
    lensfit::read_calibration_table(&args.calibration).map_err(|e| anyhow::anyhow!("{e}"))?;
    if !args.dry_run {
        let dir = match args.calibration.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            bail!(
                "cannot write {}: directory {} does not exist",
                args.calibration.display(),
                dir.display()
            );
        }
    }
    let started = Instant::now();
    let mut options = FitOptions::default();
    if args.fix_k3 {
        options.fixed[8] = true;
    }
    options.focal = args.fix_focal;
    if args.fix_tangential {
        options.fixed[6] = true;
        options.fixed[7] = true;
    }
    let p = args.pattern;
    let result = lensfit::calibrate_images(&args.images, p, &options);
    let cal = match result {
        Ok(c) => c,
        Err(lensfit::LensfitError::TooFewBoards {
            found,
            total,
            need,
            images,
        }) => {
            // say which images failed and why before giving up
            for im in &images {
                if let Err(why) = &im.corners {
                    println!("skipped {}: {why}", im.path.display());
                }
            }
            bail!(
                "chessboard {} x {} found in only {found} of {total} images; at least {need} needed; {} not changed",
                p.cols,
                p.rows,
                args.calibration.display()
            );
        }
        Err(e) => {
            bail!("{e}; {} not changed", args.calibration.display());
        }
    };
    let fit = &cal.fit;
    println!(
        "chessboard {} x {} inner corners: found in {} of {} images",
        p.cols,
        p.rows,
        cal.used.len(),
        cal.images.len()
    );
    let mut view = 0;
    for im in &cal.images {
        match &im.corners {
            Ok(_) => {
                println!(
                    "  used    {}  reprojection rms {:.3} px",
                    im.path.display(),
                    fit.per_view_rms[view]
                );
                view += 1;
            }
            Err(why) => println!("  skipped {}: {why}", im.path.display()),
        }
    }
    let c = &fit.camera;
    println!(
        "camera {} x {} ({} views, {} iterations, {:.2} s):",
        cal.width,
        cal.height,
        cal.used.len(),
        fit.iterations,
        started.elapsed().as_secs_f64()
    );
    let sd = &fit.std_dev;
    // a held parameter has no spread
    let pm = |v: f64| {
        if v == 0.0 {
            "held".to_string()
        } else {
            format!("+- {v:.3}")
        }
    };
    println!(
        "  fx = {:.3} ({})  fy = {:.3} ({})",
        c.fx,
        pm(sd[0]),
        c.fy,
        pm(sd[1])
    );
    println!(
        "  cx = {:.3} ({})  cy = {:.3} ({})",
        c.cx,
        pm(sd[2]),
        c.cy,
        pm(sd[3])
    );
    println!(
        "  distortion = [{:.6}, {:.6}, {:.6}, {:.6}, {:.6}]   # k1 k2 p1 p2 k3",
        c.k1, c.k2, c.p1, c.p2, c.k3
    );
    println!(
        "            +- [{:.6}, {:.6}, {:.6}, {:.6}, {:.6}]   (standard deviations; 0: held)",
        sd[4], sd[5], sd[6], sd[7], sd[8]
    );
    if args.fix_focal.is_none() && !(sd[0] < 0.05 * c.fx && sd[1] < 0.05 * c.fy) {
        println!(
            "warning: these views determine the focal length only loosely (standard deviation \
             above 5 %): the boards are all nearly parallel to the image; views with the board \
             tilted (30 degrees or more) pin it down, or hold it with --fix-focal FX,FY"
        );
    }
    let (worst_i, worst) = fit
        .per_view_rms
        .iter()
        .copied()
        .enumerate()
        .fold((0, 0.0f64), |b, (i, r)| if r > b.1 { (i, r) } else { b });
    println!(
        "reprojection error: rms {:.4} px over {} corners (worst image {:.3} px: {})",
        fit.rms,
        cal.used.len() * p.count(),
        worst,
        cal.images[cal.used[worst_i]].path.display()
    );
    if args.dry_run {
        println!("dry run: {} not written", args.calibration.display());
    } else {
        lensfit::write_camera_section(&args.calibration, &cal.camera_config())
            .map_err(|e| anyhow::anyhow!("{e}; calibration not saved"))?;
        println!("wrote [camera] to {}", args.calibration.display());
    }
    Ok(ExitCode::SUCCESS)
}
