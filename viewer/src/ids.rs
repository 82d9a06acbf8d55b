//! The names every recording of ours shares (a leaf: the recording, its scene and its layout
//! all refer to them).

/// Timeline of every temporal row.
pub const TIMELINE: &str = "sim_time";
/// Application id (a Rerun blueprint applies only to a matching id).
pub const APPLICATION_ID: &str = "ipm";
