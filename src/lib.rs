//! cellc: optimal placement of depth and presence sensors around a robot, after
//! the probabilistic cell model of "Multiple Depth/Presence Sensors: Integration
//! and Optimal Placement for Human/Robot Coexistence" (Flacco and De Luca, ICRA 2010).
//!
//! The stages, in the order data flows (see ARCHITECTURE.md):
//! `syntax` (text -> AST), `check` (AST -> `ir::Scenario`), `lower` (IR ->
//! grid, priors, per-sensor incidence), `prob` (probabilities and J(s)),
//! `solve` (the constrained search), `report` (exports), `cli` (commands).

pub mod check;
pub mod cli;
pub mod collide;
pub mod diag;
pub mod fmt;
pub mod ir;
pub mod limits;
pub mod lower;
pub mod lsp;
pub mod mesh;
pub mod polytope;
pub mod prob;
pub mod report;
pub mod solve;
pub mod sweep;
pub mod syntax;
pub mod units;

/// Asks the C allocator to keep large freed blocks for reuse instead of
/// returning them to the system at once (glibc on Linux; elsewhere a no-op).
///
/// An evaluation allocates and frees buffers of tens of megabytes (the
/// per-chunk accumulators, 80 MB on the paper's grid), and a stored
/// incidence is 300 MB. glibc serves blocks that large with fresh `mmap`s
/// and unmaps them on free, so every evaluation touches new pages; on the
/// development machine (a virtual machine) the first touch costs about
/// 0.25 ms per MB, a third of a lowering. Served from the heap and kept
/// there, the same memory is reused without a page fault. The cost: the
/// process keeps its high-water mark of memory until it exits, which is
/// what a command-line run does anyway. The `cellc` binary and the
/// benchmarks call this first; a library user decides for their process.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator parameters; called before
    // other threads allocate (first thing in main), and glibc documents it
    // as safe at any time.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
    }
}
