//! The six balance models, one file each; `leg` holds the swing-leg kinematics TMIPM and MMIPM share.
//!
//! Each model is derived from the multi-body ZMP equation (moment balance about the CoP),
//! `sum_i m_i [ z_i xdd_i - (x_i - p)(zdd_i + g) ] = z_F F`, not copied from the printed forms;
//! see the module docs for each model's assumptions.

pub mod elippfm;
pub mod ip;
pub mod leg;
pub mod lipm;
pub mod lippfm;
pub mod mmipm;
pub mod tmipm;
