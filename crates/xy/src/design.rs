//! The sampled linear loop of one X-Y axis and its analysis — `neuroctl
//! design` for paper A (docs/paper-a-xy-table.md#sampled-loop-analysis).
//!
//! Per axis, with friction, coupling, ripple, quantization and saturation
//! left out (the linear part of the rig the sliding-surface law closes):
//!
//! ```text
//! drive + axis:  τ_lag di/dt = U − i,   J θ̈ = K_t i − B θ̇            (3), torque lag
//!   two-mass option: J_m θ̈_m = K_t i − B_m θ̇_m − k(θ_m − θ_l) − c(θ̇_m − θ̇_l)
//!                    J_l θ̈_l = k(θ_m − θ_l) + c(θ̇_m − θ̇_l) − B_l θ̇_l
//! timing:        the command U_k computed from the sample at t_k reaches the
//!                drive at t_k + τ; U_{k−1} acts over [t_k, t_k + τ)
//!   x_{k+1} = Φ(T−τ)Φ(τ) x_k + Φ(T−τ)Γ(τ) U_{k−1} + Γ(T−τ) U_k
//!   (Φ(h), Γ(h): ZOH of the continuous model over h; τ = 0 is the plain ZOH)
//! estimator:     d_k = (θ_k − θ_{k−1})/T,  ω̂_k = LPF(d_k) (eq. 41 of paper B, bilinear)
//! law (smc-pid): e = −θ, ė = −ω̂, ∫e_k = ∫e_{k−1} + e_k T
//!                U_k = K_s S_k = −K_s (ω̂_k + 2λθ_k + λ² I_k)            (11), (21)–(23)
//! ```
//!
//! The open loop is broken at the command: L(z) maps U_k through the rig
//! and the encoder to y_k = K_s(ω̂_k + 2λθ_k + λ² I_k), and the loop closes
//! with U = −y (unity negative feedback, [`neuroctl_analysis`]'s convention).
//! Because K_s multiplies the whole law, the gain margin is the factor by
//! which K_s may grow before the sampled loop loses stability, and the
//! phase crossover is the frequency at which it then oscillates; a test
//! checks both against the nonlinear simulation.
//!
//! The network terms of `rrnn-smc` and `rnn` start at zero and are not part
//! of this linear loop; what they add is measured in the runs
//! (`metrics.saturated_frac_*`, `metrics.phi_norm_end_*`).

use serde::Serialize;

use super::scenario::XyScenario;
use neuroctl_analysis::{analyze_loop, AnalysisError, Complex, LoopAnalysis, Matrix, SignalName, StateSpace};

/// Below this the torque lag is left out of the linear model (the
/// simulation approximates a zero lag by 1 µs, invisible at T = 1 ms).
pub const NEGLIGIBLE_LAG_S: f64 = 1e-6;

/// A two-mass axis (docs/paper-a-xy-table.md#rig-options): the motor side
/// and the table side joined by the screw and coupling compliance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoMass {
    /// J_m, motor-side inertia (N·m·s²).
    pub motor_inertia: f64,
    /// J_l, table-side inertia (N·m·s²).
    pub load_inertia: f64,
    /// k, torsional stiffness at the motor shaft (N·m/rad).
    pub stiffness: f64,
    /// c, damping of the compliance (N·m·s/rad).
    pub damping: f64,
    /// B_m, motor-side share of B (N·m·s/rad).
    pub motor_viscous: f64,
    /// B_l, table-side share of B (N·m·s/rad).
    pub load_viscous: f64,
    /// The encoder reads the motor shaft (true) or the table (false).
    pub encoder_on_motor: bool,
}

/// What the linear loop of one axis needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisLoopModel {
    /// T (s).
    pub dt_s: f64,
    /// τ, computation delay (s), 0 ≤ τ ≤ T (τ = T is a whole sample).
    pub delay_s: f64,
    /// K_t (N·m/A).
    pub kt_nm_per_a: f64,
    /// J (N·m·s²), the whole axis.
    pub inertia_kg_m2: f64,
    /// B (N·m·s/rad).
    pub damping_nm_s_per_rad: f64,
    /// τ_lag (s).
    pub torque_lag_s: f64,
    /// The two-mass option, `None` for the rigid axis.
    pub two_mass: Option<TwoMass>,
    /// K_s (A per rad/s).
    pub ks: f64,
    /// λ (1/s).
    pub lambda_per_s: f64,
    /// Cutoff of the ė filter (Hz); `None`: the plain backward difference.
    pub velocity_filter_hz: Option<f64>,
    /// g, the adaptive integral of S (A/s per rad/s of S): 0 for `smc-pid`;
    /// for the network controllers at their initial state (Φ = 0),
    /// [`adaptive_gain`]. The law becomes U_k = K_s S_k + g T Σ_{j<k} S_j.
    pub adaptive_integral_per_s: f64,
}

