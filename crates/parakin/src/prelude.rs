//! What every module may need whether or not `std` is there: the `alloc` types and macros, and,
//! without `std`, the floating-point functions of `num_traits::Float` (through libm) that `std`
//! gives `f64` as inherent methods.

#[allow(unused_imports)]
pub(crate) use alloc::{boxed::Box, format, string::String, string::ToString, vec, vec::Vec};
#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
pub(crate) use num_traits::Float;
