//! Output: JSON results, tables, file exports.

pub mod diagnostics;
pub mod export;
pub mod html;
pub mod plot;
pub mod sheet;
pub mod vtk;