/// The adaptive integral gain of a network controller linearized at its
/// initial state (docs/paper-a-xy-table.md#sampled-loop-analysis). With
/// Φ = 0 the output Ŵ = Σ Φ_k Θ_k changes only through Φ, whose law (39)
/// gives dŴ/dt = α1 S Σ Θ_k², and Ĥ's law (44) is the same law with a
/// constant activation Θ ≡ 1 (a bias unit): dĤ/dt = α5 S. So the network
/// adds g ∫S with g = α1 Σ Θ_k(x = 0)² (+ α5 for `rrnn-smc`), per second
/// (the rates read per sample are divided by T).
pub fn adaptive_gain(s: &XyScenario, axis: usize, law: neuroctl_core::control::rrnn_smc::Law) -> f64 {
    use neuroctl_core::control::rrnn_smc::Law;
    use neuroctl_core::nn::recurrent::RecurrentGaussian;
    let p = s.axis_controller(axis, law);
    let per_s = if p.per_sample_rates { 1.0 / p.dt_s } else { 1.0 };
    let net = RecurrentGaussian::<f64, 2, { crate::sim::HIDDEN }>::initial();
    let theta_sq: f64 = net.forward(&[0.0, 0.0]).theta.iter().map(|t| t * t).sum();
    match law {
        Law::SmcPid => 0.0,
        Law::Rnn => p.alpha[0] * theta_sq * per_s,
        Law::RrnnSmc => (p.alpha[0] * theta_sq + p.alpha[4]) * per_s,
    }
}

impl AxisLoopModel {
    /// The model of axis `axis` (0 = x, 1 = y) of scenario `s`, on the
    /// scenario's own plant (which may differ from the nominal model the
    /// controller was given).
    pub fn of(s: &XyScenario, axis: usize) -> Self {
        let p = s.plant.params();
        let a = if axis == 0 { p.x } else { p.y };
        let c = s.axis_controller(axis, neuroctl_core::control::rrnn_smc::Law::SmcPid);
        Self {
            dt_s: s.sim.dt_s,
            delay_s: s.sim.computation_delay_s,
            kt_nm_per_a: a.kt_nm_per_a,
            inertia_kg_m2: a.inertia_kg_m2,
            damping_nm_s_per_rad: a.damping_nm_s_per_rad,
            torque_lag_s: a.torque_lag_s,
            two_mass: s.two_mass(axis),
            ks: c.ks,
            lambda_per_s: c.lambda_per_s,
            velocity_filter_hz: (c.velocity_filter_hz > 0.0).then_some(c.velocity_filter_hz),
            adaptive_integral_per_s: 0.0,
        }
    }

    /// The continuous drive + axis, input U (A), output the encoder angle.
    pub fn plant(&self) -> Result<StateSpace, AnalysisError> {
        let lag = self.torque_lag_s >= NEGLIGIBLE_LAG_S;
        // Mechanical states first, then the current (if lagged).
        let (mech, out, names): (usize, usize, Vec<SignalName>) = match self.two_mass {
            None => (2, 0, vec![SignalName::new("theta", "rad"), SignalName::new("omega", "rad/s")]),
            Some(m) => (
                4,
                if m.encoder_on_motor { 0 } else { 2 },
                vec![
                    SignalName::new("theta_motor", "rad"),
                    SignalName::new("omega_motor", "rad/s"),
                    SignalName::new("theta_table", "rad"),
                    SignalName::new("omega_table", "rad/s"),
                ],
            ),
        };
        let n = mech + usize::from(lag);
        let mut a = Matrix::zeros(n, n);
        let mut b = vec![0.0; n];
        // Where the torque K_t i enters, per unit current.
        let (drive_row, inertia) = match self.two_mass {
            None => {
                a[(0, 1)] = 1.0;
                a[(1, 1)] = -self.damping_nm_s_per_rad / self.inertia_kg_m2;
                (1, self.inertia_kg_m2)
            }
            Some(m) => {
                let (jm, jl) = (m.motor_inertia, m.load_inertia);
                a[(0, 1)] = 1.0;
                a[(1, 0)] = -m.stiffness / jm;
                a[(1, 1)] = -(m.damping + m.motor_viscous) / jm;
                a[(1, 2)] = m.stiffness / jm;
                a[(1, 3)] = m.damping / jm;
                a[(2, 3)] = 1.0;
                a[(3, 0)] = m.stiffness / jl;
                a[(3, 1)] = m.damping / jl;
                a[(3, 2)] = -m.stiffness / jl;
                a[(3, 3)] = -(m.damping + m.load_viscous) / jl;
                (1, jm)
            }
        };
        let mut states = names;
        if lag {
            a[(drive_row, mech)] = self.kt_nm_per_a / inertia;
            a[(mech, mech)] = -1.0 / self.torque_lag_s;
            b[mech] = 1.0 / self.torque_lag_s;
            states.push(SignalName::new("current", "A"));
        } else {
            b[drive_row] = self.kt_nm_per_a / inertia;
        }
        let mut c = vec![0.0; n];
        c[out] = 1.0;
        StateSpace::siso(a, &b, &c, 0.0, None)?.with_names(
            states,
            vec![SignalName::new("u_applied", "A")],
            vec![SignalName::new("theta_enc", "rad")],
        )
    }

