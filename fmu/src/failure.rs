//! A failed FMI call, the error every module of the boundary returns (a leaf module).

/// A failed call: the message names what was wrong; the boundary logs it with the function name
/// and returns `fmi2Error`.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure(pub String);
