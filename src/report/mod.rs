//! Output: JSON results, tables, file exports.

pub mod diagnostics;
pub mod export;
pub mod figures;
pub mod html;
pub mod maps;
pub mod plot;
pub mod price;
pub mod robust;
pub mod sheet;
pub mod vtk;
