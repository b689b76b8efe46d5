//! Recurrent Gaussian network — paper A eqs. (31)–(32), docs/paper-a-xy-table.md#controllers.
//!
//! Each hidden neuron k feeds its own previous output back through a gain
//! r_k (a "self-recurrent" Gaussian layer):
//!
//! ```text
//! z_ik(N) = x_i(N) + r_k Θ_k(N−1) − v_ik
//! Θ_k(N)  = exp(−Σ_i δ_ik² z_ik²)                           (32)
//! y       = Σ_k Φ_k Θ_k                                     (31)
//! ```
//!
//! Partial derivatives, with Θ_k(N−1) treated as a delayed input (as the
//! paper does):
//!
//! ```text
//! ∂Θ_k/∂δ_ik = −2 δ_ik z_ik² Θ_k
//! ∂Θ_k/∂v_ik = +2 δ_ik² z_ik Θ_k
//! ∂Θ_k/∂r_k  = −2 Θ_k(N−1) Θ_k Σ_i δ_ik² z_ik
//! ```
//!
//! ```
//! use neuroctl_core::nn::recurrent::RecurrentGaussian;
//!
//! // The initial network of paper A: Φ = 0, so the output is 0, and at a
//! // centre (x = v_k) with r = 0 that neuron fires exactly 1.
//! let net = RecurrentGaussian::<f64, 2, 10>::initial();
//! let pass = net.forward(&[-1.0, -1.0]);
//! assert_eq!(pass.output, 0.0);
//! assert!((pass.theta[0] - 1.0).abs() < 1e-12);
//! ```

use crate::Real;

/// The network's parameters and its recurrent state Θ(N−1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecurrentGaussian<R, const M: usize, const K: usize> {
    /// Centres v_ik (input units).
    pub centres: [[R; M]; K],
    /// Widths δ_ik (inverse input units).
    pub widths: [[R; M]; K],
    /// Recurrent gains r_k.
    pub recurrence: [R; K],
    /// Output weights Φ_k.
    pub weights: [R; K],
    /// Θ(N−1), the previous hidden outputs.
    pub theta_prev: [R; K],
}

/// The result of a forward pass: Θ(N), z and the output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecurrentPass<R, const M: usize, const K: usize> {
    /// Θ_k(N).
    pub theta: [R; K],
    /// z_ik(N).
    pub z: [[R; M]; K],
    /// y = Σ Φ_k Θ_k.
    pub output: R,
}

impl<R: Real, const M: usize, const K: usize> RecurrentGaussian<R, M, K> {
    /// docs/paper-a-xy-table.md#controllers initial network: centres evenly spread over [−1, 1] (the
    /// same for every input), δ = 1, r = 0, Φ = 0, Θ(N−1) = 0.
    pub fn initial() -> Self {
        let mut centres = [[R::ZERO; M]; K];
        for (k, c) in centres.iter_mut().enumerate() {
            let v = if K > 1 { R::from_f64(-1.0 + 2.0 * k as f64 / (K - 1) as f64) } else { R::ZERO };
            for ci in c.iter_mut() {
                *ci = v;
            }
        }
        Self {
            centres,
            widths: [[R::ONE; M]; K],
            recurrence: [R::ZERO; K],
            weights: [R::ZERO; K],
            theta_prev: [R::ZERO; K],
        }
    }

    /// The forward pass at input `x` (does not change Θ(N−1)).
    #[inline]
    pub fn forward(&self, x: &[R; M]) -> RecurrentPass<R, M, K> {
        let mut theta = [R::ZERO; K];
        let mut z = [[R::ZERO; M]; K];
        let mut output = R::ZERO;
        for k in 0..K {
            let fb = self.recurrence[k] * self.theta_prev[k];
            let mut s = R::ZERO;
            for ((zi, (xi, vi)), di) in z[k].iter_mut().zip(x.iter().zip(&self.centres[k])).zip(&self.widths[k]) {
                *zi = *xi + fb - *vi;
                s += (*di * *zi).sq();
            }
            theta[k] = (-s).exp();
            output += self.weights[k] * theta[k];
        }
        RecurrentPass { theta, z, output }
    }

    /// ∂Θ_k/∂δ_ik for the pass `p`.
    #[inline]
    pub fn d_theta_d_width(&self, p: &RecurrentPass<R, M, K>, i: usize, k: usize) -> R {
        -R::TWO * self.widths[k][i] * p.z[k][i].sq() * p.theta[k]
    }

    /// ∂Θ_k/∂v_ik for the pass `p`.
    #[inline]
    pub fn d_theta_d_centre(&self, p: &RecurrentPass<R, M, K>, i: usize, k: usize) -> R {
        R::TWO * self.widths[k][i].sq() * p.z[k][i] * p.theta[k]
    }

    /// ∂Θ_k/∂r_k for the pass `p`.
    #[inline]
    pub fn d_theta_d_recurrence(&self, p: &RecurrentPass<R, M, K>, k: usize) -> R {
        let mut s = R::ZERO;
        for (d, z) in self.widths[k].iter().zip(&p.z[k]) {
            s += d.sq() * *z;
        }
        -R::TWO * self.theta_prev[k] * p.theta[k] * s
    }

    /// Σ Φ_k², the squared norm of the output weights.
    pub fn weights_norm_sq(&self) -> R {
        self.weights.iter().fold(R::ZERO, |a, w| a + w.sq())
    }

