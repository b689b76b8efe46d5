//! The float abstraction: [`Real`] for `f32` and `f64`.
//!
//! Only what the controllers and plants need. Transcendentals call `libm`
//! explicitly (not `std`), so the same source gives the same numbers on the
//! host and on `thumbv7em-none-eabihf`.

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A floating-point scalar usable in the real-time core.
pub trait Real:
    Copy
    + Debug
    + Default
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// 2.
    const TWO: Self;
    /// 0.5.
    const HALF: Self;
    /// π.
    const PI: Self;
    /// The machine epsilon of the type.
    const EPSILON: Self;
    /// Converts from `f64` (rounding to nearest for `f32`).
    fn from_f64(v: f64) -> Self;
    /// Converts to `f64` (exact for both types).
    fn to_f64(self) -> f64;
    /// e^self, by `libm`.
    fn exp(self) -> Self;
    /// √self, by `libm`.
    fn sqrt(self) -> Self;
    /// tanh(self), by `libm`.
    fn tanh(self) -> Self;
    /// tan(self), by `libm`.
    fn tan(self) -> Self;
    /// sin(self), by `libm`.
    fn sin(self) -> Self;
    /// cos(self), by `libm`.
    fn cos(self) -> Self;
    /// |self|.
    fn abs(self) -> Self;
    /// True when neither NaN nor ±∞.
    fn is_finite(self) -> bool;
    /// Rounds half away from zero.
    fn round(self) -> Self;
    /// x mod 2π, in (−2π, 2π): a cheap argument reduction before `sin`/`cos`
    /// of a large angle (an integer conversion, no division by 2π in libm's
    /// slow path). Exact to the rounding of `x − 2π k`.
    #[inline]
    fn wrap_two_pi(self) -> Self {
        let two_pi = Self::TWO * Self::PI;
        let k = Self::from_f64(((self / two_pi).to_f64() as i64) as f64);
        self - two_pi * k
    }
    /// The smaller of two values (NaN-propagating is not guaranteed).
    #[inline]
    fn min(self, other: Self) -> Self {
        if other < self {
            other
        } else {
            self
        }
    }
    /// The larger of two values.
    #[inline]
    fn max(self, other: Self) -> Self {
        if other > self {
            other
        } else {
            self
        }
    }
    /// Clamps into `[lo, hi]` (requires `lo <= hi`).
    #[inline]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }
    /// x².
    #[inline]
    fn sq(self) -> Self {
        self * self
    }
}

macro_rules! impl_real {
    ($t:ty, $exp:path, $sqrt:path, $tanh:path, $tan:path, $sin:path, $cos:path, $fabs:path, $round:path) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const TWO: Self = 2.0;
            const HALF: Self = 0.5;
            const PI: Self = core::f64::consts::PI as $t;
            const EPSILON: Self = <$t>::EPSILON;
            #[inline]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline]
            fn tanh(self) -> Self {
                $tanh(self)
            }
            #[inline]
            fn tan(self) -> Self {
                $tan(self)
            }
            #[inline]
            fn sin(self) -> Self {
                $sin(self)
            }
            #[inline]
            fn cos(self) -> Self {
                $cos(self)
            }
            #[inline]
            fn abs(self) -> Self {
                $fabs(self)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline]
            fn round(self) -> Self {
                $round(self)
            }
        }
    };
}

impl_real!(f64, libm::exp, libm::sqrt, libm::tanh, libm::tan, libm::sin, libm::cos, libm::fabs, libm::round);
impl_real!(f32, libm::expf, libm::sqrtf, libm::tanhf, libm::tanf, libm::sinf, libm::cosf, libm::fabsf, libm::roundf);

/// True when every element of the slice is finite.
#[inline]
pub fn all_finite<R: Real>(xs: &[R]) -> bool {
    xs.iter().all(|x| x.is_finite())
}
