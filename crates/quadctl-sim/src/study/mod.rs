//! What is measured on runs: metrics of a run, sweeps of a parameter, comparisons of laws on
//! identical conditions, seeded campaigns, and the checks of the paper's gain conditions.

pub mod analysis;
pub mod campaign;
pub mod check;
pub mod compare;
pub mod metric_fields;
pub mod sweep;
pub mod tune;
