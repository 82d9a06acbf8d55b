//! One module per subcommand: its arguments and its `run`.

pub mod all;
pub mod cosim;
pub mod fmu;
pub mod params;
pub mod record;
pub mod study;
pub mod view;
