//! Neural networks, const-generic and allocation-free.
//!
//! - [`rbf`]: the Gaussian radial-basis-function network of paper B
//!   (eqs. 16–21, 30–32).
//! - [`recurrent`]: the recurrent Gaussian network of paper A (eqs. 31–32).
pub mod rbf;
pub mod recurrent;
