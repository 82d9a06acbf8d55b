//! Variable tables.
