//! One module per subcommand. Each exposes its clap type and
//! `run(..) -> anyhow::Result<ExitCode>`.

pub mod bench;
pub mod bytecode;
pub mod calibrate;
pub mod calibrate_camera;
pub mod calibrate_colours;
pub mod firmware;
pub mod match_cmd;
pub mod packet;
pub mod play;
pub mod radio;
pub mod serve;
pub mod sim;
pub mod vision;
