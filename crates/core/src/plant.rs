//! The plant interface (SPEC §1): a continuous-time model ẋ = f(t, x, u).
//!
//! `derivative` writes ẋ in place, in the `(t, x, u)` order of python-control
//! and Drake. Contacts and limits (the maglev floor and magnet, an axis' travel
//! end) are physical events: `constrain` projects the state back onto the
//! admissible set after each integration step (an inelastic stop).

use crate::Real;

/// A continuous-time plant with `N` states.
pub trait Plant<R: Real, const N: usize> {
    /// The input held constant over a sample (zero-order hold).
    type Input: Copy;

    /// Writes ẋ = f(t, x, u) into `dx`.
    fn derivative(&self, t: R, x: &[R; N], u: &Self::Input, dx: &mut [R; N]);

    /// Projects `x` onto the admissible set after an integration step
    /// (contacts, stops). The default does nothing.
    #[inline]
    fn constrain(&self, _x: &mut [R; N]) {}
}
