//! The key space: `ipm/<run>/<unit>/state`, `.../event`, `.../params` and `.../received`.
//!
//! A run id and a unit name are single key chunks: non-empty, without `/` and without Zenoh's
//! wildcard and selector characters (`*`, `$`, `?`, `#`), so every key is a plain key
//! expression and `ipm/<run>/**` selects one run. Nothing here talks to Zenoh.

/// First chunk of every key.
pub const ROOT: &str = "ipm";

/// Which stream of a unit a key names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StreamKind {
    /// State batches.
    State,
    /// Events.
    Event,
    /// Run parameters (published once, also a queryable).
    Params,
    /// What a recorder has written of the unit (a queryable of every recorder: the publisher
    /// asks it before it closes, so samples lost on the way are reported, not called sent).
    Received,
}

impl StreamKind {
    /// The last key chunk.
    pub fn as_str(self) -> &'static str {
        match self {
            StreamKind::State => "state",
            StreamKind::Event => "event",
            StreamKind::Params => "params",
            StreamKind::Received => "received",
        }
    }
}

/// A run id or unit name that cannot be a key chunk.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} `{value}` cannot be a key chunk: it must be non-empty and hold none of / * $ ? # or spaces")]
pub struct KeyError {
    /// `run id` or `unit name`.
    pub what: &'static str,
    /// The text given.
    pub value: String,
}

/// Checks that `value` can be a key chunk.
pub fn check_chunk(what: &'static str, value: &str) -> Result<(), KeyError> {
    // The rule lives with the FMU parameters, which are checked without this module.
    if !crate::unit::telemetry::is_key_chunk(value) {
        Err(KeyError {
            what,
            value: value.to_string(),
        })
    } else {
        Ok(())
    }
}

/// Turns any text into a valid key chunk (invalid characters become `_`).
pub fn sanitize(value: &str) -> String {
    crate::unit::telemetry::to_key_chunk(value)
}

/// The key of one stream of one unit.
pub fn key(run: &str, unit: &str, stream: StreamKind) -> String {
    format!("{ROOT}/{run}/{unit}/{}", stream.as_str())
}

/// Splits a key into run, unit and stream; `None` for keys outside the key space.
pub fn parse(key: &str) -> Option<(&str, &str, StreamKind)> {
    let mut parts = key.split('/');
    let (root, run, unit, stream) = (parts.next()?, parts.next()?, parts.next()?, parts.next()?);
    if root != ROOT || parts.next().is_some() || run.is_empty() || unit.is_empty() {
        return None;
    }
    let stream = match stream {
        "state" => StreamKind::State,
        "event" => StreamKind::Event,
        "params" => StreamKind::Params,
        "received" => StreamKind::Received,
        _ => return None,
    };
    Some((run, unit, stream))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip_and_reject_foreign_keys() {
        let k = key("run1", "lipm", StreamKind::State);
        assert_eq!(k, "ipm/run1/lipm/state");
        assert_eq!(parse(&k), Some(("run1", "lipm", StreamKind::State)));
        assert_eq!(parse("ipm/run1/lipm/other"), None);
        assert_eq!(parse("other/run1/lipm/state"), None);
        assert_eq!(parse("ipm/run1/lipm/state/extra"), None);
        assert!(check_chunk("run id", "a*b").is_err());
        assert!(check_chunk("run id", "").is_err());
        assert_eq!(sanitize("ankle+hip x"), "ankle+hip_x");
    }
}
