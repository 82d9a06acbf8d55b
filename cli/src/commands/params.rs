//! `ipm params`: every parameter with its default, range and meaning.

use ipm::params::{Lower, PARAMS};

use crate::CliResult;

/// Prints the parameter table on stdout; a reader that stops early (`ipm params | head`) ends
/// it quietly.
pub fn run() -> CliResult {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    let written = (|| -> std::io::Result<()> {
        writeln!(
            out,
            "{:28} {:>10} {:8} {:>22}  meaning",
            "name", "default", "unit", "range"
        )?;
        for s in PARAMS {
            let low = match s.lower {
                Lower::Inclusive => "[",
                Lower::Exclusive => "(",
            };
            writeln!(
                out,
                "{:28} {:>10} {:8} {:>22}  {}",
                s.name,
                s.default,
                s.si_unit,
                format!("{low}{}, {}]", s.min, s.max),
                s.description
            )?;
        }
        out.flush()
    })();
    match written {
        // A reader that stopped early (`ipm params | head`) is not an error.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}