    /// The sampled rig from the command U_k to the encoder angle θ_k, with
    /// the computation delay (one extra state, U_{k−1}, when 0 < τ).
    pub fn sampled_plant(&self) -> Result<StateSpace, AnalysisError> {
        let (t, tau) = (self.dt_s, self.delay_s);
        if !(0.0..=t).contains(&tau) {
            return Err(AnalysisError::Dimension(format!("computation delay {tau} s outside 0 ..= T = {t} s")));
        }
        let cont = self.plant()?;
        if tau == 0.0 {
            return cont.c2d_zoh(t);
        }
        let n = cont.n_states();
        let (phi1, gam1) = if tau > 0.0 {
            let d = cont.c2d_zoh(tau)?;
            (d.a, d.b)
        } else {
            (Matrix::identity(n), Matrix::zeros(n, 1))
        };
        let (phi2, gam2) = if tau < t {
            let d = cont.c2d_zoh(t - tau)?;
            (d.a, d.b)
        } else {
            (Matrix::identity(n), Matrix::zeros(n, 1))
        };
        let mut a = Matrix::zeros(n + 1, n + 1);
        a.set_block(0, 0, &phi2.mul(&phi1)?)?;
        a.set_block(0, n, &phi2.mul(&gam1)?)?;
        let mut b = Matrix::zeros(n + 1, 1);
        b.set_block(0, 0, &gam2)?;
        b[(n, 0)] = 1.0;
        let mut c = Matrix::zeros(1, n + 1);
        c.set_block(0, 0, &cont.c)?;
        let mut states = cont.states.clone();
        states.push(SignalName::new("u_previous", "A"));
        StateSpace::new(a, b, c, Matrix::zeros(1, 1), Some(t))?.with_names(
            states,
            cont.inputs.clone(),
            cont.outputs.clone(),
        )
    }

    /// The controller's linear part: θ_k in, y_k = −U_k out; with the
    /// adaptive integral one more state, A_{k+1} = A_k + T s_k (s = −S).
    pub fn law(&self) -> Result<StateSpace, AnalysisError> {
        let base = self.surface_law()?;
        let g = self.adaptive_integral_per_s;
        if g == 0.0 || self.ks <= 0.0 {
            return Ok(base);
        }
        let (n, t) = (base.n_states(), self.dt_s);
        let mut a = Matrix::zeros(n + 1, n + 1);
        a.set_block(0, 0, &base.a)?;
        let mut c = Matrix::zeros(1, n + 1);
        c.set_block(0, 0, &base.c)?;
        for j in 0..n {
            a[(n, j)] = t * base.c[(0, j)] / self.ks;
        }
        a[(n, n)] = 1.0;
        c[(0, n)] = g;
        let mut b = Matrix::zeros(n + 1, 1);
        b.set_block(0, 0, &base.b)?;
        b[(n, 0)] = t * base.d[(0, 0)] / self.ks;
        let mut states = base.states.clone();
        states.push(SignalName::new("adaptive_integral", "rad"));
        StateSpace::new(a, b, c, base.d.clone(), Some(t))?.with_names(states, base.inputs.clone(), base.outputs.clone())
    }

