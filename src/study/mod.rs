//! The push-recovery study.
