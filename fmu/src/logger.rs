//! Messages to the importer's logger: which categories are on, and the one place that calls the
//! C callback (always with the format `"%s"`, never NULL name or category, nothing at all when
//! the importer gave no logger).

use std::ffi::{CStr, CString};

use crate::types::{
    Fmi2CallbackLogger, Fmi2ComponentEnvironment, Fmi2Status, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL,
    FMI2_OK, FMI2_WARNING,
};

/// The declared log categories, in the order of `crate::package::LOG_CATEGORIES`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    /// `logEvents`: falls, recoveries, termination requests.
    Events,
    /// `logStatusWarning`.
    Warning,
    /// `logStatusError`.
    Error,
    /// `logStatusFatal`.
    Fatal,
    /// `logAll`: everything, plus a trace of the lifecycle calls.
    All,
}

impl Category {
    const ALL: [Category; 5] = [
        Category::Events,
        Category::Warning,
        Category::Error,
        Category::Fatal,
        Category::All,
    ];

    fn c_name(self) -> &'static CStr {
        match self {
            Category::Events => c"logEvents",
            Category::Warning => c"logStatusWarning",
            Category::Error => c"logStatusError",
            Category::Fatal => c"logStatusFatal",
            Category::All => c"logAll",
        }
    }

    /// The category named `name` in modelDescription.xml.
    pub fn from_name(name: &[u8]) -> Option<Category> {
        Category::ALL
            .into_iter()
            .find(|c| c.c_name().to_bytes() == name)
    }
}

/// The severity of a message, which also picks its category.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// A model event reported with `fmi2OK` (gated by `logEvents`).
    Event,
    /// A trace line (gated by `logAll`).
    Trace,
    /// A report sent with `fmi2OK` (gated by `logEvents`, like events): telemetry start and
    /// end.
    Info,
    /// Sent with `fmi2Warning` while the call itself succeeds (`logStatusWarning`, on by
    /// default): samples that telemetry could not send.
    Warning,
    /// Sent with `fmi2Discard` before a call returns it (always delivered).
    Discard,
    /// Sent with `fmi2Error` (always delivered).
    Error,
    /// Sent with `fmi2Fatal` (always delivered).
    Fatal,
}

/// The importer's logger and this instance's category switches.
#[derive(Debug)]
pub struct Logger {
    callback: Fmi2CallbackLogger,
    environment: Fmi2ComponentEnvironment,
    name: CString,
    on: [bool; 5],
}

/// Copies text into a C string, replacing interior NULs (which would truncate it).
pub fn c_text(text: &str) -> CString {
    CString::new(text.replace('\0', "\u{fffd}")).unwrap_or_default()
}

impl Logger {
    /// A logger for instance `name`; `debug` is the `loggingOn` argument of `fmi2Instantiate`,
    /// which switches the event and trace categories (status messages are on regardless).
    pub fn new(
        callback: Fmi2CallbackLogger,
        environment: Fmi2ComponentEnvironment,
        name: &str,
        debug: bool,
    ) -> Self {
        let mut on = [true; 5];
        on[Category::Events as usize] = debug;
        on[Category::All as usize] = debug;
        Self {
            callback,
            environment,
            name: c_text(name),
            on,
        }
    }

    /// Switches categories: all of them when `categories` is empty.
    pub fn set(&mut self, on: bool, categories: &[Category]) {
        if categories.is_empty() {
            self.on = [on; 5];
        }
        for c in categories {
            self.on[*c as usize] = on;
        }
    }

    /// Whether a message of `level` would be delivered (lets callers skip formatting).
    pub fn wants(&self, level: Level) -> bool {
        self.callback.is_some() && self.enabled(level)
    }

    /// Whether the categories let a message of `level` through.
    fn enabled(&self, level: Level) -> bool {
        let all = self.on[Category::All as usize];
        match level {
            Level::Event | Level::Info => all || self.on[Category::Events as usize],
            Level::Warning => all || self.on[Category::Warning as usize],
            Level::Trace => all,
            Level::Discard | Level::Error | Level::Fatal => true,
        }
    }

    /// Delivers `message` if its level is switched on.
    pub fn log(&self, level: Level, message: &str) {
        if !self.wants(level) {
            return;
        }
        let (status, category): (Fmi2Status, Category) = match level {
            Level::Event | Level::Info => (FMI2_OK, Category::Events),
            Level::Warning => (FMI2_WARNING, Category::Warning),
            Level::Trace => (FMI2_OK, Category::All),
            Level::Discard => (FMI2_DISCARD, Category::Events),
            Level::Error => (FMI2_ERROR, Category::Error),
            Level::Fatal => (FMI2_FATAL, Category::Fatal),
        };
        send(
            self.callback,
            self.environment,
            &self.name,
            status,
            category,
            message,
        );
    }
}

/// Calls the importer's logger once, if there is one.
pub fn send(
    callback: Fmi2CallbackLogger,
    environment: Fmi2ComponentEnvironment,
    name: &CStr,
    status: Fmi2Status,
    category: Category,
    message: &str,
) {
    let Some(callback) = callback else { return };
    let text = c_text(message);
    // SAFETY: the importer supplied this callback through fmi2CallbackFunctions, so it has the
    // FMI logger signature. It is printf-like: the format is the literal "%s" and the single
    // variadic argument a valid NUL-terminated string, so no text of ours is ever interpreted
    // as a format. Name and category are valid, non-NULL C strings that outlive the call.
    unsafe {
        callback(
            environment,
            name.as_ptr(),
            status,
            category.c_name().as_ptr(),
            c"%s".as_ptr(),
            text.as_ptr(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::package::LOG_CATEGORIES;

    #[test]
    fn category_names_are_the_declared_ones() {
        assert_eq!(LOG_CATEGORIES.len(), Category::ALL.len());
        for (c, (name, _)) in Category::ALL.iter().zip(LOG_CATEGORIES) {
            assert_eq!(c.c_name().to_str().ok(), Some(*name));
            assert_eq!(Category::from_name(name.as_bytes()), Some(*c));
        }
        assert_eq!(Category::from_name(b"logNonsense"), None);
    }

    #[test]
    fn errors_are_always_enabled_events_only_when_on() {
        let mut l = Logger::new(None, std::ptr::null_mut(), "x", false);
        assert!(l.enabled(Level::Error) && l.enabled(Level::Discard));
        assert!(!l.enabled(Level::Event) && !l.enabled(Level::Trace));
        l.set(true, &[Category::Events]);
        assert!(l.enabled(Level::Event) && !l.enabled(Level::Trace));
        l.set(false, &[]);
        assert!(l.enabled(Level::Error) && !l.enabled(Level::Event));
        // Without a callback nothing is formatted or sent, whatever the switches say.
        assert!(!l.wants(Level::Error));
    }

    #[test]
    fn nul_bytes_do_not_truncate_messages() {
        assert_eq!(c_text("a\0b").to_bytes().len(), "a\u{fffd}b".len());
    }
}