    /// U = K_s S alone (`smc-pid`): θ_k in, y_k = −U_k out.
    fn surface_law(&self) -> Result<StateSpace, AnalysisError> {
        let t = self.dt_s;
        let (ks, lam) = (self.ks, self.lambda_per_s);
        // States: θ_{k−1}, [d_{k−1}, ω̂_{k−1}], I_{k−1}.
        let rate = SignalName::new("rate_estimate", "rad/s");
        match self.velocity_filter_hz {
            None => {
                // ω̂_k = (θ_k − θ_{k−1})/T.
                let a = Matrix::from_rows(&[[0.0, 0.0], [0.0, 1.0]])?;
                let b = [1.0, t];
                let c = [-ks / t, ks * lam * lam];
                let d = ks * (1.0 / t + 2.0 * lam + lam * lam * t);
                StateSpace::siso(a, &b, &c, d, Some(t))?.with_names(
                    vec![SignalName::new("theta_previous", "rad"), SignalName::new("integral", "rad·s")],
                    vec![SignalName::new("theta_enc", "rad")],
                    vec![SignalName::new("minus_u", "A")],
                )
            }
            Some(fc) => {
                // Eq. (41): R_k = b (d_k + d_{k−1}) + a R_{k−1}, pT = 2π f_c T.
                let pt = 2.0 * std::f64::consts::PI * fc * t;
                let (fa, fb) = ((2.0 - pt) / (2.0 + pt), pt / (2.0 + pt));
                let a = Matrix::from_rows(&[
                    [0.0, 0.0, 0.0, 0.0],
                    [-1.0 / t, 0.0, 0.0, 0.0],
                    [-fb / t, fb, fa, 0.0],
                    [0.0, 0.0, 0.0, 1.0],
                ])?;
                let b = [1.0, 1.0 / t, fb / t, t];
                let c = [-ks * fb / t, ks * fb, ks * fa, ks * lam * lam];
                let d = ks * (fb / t + 2.0 * lam + lam * lam * t);
                StateSpace::siso(a, &b, &c, d, Some(t))?.with_names(
                    vec![
                        SignalName::new("theta_previous", "rad"),
                        SignalName::new("difference_previous", "rad/s"),
                        rate,
                        SignalName::new("integral", "rad·s"),
                    ],
                    vec![SignalName::new("theta_enc", "rad")],
                    vec![SignalName::new("minus_u", "A")],
                )
            }
        }
    }

    /// The open loop L = law ∘ sampled rig (negative feedback closes it).
    pub fn open_loop(&self) -> Result<StateSpace, AnalysisError> {
        self.sampled_plant()?.series(&self.law()?)
    }
}

/// One axis' analysis, as `neuroctl design` prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisDesign {
    /// "x" or "y".
    pub axis: &'static str,
    /// max |z| of the closed loop (< 1: stable).
    pub spectral_radius: f64,
    /// Closed-loop stable.
    pub stable: bool,
    /// The (upper) gain margin: by how much K_s may grow before the loop
    /// loses stability (dB, > 0); `None`: infinite.
    pub gain_margin_db: Option<f64>,
    /// Where the loop would oscillate at that limit (Hz).
    pub phase_crossover_hz: Option<f64>,
    /// The largest stable K_s at this λ: K_s × gain margin (A per rad/s).
    pub ks_limit: Option<f64>,
    /// The lower gain margin of a conditionally stable loop: by how much the
    /// loop gain may *fall* (dB, < 0) before it loses stability, as it does
    /// in effect when the command saturates deeply; `None`: no such
    /// crossover (below [`NEGLIGIBLE_LOWER_MARGIN_DB`] is the type-2
    /// loop's DC end, not a margin).
    pub lower_gain_margin_db: Option<f64>,
    /// Where the loop would oscillate at the lower limit (Hz).
    pub lower_phase_crossover_hz: Option<f64>,
    /// Phase margin (deg); `None`: no gain crossover.
    pub phase_margin_deg: Option<f64>,
    /// Gain crossover (Hz).
    pub crossover_hz: Option<f64>,
    /// Delay margin (s).
    pub delay_margin_s: Option<f64>,
    /// Sensitivity peak M_s.
    pub sensitivity_peak: f64,
    /// Damped frequency of the least-damped closed-loop mode (Hz).
    pub mode_hz: Option<f64>,
    /// Its damping ratio.
    pub mode_damping: Option<f64>,
    /// Closed-loop poles, z-plane, `[re, im]`.
    pub closed_loop_poles: Vec<[f64; 2]>,
    /// K_s used (A per rad/s).
    pub ks: f64,
    /// λ used (1/s).
    pub lambda_per_s: f64,
    /// τ used (s).
    pub delay_s: f64,
    /// ė filter cutoff (Hz), `None` for the plain difference.
    pub velocity_filter_hz: Option<f64>,
    /// The adaptive integral gain g of the loop (A/s per rad/s of S).
    pub adaptive_integral_per_s: f64,
}

