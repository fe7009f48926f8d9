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
pub mod lower;
pub mod lsp;
pub mod polytope;
pub mod prob;
pub mod report;
pub mod solve;
pub mod sweep;
pub mod syntax;
pub mod units;
