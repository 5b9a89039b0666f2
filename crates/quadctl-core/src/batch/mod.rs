//! Lock-step batches: `L` independent runs of the paper's controller advanced together, one run
//! per SIMD lane (structure of arrays, no allocation). This is the campaign engine's inner loop;
//! the scalar types of [`crate::ofb`] remain the reference implementation, and each lane
//! reproduces them bit for bit.

pub mod lanes;
pub mod ofb;

pub use lanes::{Lanes, Mask, QuatL, V3};
pub use ofb::{BatchError, MeasL, OfbBatch, OfbStateL, TickL, compatible};