impl AxisDesign {
    /// Analyses `model` for axis `axis`.
    pub fn analyze(axis: &'static str, model: &AxisLoopModel) -> Result<(Self, LoopAnalysis), AnalysisError> {
        let l = model.open_loop()?;
        let a = analyze_loop(&l)?;
        // The upper margin is the smallest above 1, the lower one the largest
        // below 1 (python-control's single `gm` is the one closest to 1 of all).
        let upper = a
            .phase_crossovers
            .iter()
            .filter(|p| p.gain_margin > 1.0)
            .min_by(|p, q| p.gain_margin.total_cmp(&q.gain_margin))
            .copied();
        let lower = a
            .phase_crossovers
            .iter()
            .filter(|p| p.gain_margin < 1.0 && p.gain_margin_db > NEGLIGIBLE_LOWER_MARGIN_DB)
            .max_by(|p, q| p.gain_margin.total_cmp(&q.gain_margin))
            .copied();
        let d = Self {
            axis,
            spectral_radius: a.spectral_radius.unwrap_or(f64::NAN),
            stable: a.stable,
            gain_margin_db: upper.map(|g| g.gain_margin_db),
            phase_crossover_hz: upper.map(|g| g.frequency_hz),
            ks_limit: upper.map(|g| g.gain_margin * model.ks),
            lower_gain_margin_db: lower.map(|g| g.gain_margin_db),
            lower_phase_crossover_hz: lower.map(|g| g.frequency_hz),
            phase_margin_deg: a.phase_margin.map(|p| p.phase_margin_deg),
            crossover_hz: a.phase_margin.map(|p| p.frequency_hz),
            delay_margin_s: a.delay_margin.map(|d| d.delay_s),
            sensitivity_peak: a.sensitivity_peak.ms,
            mode_hz: a.least_damped_mode.map(|m| m.damped_frequency_hz),
            mode_damping: a.least_damped_mode.map(|m| m.damping_ratio),
            closed_loop_poles: a.closed_loop_poles.iter().map(|z: &Complex| [z.re, z.im]).collect(),
            ks: model.ks,
            lambda_per_s: model.lambda_per_s,
            delay_s: model.delay_s,
            velocity_filter_hz: model.velocity_filter_hz,
            adaptive_integral_per_s: model.adaptive_integral_per_s,
        };
        Ok((d, a))
    }
}

/// Both axes of scenario `s` (the `smc-pid` loop, U = K_s S).
pub fn analyze(s: &XyScenario) -> Result<[AxisDesign; 2], AnalysisError> {
    analyze_law(s, neuroctl_core::control::rrnn_smc::Law::SmcPid)
}

/// Both axes of scenario `s` with `law`'s network linearized at its initial
/// state ([`adaptive_gain`]; `smc-pid` is [`analyze`]).
pub fn analyze_law(
    s: &XyScenario,
    law: neuroctl_core::control::rrnn_smc::Law,
) -> Result<[AxisDesign; 2], AnalysisError> {
    let model = |axis: usize| AxisLoopModel {
        adaptive_integral_per_s: adaptive_gain(s, axis, law),
        ..AxisLoopModel::of(s, axis)
    };
    let x = AxisDesign::analyze("x", &model(0))?.0;
    let y = AxisDesign::analyze("y", &model(1))?.0;
    Ok([x, y])
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map(|x| format!("{x:.prec$}")).unwrap_or_else(|| "inf".into())
}

/// The text report of `neuroctl design` for an X-Y scenario.
pub fn report(s: &XyScenario) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "Sampled linear loop per axis (docs/paper-a-xy-table.md#sampled-loop-analysis): ZOH drive with its torque lag, \
         computation delay {:.3} ms of T = {:.3} ms, ė {}, U = K_s S with the integral state; friction, coupling and \
         quantization left out.\n",
        s.sim.computation_delay_s * 1e3,
        s.sim.dt_s * 1e3,
        if s.controller.velocity_filter_hz > 0.0 {
            format!("from a {:.1} Hz filtered difference", s.controller.velocity_filter_hz)
        } else {
            "from the plain backward difference".to_string()
        }
    ));
    match analyze(s) {
        Err(e) => out.push_str(&format!("analysis failed: {e}\n")),
        Ok(axes) => {
            out.push_str(&format!(
                "  {:<4} {:>6} {:>5} {:>8} {:>8} {:>8} {:>7} {:>9} {:>8} {:>8} {:>7} {:>7} {:>6}  verdict\n",
                "axis",
                "K_s",
                "λ",
                "radius",
                "GM (dB)",
                "f_GM Hz",
                "K_s max",
                "low GM dB",
                "f_low Hz",
                "PM (deg)",
                "f_c Hz",
                "mode Hz",
                "ζ"
            ));
            for a in &axes {
                let margin_ok = a.stable && a.gain_margin_db.is_none_or(|g| g >= MIN_GAIN_MARGIN_DB);
                let none = |v: Option<f64>, p: usize| v.map(|x| format!("{x:.p$}")).unwrap_or_else(|| "none".into());
                out.push_str(&format!(
                    "  {:<4} {:>6.3} {:>5.1} {:>8.5} {:>8} {:>8} {:>7} {:>9} {:>8} {:>8} {:>7} {:>7} {:>6}  {}\n",
                    a.axis,
                    a.ks,
                    a.lambda_per_s,
                    a.spectral_radius,
                    opt(a.gain_margin_db, 2),
                    opt(a.phase_crossover_hz, 1),
                    opt(a.ks_limit, 3),
                    none(a.lower_gain_margin_db, 2),
                    none(a.lower_phase_crossover_hz, 1),
                    opt(a.phase_margin_deg, 1),
                    opt(a.crossover_hz, 1),
                    opt(a.mode_hz, 1),
                    opt(a.mode_damping, 3),
                    if !a.stable {
                        "UNSTABLE"
                    } else if margin_ok {
                        "stable with margin"
                    } else {
                        "stable, gain margin below 3 dB"
                    }
                ));
            }
            out.push_str(
                "  GM: how far K_s may grow, f_GM its phase crossover; low GM: how far the loop gain may fall (a deep \
                 saturation lowers it in effect), f_low its phase crossover; f_c the gain crossover of the PM; \
                 radius < 1 and GM >= 3 dB is the stability rule (docs/conventions.md#stability-rule).\n",
            );
        }
    }
    use neuroctl_core::control::rrnn_smc::Law;
    out.push_str(
        "With the network linearized at its start (Φ = 0: Ŵ adds g ∫S dt with g = α1 ΣΘ_k², the command's ramp in \
         A/s per rad/s of S; Ĥ adds α5, a bias unit):\n",
    );
    for (name, law) in [("rnn", Law::Rnn), ("rrnn-smc", Law::RrnnSmc)] {
        match analyze_law(s, law) {
            Err(e) => out.push_str(&format!("  {name}: analysis failed: {e}\n")),
            Ok(axes) => {
                for a in &axes {
                    out.push_str(&format!(
                        "  {:<8} {}  g = {:>7.4} A/s per rad/s  radius {:.5}  GM {} dB  PM {} deg\n",
                        name,
                        a.axis,
                        a.adaptive_integral_per_s,
                        a.spectral_radius,
                        opt(a.gain_margin_db, 2),
                        opt(a.phase_margin_deg, 1)
                    ));
                }
            }
        }
    }
    out
}

