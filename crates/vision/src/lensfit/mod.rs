//! Lens model fitting from chessboard images (camera calibration).
