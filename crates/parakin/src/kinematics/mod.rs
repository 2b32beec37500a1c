//! The kinematic model of planar n-RRR robots.
//!
//! Naming: `*_into` functions write into caller-provided slices and allocate nothing (the real-time
//! paths use them); the others return owned `nalgebra` matrices and are for analysis and tests.
//! Entry points: [`inverse_kinematics`] / [`leg_ik`] (eq. 22), [`jacobian`] and [`jacobian_dot`]
//! (J1 of eq. 23 and its time derivative), [`loop_closure`] with [`phi_z`], [`phi_q1`],
//! [`phi_z_dot`], [`phi_q1_dot`] (eqs. 16, 18, 20, 21), and [`conditioning`] (singularity measures).

#[cfg(feature = "std")]
mod axis_limits;
mod closure;
mod ik;
mod jacobian;
pub(crate) mod pinv;
mod singularity;
mod workspace;

#[cfg(feature = "std")]
pub use axis_limits::{AxisLimits, PoseBox, axis_limits, conditioned_box};
pub use closure::{loop_closure, phi_q1, phi_q1_dot, phi_z, phi_z_dot};
pub use ik::{InverseKinematics, LegIk, inverse_kinematics, inverse_kinematics_into, leg_ik};
pub use jacobian::{jacobian, jacobian_dot, jacobian_into, jacobian_row, leg_rate};
pub use pinv::{PinvError, pose_velocity, pose_velocity_seen};
pub use singularity::{Conditioning, condition_at_most, condition_number, condition_numbers, conditioning};
pub use workspace::{
    MAX_MAP_RESOLUTION, WorkspaceMap, base_box, workspace_grid, workspace_map, workspace_row,
};
#[cfg(feature = "std")]
pub use workspace::{workspace_map_blocks, workspace_map_parallel};
