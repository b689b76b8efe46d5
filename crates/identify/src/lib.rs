//! # neuroctl-identify
//!
//! From a rig's recording to a model the controllers can be designed on.
//! A user with a maglev or a servo axis has data, not the papers'
//! parameters; this crate fits the physical (grey-box) models that
//! neuroctl's designs, simulations and ledgers run on — the same plant code
//! of neuroctl-core, integrated by its RK4 — or black-box ARX/OE models,
//! and says how well the data determine each parameter and how well the
//! model predicts data it was not fitted on (docs/identification.md).
//!
//! ```text
//! grey-box maglev:  m Ÿ = m g − k I²/Y²,   L dI/dt = v − R I,
//!                   v = clamp(K_amp (I_cmd − I) + R I_cmd, ±V)   (current amplifier, paper B)
//!                   v = clamp(u, ±V)                             (voltage drive)
//!                   y = Y  or  y = eq. 42⁻¹(Y) (sensor volts);  second output I
//! grey-box axis:    J θ̈ + B θ̇ + T_f(θ̇) + T_rip sin θ + T_ext = K_t i_q,  τ di_q/dt = U − i_q   (paper A eq. 3–4)
//!                   T_f(ω) = [F_c + (F_s − F_c) e^{−(ω/ω_s)²}] sgn ω + K_v ω
//! black-box:        A(q) y = B(q) u + e (ARX),   y = B(q)/F(q) u + e (OE)
//! criterion:        θ̂ = argmin Σ_k ‖W (y(k) − ŷ(k|θ))‖²     ŷ: one-step predictor or simulation
//! confidence:       Cov θ̂ = s² (JᵀJ)⁻¹,  95 %: θ̂ ± 1.96 SE,  ρ = correlation matrix
//! validation:       fit % = 100 (1 − ‖y − ŷ‖/‖y − ȳ‖),  r_ε(τ), r_uε(τ) against ±2.576/√N
//! ```
//!
//! Modules: [`data`] (CSV, column map, units, window, detrending, the
//! one-line errors), [`grey`] (the grey-box models and their predictor),
//! [`blackbox`] (ARX, OE), [`fit`] (Levenberg–Marquardt, covariance,
//! identifiability), [`validate`] (fit %, residual tests), [`identify`]
//! (the run and its serializable result, `identify.json`).
//!
//! **Why the `levenberg-marquardt` crate.** It is the project's chosen
//! least-squares dependency (CONTRIBUTING/BRIEF): a port of MINPACK's
//! LMDER (trust region, pivoted QR, column scaling) on nalgebra, kept by
//! the rust-cv organisation, no_std-capable, with MINPACK's test problems
//! in its test suite. `argmin` offers more methods than these fits need;
//! a hand-written Gauss–Newton would be a second, untested copy of what
//! the crate does.
//!
//! **Closed-loop data.** An unstable plant is recorded under feedback, so
//! the input depends on past noise. Both criteria (docs/identification.md#criteria)
//! are consistent under feedback when their noise assumption holds — the
//! prediction criterion's Kalman predictor (grey-box) assumes white noise
//! on the measured outputs and no process noise; the ARX regression
//! assumes white equation noise; the simulation criterion assumes white
//! output noise — and biased when it does not (a coloured disturbance
//! inside the loop). The command defaults to `prediction`: it is the only
//! one that exists for an open-loop unstable model (the simulation of the
//! levitated ball diverges), and on a stable grey-box model with Q = 0 its
//! predictor is the simulation itself, so nothing is lost.
//!
//! ```
//! use neuroctl_identify::blackbox::BlackBox;
//! use neuroctl_identify::data::{Dataset, Quantity, Signal};
//! use neuroctl_identify::identify::{identify_blackbox, FitSpec};
//!
//! // y(k) = 0.9 y(k−1) + 0.5 u(k−1) + e(k): ARX(1,1,1) recovers a₁ = −0.9, b₁ = 0.5.
//! let n = 2000;
//! let mut s: u64 = 7;
//! let mut rnd = || { s = s.wrapping_mul(6364136223846793005).wrapping_add(1); (s >> 11) as f64 / 2f64.powi(53) - 0.5 };
//! let u: Vec<f64> = (0..n).map(|_| if rnd() > 0.0 { 1.0 } else { -1.0 }).collect();
//! let mut y = vec![0.0; n];
//! for k in 1..n { y[k] = 0.9 * y[k - 1] + 0.5 * u[k - 1] + 0.01 * rnd(); }
//! let sig = |role: &str, v: Vec<f64>| Signal { role: role.into(), column: role.into(), unit: "1".into(), quantity: Quantity::Dimensionless, values: v };
//! let data = Dataset::from_signals("example", 0.01, vec![sig("u", u), sig("y", y)]).unwrap();
//! let id = identify_blackbox(&BlackBox::Arx { na: 1, nb: 1, nk: 1 }, &data, &FitSpec::default()).unwrap();
//! assert!((id.parameters[0].value + 0.9).abs() < 0.01 && (id.parameters[1].value - 0.5).abs() < 0.01);
//! assert!(id.outputs[0].fit_percent > 95.0);
//! ```
#![deny(missing_docs)]
// Dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

pub mod blackbox;
pub mod data;
pub mod error;
pub mod fit;
pub mod grey;
pub mod identify;
pub mod validate;

pub use error::IdentifyError;
pub use fit::Criterion;
pub use identify::{identify_blackbox, identify_grey, FitSpec, Identification};