    /// True when every parameter and the state are finite. Branch-free:
    /// every value is read (the RRNN controller checks each candidate
    /// step with it before committing the step; always inlined, so that
    /// the candidate network stays where the update built it).
    #[inline(always)]
    pub fn is_finite(&self) -> bool {
        let all = |v: &[R]| v.iter().fold(true, |ok, x| ok & x.is_finite());
        all(&self.weights)
            & all(self.widths.as_flattened())
            & all(self.centres.as_flattened())
            & all(&self.recurrence)
            & all(&self.theta_prev)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FD_STEP: f64 = 1e-6;
    const FD_TOLERANCE: f64 = 1e-7;

    fn net() -> RecurrentGaussian<f64, 2, 4> {
        let mut n = RecurrentGaussian::<f64, 2, 4>::initial();
        n.widths = [[0.8, 1.3], [1.1, 0.6], [1.7, 0.9], [0.5, 1.2]];
        n.recurrence = [0.3, -0.4, 0.2, 0.7];
        n.weights = [0.5, -1.0, 0.25, 2.0];
        n.theta_prev = [0.4, 0.9, 0.1, 0.6];
        n
    }

    fn theta_k(n: &RecurrentGaussian<f64, 2, 4>, x: &[f64; 2], k: usize) -> f64 {
        n.forward(x).theta[k]
    }

    #[test]
    fn initial_network_spreads_centres_over_minus_one_to_one() {
        let n = RecurrentGaussian::<f64, 2, 10>::initial();
        assert_eq!(n.centres[0], [-1.0, -1.0]);
        assert_eq!(n.centres[9], [1.0, 1.0]);
        assert_eq!(n.forward(&[0.3, -0.2]).output, 0.0);
    }

    #[test]
    fn every_partial_derivative_of_the_recurrent_layer_matches_finite_differences() {
        let base = net();
        for x in [[0.2, -0.5], [1.3, 0.7], [-0.9, 0.1]] {
            let p = base.forward(&x);
            for k in 0..4 {
                for i in 0..2 {
                    let (mut a, mut b) = (base, base);
                    a.widths[k][i] += FD_STEP;
                    b.widths[k][i] -= FD_STEP;
                    let fd = (theta_k(&a, &x, k) - theta_k(&b, &x, k)) / (2.0 * FD_STEP);
                    let an = base.d_theta_d_width(&p, i, k);
                    assert!((an - fd).abs() < FD_TOLERANCE, "dδ k{k} i{i}: {an} vs {fd}");

                    let (mut a, mut b) = (base, base);
                    a.centres[k][i] += FD_STEP;
                    b.centres[k][i] -= FD_STEP;
                    let fd = (theta_k(&a, &x, k) - theta_k(&b, &x, k)) / (2.0 * FD_STEP);
                    let an = base.d_theta_d_centre(&p, i, k);
                    assert!((an - fd).abs() < FD_TOLERANCE, "dv k{k} i{i}: {an} vs {fd}");
                }
                let (mut a, mut b) = (base, base);
                a.recurrence[k] += FD_STEP;
                b.recurrence[k] -= FD_STEP;
                let fd = (theta_k(&a, &x, k) - theta_k(&b, &x, k)) / (2.0 * FD_STEP);
                let an = base.d_theta_d_recurrence(&p, k);
                assert!((an - fd).abs() < FD_TOLERANCE, "dr k{k}: {an} vs {fd}");
            }
            // And the output is Σ Φ Θ.
            let y: f64 = p.theta.iter().zip(&base.weights).map(|(t, w)| t * w).sum();
            assert!((y - p.output).abs() < 1e-15);
        }
    }

    #[test]
    fn initial_centres_are_evenly_spaced_and_a_single_neuron_sits_at_zero() {
        let n = RecurrentGaussian::<f64, 3, 5>::initial();
        for (k, c) in n.centres.iter().enumerate() {
            assert_eq!(*c, [-1.0 + 0.5 * k as f64; 3]);
        }
        assert_eq!(n.widths, [[1.0; 3]; 5]);
        assert_eq!((n.recurrence, n.weights, n.theta_prev), ([0.0; 5], [0.0; 5], [0.0; 5]));
        let one = RecurrentGaussian::<f64, 2, 1>::initial();
        assert_eq!(one.centres, [[0.0, 0.0]]);
    }

    #[test]
    fn weights_norm_is_the_sum_of_squares() {
        let n = net();
        assert_eq!(n.weights_norm_sq(), 0.25 + 1.0 + 0.0625 + 4.0);
    }

    #[test]
    fn finiteness_check_looks_at_every_parameter_and_the_state() {
        assert!(net().is_finite());
        let cases: [fn(&mut RecurrentGaussian<f64, 2, 4>); 5] = [
            |n| n.centres[1][0] = f64::NAN,
            |n| n.widths[3][1] = f64::INFINITY,
            |n| n.recurrence[2] = f64::NAN,
            |n| n.weights[0] = f64::NEG_INFINITY,
            |n| n.theta_prev[1] = f64::NAN,
        ];
        for (k, f) in cases.iter().enumerate() {
            let mut n = net();
            f(&mut n);
            assert!(!n.is_finite(), "case {k}");
        }
        // Two (or any number of) non-finite values in one array are as
        // non-finite as one: every array, with a pair and with all of it.
        let pairs: [fn(&mut RecurrentGaussian<f64, 2, 4>); 5] = [
            |n| n.centres[1] = [f64::NAN, f64::INFINITY],
            |n| n.widths[0] = [f64::INFINITY, f64::NAN],
            |n| (n.recurrence[0], n.recurrence[3]) = (f64::NAN, f64::NAN),
            |n| n.weights = [f64::NAN; 4],
            |n| (n.theta_prev[0], n.theta_prev[2]) = (f64::INFINITY, f64::NEG_INFINITY),
        ];
        for (k, f) in pairs.iter().enumerate() {
            let mut n = net();
            f(&mut n);
            assert!(!n.is_finite(), "pair case {k}");
        }
    }
}
