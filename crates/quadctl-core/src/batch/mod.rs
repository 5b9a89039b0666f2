//! Lock-step batches: independent runs of the paper's controller advanced together, one run per
//! lane of a SIMD lane scalar ([`crate::scalar::F64x4`], [`crate::scalar::F32x8`]). The law is
//! the scalar controller's own kernel instantiated at the lane type, so each lane reproduces
//! the scalar run bit for bit (tested here and in `quadctl-sim`).

pub mod ofb;

pub use ofb::{BatchError, MAX_LANES, OfbBatch, TickL, compatible};
