//! Output: JSON results, tables, file exports.