/// The JSON form of `neuroctl design --json` for an X-Y scenario.
pub fn json(s: &XyScenario) -> serde_json::Value {
    use neuroctl_core::control::rrnn_smc::Law;
    let linearized = |law| analyze_law(s, law).map(|a| serde_json::json!(a)).unwrap_or(serde_json::Value::Null);
    match analyze(s) {
        Ok(axes) => serde_json::json!({
            "scenario": s.meta.name,
            "computation_delay_s": s.sim.computation_delay_s,
            "dt_s": s.sim.dt_s,
            "axes": axes.iter().map(axis_json).collect::<Vec<_>>(),
            "network_linearized": { "rnn": linearized(Law::Rnn), "rrnn-smc": linearized(Law::RrnnSmc) },
        }),
        Err(e) => serde_json::json!({ "scenario": s.meta.name, "error": e.to_string() }),
    }
}

/// One axis of `design --json`: [`AxisDesign`] and the law's continuous
/// PID gains (U = K_s S = K_p e + K_I ∫e + K_D ė: K_p = 2λK_s, K_I = λ²K_s,
/// K_D = K_s).
fn axis_json(a: &AxisDesign) -> serde_json::Value {
    let mut v = serde_json::json!(a);
    let (ks, lam) = (a.ks, a.lambda_per_s);
    v["continuous_gains"] = serde_json::json!({
        "K_p": { "value": 2.0 * lam * ks, "unit": "A/rad" },
        "K_I": { "value": lam * lam * ks, "unit": "A/(rad·s)" },
        "K_D": { "value": ks, "unit": "A·s/rad" },
    });
    v
}

/// The stability rule's gain margin (docs/conventions.md#stability-rule).
pub const MIN_GAIN_MARGIN_DB: f64 = 3.0;

