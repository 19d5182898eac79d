//! Messages an agent sends to the orchestrator.

use crate::Header;

/// The UAV's belief reached `p_sure` for `cell` at `t_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Confirmation {
    /// Message header (sender = the confirming UAV).
    pub header: Header,
    /// Simulation time of the update that confirmed the cell, seconds.
    pub t_s: f64,
    /// Linear index of the confirmed cell.
    pub cell: u32,
    /// Reserved, zero.
    pub reserved: u32,
}
