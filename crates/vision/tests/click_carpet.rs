//! Regression: a yellow click on the 2016 carpet (dull orange-brown, H 17-23)
//! was accepted and its thresholds then lost the real yellow plates.
mod common;

use vision::RgbFrame;
use vision::click::{Click, fit_clicks};

#[test]
fn regression_yellow_click_on_carpet_is_refused() {
    let img = common::load("pitch1.png");
    let frame = RgbFrame::from_image(&img).unwrap();
    for (x, y) in [
        (100, 100),
        (400, 300),
        (550, 250),
        (250, 420),
        (200, 300),
        (250, 300),
    ] {
        let click: Click = format!("yellow={x},{y}").parse().unwrap();
        let e = fit_clicks(&frame, &[click]).expect_err("carpet is not yellow");
        assert!(e.to_string().contains("yellow"), "{e}");
    }
    let bg0 = common::load("bg0.png");
    let frame = RgbFrame::from_image(&bg0).unwrap();
    assert!(fit_clicks(&frame, &["yellow=300,150".parse().unwrap()]).is_err());
    // The real yellow centre dots still calibrate.
    assert!(fit_clicks(&frame, &["yellow=225,197".parse().unwrap()]).is_ok());
    let frame = RgbFrame::from_image(&img).unwrap();
    assert!(fit_clicks(&frame, &["yellow=498,412".parse().unwrap()]).is_ok());
}