/// A lower gain margin below this (a loop gain 10⁵ times smaller) is the
/// sweep's low-frequency end of a loop with two integrators (the axis and
/// ∫e), where |L| grows without bound, not a reachable margin.
pub const NEGLIGIBLE_LOWER_MARGIN_DB: f64 = -100.0;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::XyRig;

    fn scenario(name: &str, set: &[(&str, &str)]) -> XyScenario {
        let ov: Vec<(String, String)> = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        crate::OWN.load(name, &ov).unwrap().downcast::<XyScenario>().unwrap().clone()
    }

    /// Friction, coupling, ripple, encoder and DAC quantization off: the rig
    /// is the linear loop the analysis models.
    const LINEAR: [(&str, &str); 11] = [
        ("plant.x.coulomb_nm", "0"),
        ("plant.x.static_nm", "0"),
        ("plant.y.coulomb_nm", "0"),
        ("plant.y.static_nm", "0"),
        ("plant.coupling.kappa_a", "0"),
        ("plant.coupling.kappa_v", "0"),
        ("plant.coupling.ripple_nm", "0"),
        ("plant.x.encoder_um", "0"),
        ("plant.y.encoder_um", "0"),
        ("plant.x.dac_bits", "0"),
        ("plant.y.dac_bits", "0"),
    ];

    /// The sampled model reproduces the RK4 rig to this relative accuracy
    /// (4 sub-steps of 0.25 ms against the exact ZOH).
    const SAMPLED_MODEL_TOLERANCE: f64 = 1e-6;
    /// The oscillation frequency predicted by the phase crossover, relative.
    const FREQUENCY_TOLERANCE: f64 = 0.10;

    #[test]
    fn the_sampled_model_with_its_fractional_delay_is_the_rig() {
        // Drive the linear rig with an arbitrary command sequence and compare
        // the table angle with x_{k+1} = A x_k + B U_k from the same start.
        for (tau, two_mass) in [("0", false), ("0.0001", false), ("0.00037", false), ("0.0003", true)] {
            let mut set = LINEAR.to_vec();
            set.push(("sim.computation_delay_s", tau));
            if two_mass {
                set.extend([("plant.x.resonance_hz", "150"), ("plant.x.encoder_on", "motor")]);
            }
            let s = scenario("xy-circle", &set);
            let m = AxisLoopModel::of(&s, 0);
            let g = m.sampled_plant().unwrap();
            let mut rig = XyRig::new(&s);
            let st = rig.state();
            use neuroctl_core::plants::xy_table::{X_ANGLE, X_CURRENT, X_RATE, X_TABLE_ANGLE, X_TABLE_RATE};
            let mut x: Vec<f64> = if two_mass {
                vec![st[X_ANGLE], st[X_RATE], st[X_TABLE_ANGLE], st[X_TABLE_RATE], st[X_CURRENT]]
            } else {
                vec![st[X_ANGLE], st[X_RATE], st[X_CURRENT]]
            };
            if tau != "0" {
                x.push(rig.steady_current_a()[0]);
            }
            assert_eq!(x.len(), g.n_states(), "τ = {tau}");
            for k in 0..300 {
                let u = 0.8 * ((k as f64) * 0.37).sin() + if k % 50 < 25 { 0.3 } else { -0.3 };
                let theta_model = (0..x.len()).map(|j| g.c[(0, j)] * x[j]).sum::<f64>();
                let theta_rig = rig.measure().unwrap()[0];
                let scale = theta_rig.abs().max(1.0);
                assert!(
                    (theta_model - theta_rig).abs() < SAMPLED_MODEL_TOLERANCE * scale,
                    "τ = {tau}, two-mass {two_mass}, k = {k}: {theta_model} vs {theta_rig}"
                );
                let next: Vec<f64> = (0..x.len())
                    .map(|i| (0..x.len()).map(|j| g.a[(i, j)] * x[j]).sum::<f64>() + g.b[(i, 0)] * u)
                    .collect();
                x = next;
                rig.actuate([u, 0.0]);
            }
        }
    }

    #[test]
    fn with_the_defaults_both_axes_of_the_nominal_scenarios_are_stable_with_margin() {
        for name in ["xy-circle", "xy-window"] {
            for a in analyze(&scenario(name, &[])).unwrap() {
                assert!(a.stable && a.spectral_radius < 1.0, "{name} {}: radius {}", a.axis, a.spectral_radius);
                let gm = a.gain_margin_db.unwrap_or(f64::INFINITY);
                assert!(gm >= MIN_GAIN_MARGIN_DB, "{name} {}: gain margin {gm} dB", a.axis);
                assert!(a.phase_margin_deg.is_some_and(|p| p > 0.0), "{name} {}: {:?}", a.axis, a.phase_margin_deg);
            }
        }
    }

    #[test]
    fn the_adaptive_integral_is_the_controllers_sum_of_past_s() {
        // The linearized law's output with g > 0 equals K_s S_k + g T Σ_{j<k} S_j
        // computed directly from a θ sequence.
        let s = scenario("xy-circle", &[]);
        let mut m = AxisLoopModel::of(&s, 1);
        m.adaptive_integral_per_s = 3.7;
        let (law, base) = (m.law().unwrap(), AxisLoopModel { adaptive_integral_per_s: 0.0, ..m }.law().unwrap());
        let step = |ss: &StateSpace, x: &mut Vec<f64>, u: f64| {
            let n = x.len();
            let y = (0..n).map(|j| ss.c[(0, j)] * x[j]).sum::<f64>() + ss.d[(0, 0)] * u;
            *x = (0..n).map(|i| (0..n).map(|j| ss.a[(i, j)] * x[j]).sum::<f64>() + ss.b[(i, 0)] * u).collect();
            y
        };
        let (mut xl, mut xb) = (vec![0.0; law.n_states()], vec![0.0; base.n_states()]);
        let mut sum_s = 0.0;
        for k in 0..200 {
            let theta = 1e-3 * (k as f64 * 0.05).sin();
            let y = step(&law, &mut xl, theta);
            let yb = step(&base, &mut xb, theta);
            let s_k = -yb / m.ks;
            assert!((y - (yb - 3.7 * 1e-3 * sum_s)).abs() < 1e-12 * (1.0 + yb.abs()), "k = {k}: {y} vs {yb}");
            sum_s += s_k;
        }
        // And the initial network gives a positive gain, larger with Ĥ.
        use neuroctl_core::control::rrnn_smc::Law;
        let (rnn, rrnn) = (adaptive_gain(&s, 0, Law::Rnn), adaptive_gain(&s, 0, Law::RrnnSmc));
        assert!(rnn > 0.0 && (rrnn - rnn - 0.02).abs() < 1e-12, "{rnn} {rrnn}");
        assert_eq!(adaptive_gain(&s, 0, Law::SmcPid), 0.0);
    }

    #[test]
    fn a_longer_computation_delay_only_erodes_the_margins() {
        let s = scenario("xy-circle", &[]);
        for axis in 0..2 {
            let mut prev = (f64::INFINITY, f64::INFINITY);
            for tau in [0.0, 0.1e-3, 0.3e-3, 0.6e-3, 0.9e-3, 1e-3] {
                let mut m = AxisLoopModel::of(&s, axis);
                m.delay_s = tau;
                let (d, _) = AxisDesign::analyze("a", &m).unwrap();
                let (gm, pm) = (d.gain_margin_db.unwrap(), d.phase_margin_deg.unwrap());
                assert!(gm < prev.0 && pm < prev.1, "axis {axis} τ = {tau}: GM {gm} PM {pm} after {prev:?}");
                prev = (gm, pm);
            }
        }
    }

    /// The tracking error (µm) and the command (A) of axis `axis` in a run of `smc-pid`.
    fn run_axis(s: &XyScenario, axis: usize) -> (Vec<f64>, Vec<f64>) {
        let t = crate::sim::simulate(s, neuroctl_core::control::rrnn_smc::Law::SmcPid);
        let (r, m, u) = if axis == 0 { ("x_ref", "x", "x_u") } else { ("y_ref", "y", "y_u") };
        let e: Vec<f64> = t.get(r).unwrap().iter().zip(t.get(m).unwrap()).map(|(a, b)| a - b).collect();
        (e, t.get(u).unwrap().to_vec())
    }

    #[test]
    fn ks_above_the_predicted_limit_oscillates_at_the_phase_crossover_and_below_it_does_not() {
        for axis in 0..2 {
            let name = ["x", "y"][axis];
            let base = scenario("xy-circle", &LINEAR);
            let d = &analyze(&base).unwrap()[axis];
            let (limit, f_pc) = (d.ks_limit.unwrap(), d.phase_crossover_hz.unwrap());
            let ks_key = format!("controller.{name}.ks");
            let mut results = Vec::new();
            for factor in [1.05, 0.95] {
                let ks = format!("{}", factor * limit);
                let mut set = LINEAR.to_vec();
                // 2.5 s of the circle (0.5 rad/s): a circle that ends there.
                set.extend([
                    (ks_key.as_str(), ks.as_str()),
                    ("sim.duration_s", "2.5"),
                    ("reference.circle.turns", "0.1989436788648692"),
                ]);
                let (e, u) = run_axis(&scenario("xy-circle", &set), axis);
                // The oscillation in the first difference of the error (the
                // contour's own error is smooth), up to the first saturation.
                let end = u.iter().position(|v| v.abs() >= 3.958).unwrap_or(u.len());
                let de: Vec<f64> = e[..end].windows(2).map(|w| w[1] - w[0]).collect();
                let amp = |r: std::ops::Range<usize>| de[r].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let n = de.len();
                results.push((factor, amp(0..100), amp(n - 100..n), de));
            }
            let (_, early_hi, late_hi, de) = &results[0];
            assert!(late_hi > &(10.0 * early_hi), "{name}: K_s above the limit does not grow: {early_hi} → {late_hi}");
            // Frequency from the sign changes over the last 200 samples before saturation.
            let tail = &de[de.len() - 200..];
            let changes = tail.windows(2).filter(|w| w[0].signum() != w[1].signum()).count();
            let f = changes as f64 / 2.0 / (tail.len() as f64 * 1e-3);
            assert!((f / f_pc - 1.0).abs() < FREQUENCY_TOLERANCE, "{name}: oscillates at {f} Hz, predicted {f_pc} Hz");
            let (_, early_lo, late_lo, _) = &results[1];
            assert!(late_lo < early_lo, "{name}: K_s below the limit grows: {early_lo} → {late_lo}");
        }
    }
}
