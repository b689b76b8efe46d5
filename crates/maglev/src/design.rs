//! The documented designs of paper B's fixed-gain PID baseline —
//! docs/paper-b-maglev.md#pid-baseline-design.
//!
//! Paper B gives no PID gains, and the baseline's design decides Table 2, so
//! the baseline is a *family* of designs, each a method anyone can rerun
//! (`controller.design.method`):
//!
//! - **`fastest-at-nominal`** (the default): pole placement at the design gap
//!   Y_d (`controller.design.gap_mm`, 4 mm) with the pole ratio p/a that
//!   minimises the spectral radius of the sampled loop *at Y_d*: the
//!   fastest-decaying loop the fixed-gain structure achieves at that gap.
//! - **`pole-ratio`**: pole placement at Y_d with the given
//!   `controller.design.pole_ratio` p/a.
//! - **`robust-range`**: the fixed gains that maximise the worst-case
//!   stability margin m = 1 − max_Y ρ(Y) of the sampled loop over the
//!   positioning gaps Y ∈ `controller.design.gaps_mm` (1 … 7 mm), ρ the
//!   spectral radius (search below).
//!
//! # The loop model
//!
//! 1. **Linearize** the nonlinear plant (the same [`Maglev`] code the
//!    simulation integrates) at the equilibrium (Y, I₀(Y)) by central finite
//!    differences: `ẋ = A x + B ΔI_cmd`, x = [Y, Ẏ, I].
//! 2. **Discretize** with the input held over each period and the command
//!    of sample k acting from t_k + τ (τ the computation delay,
//!    [`delay_s`]): over [t_k, t_k + τ) the plant still sees u(k−1), so
//!
//!    ```text
//!    x(k+1) = Φ x(k) + Γ₀ u(k) + Γ₁ u(k−1)
//!    Φ = e^{AT},  Γ₀ = ∫₀^{T−τ} e^{As} ds B,  Γ₁ = e^{A(T−τ)} ∫₀^{τ} e^{As} ds B
//!    ```
//!
//!    (the modified z-transform, as state augmentation with u(k−1) as a
//!    state; τ = 0 is the plain ZOH model, τ = T a whole sample of delay).
//!    The input is the controller's filtered output ũ (V), I_cmd = σ(U₀ − ũ);
//!    the output the gap in mm (the sensor chain inverts eq. 42 exactly).
//! 3. **Controller**, exactly as [`neuroctl_core::control::self_tuning_pid`]
//!    computes it: the eq. (41) measurement filter, the incremental PID
//!    (26) on e = r − ỹ, the eq. (41) output filter. The open loop
//!    L = LPF_u · PID · LPF_y · G is closed by unity negative feedback
//!    ([`neuroctl_analysis`] conventions); its closed-loop eigenvalues give ρ
//!    and its frequency response the margins ([`analyze`]).
//!
//! # Pole placement
//!
//! On the continuous ball model seen by the PID, `G(s) = K/(s² − a²)`,
//! K = 1000 b σ (b = −∂Ÿ/∂I), a PID `K_p + K_I/s + K_D s` gives
//! `s³ + K K_D s² + (K K_p − a²) s + K K_I`; a triple pole at −p gives
//! `K_D = 3p/K`, `K_p = (3p² + a²)/K`, `K_I = p³/K`, discretized for eq. (26)
//! as `k_p = K_p`, `k_i = K_I T`, `k_d = K_D / T`. `fastest-at-nominal`
//! scans p/a over [0.5, 3] in steps of 0.01.
//!
//! # The robust-range search
//!
//! F(k_p, k_i, k_d) = max over the gaps of ρ is minimised (m = 1 − F
//! maximised) in log coordinates θ = ln k:
//!
//! 1. **Start**: the pole-placement family, p/a ∈ {0.2, 0.3, …, 3.0}
//!    designed at each gap of the range; the best candidate by F.
//! 2. **Refine**: Nelder–Mead on F(e^θ) (reflection 1, expansion 2,
//!    contraction ½, shrink ½; initial simplex steps ln 2), restarted from
//!    its own result until a restart improves F by less than
//!    [`ROBUST_RESTART_TOL`] (at most [`ROBUST_MAX_RESTARTS`] restarts of at
//!    most [`ROBUST_MAX_EVALS`] evaluations each).
//!
//! F is not smooth (a max of moduli of eigenvalues), so the result is a
//! local optimum of the search, documented as such; the tests check that it
//! is stable over the whole range and that its worst radius is below that
//! of the start and of `fastest-at-nominal`.
//!
//! Every design uses the scenario's controller settings (T, filters,
//! pre-warp, computation delay) on the *nominal* plant and actuator
//! ([`design_model`]), so a varied plant meets the nominal controller.

// Dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};

use neuroctl_analysis::{analyze_loop, AnalysisError, Complex, LoopAnalysis, Matrix, StateSpace};
use neuroctl_core::control::pid::PidGains;
use neuroctl_core::plant::Plant;
use neuroctl_core::plants::maglev::{Drive, Maglev, MaglevParams};
use neuroctl_sim::scenario::SimSettings;

/// The computation delay τ (s) of a scenario's `[sim]`: the time from the
/// sample t_k to the moment its command reaches the plant
/// (`sim.computation_delay_s`, 0 ≤ τ < T).
pub fn delay_s(sim: &SimSettings) -> f64 {
    sim.computation_delay_s
}

/// How the baseline's fixed gains are designed (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DesignMethod {
    /// Pole placement with the p/a minimising ρ at the design gap.
    FastestAtNominal,
    /// Pole placement with a given p/a.
    PoleRatio,
    /// Min–max ρ over the positioning gaps.
    RobustRange,
}

impl DesignMethod {
    /// The name in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            DesignMethod::FastestAtNominal => "fastest-at-nominal",
            DesignMethod::PoleRatio => "pole-ratio",
            DesignMethod::RobustRange => "robust-range",
        }
    }
}

/// What a design needs beside the loop model.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSpec {
    /// The method.
    pub method: DesignMethod,
    /// p/a for [`DesignMethod::PoleRatio`].
    pub pole_ratio: f64,
    /// The design gap Y_d (mm) of the pole-placement methods.
    pub gap_mm: f64,
    /// The gaps of [`DesignMethod::RobustRange`] (mm).
    pub gaps_mm: Vec<f64>,
}

impl DesignSpec {
    /// A short label: `fastest-at-nominal`, `pole-ratio-1.5`, `robust-range`.
    pub fn label(&self) -> String {
        match self.method {
            DesignMethod::PoleRatio => format!("pole-ratio-{:.1}", self.pole_ratio),
            m => m.name().to_string(),
        }
    }
}

/// What the design needs to know about the loop around the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopModel {
    /// The plant parameters.
    pub plant: MaglevParams<f64>,
    /// σ, amplifier transconductance (A/V) (the current amplifier).
    pub amp_gain_a_per_v: f64,
    /// G_v, the voltage amplifier's gain (V/V) (`plant.drive = Drive::Voltage`).
    pub voltage_gain_v_per_v: f64,
    /// T, sample period (s).
    pub dt_s: f64,
    /// τ, computation delay (s), 0 ≤ τ ≤ T.
    pub delay_s: f64,
    /// Cutoff of the output filter (Hz).
    pub output_filter_hz: f64,
    /// Cutoff of the measurement filter (Hz).
    pub measurement_filter_hz: f64,
    /// Pre-warped filters.
    pub prewarp: bool,
}

/// The outcome of a design.
#[derive(Debug, Clone, PartialEq)]
pub struct PidDesign {
    /// Discrete gains for eq. (26), V/mm.
    pub gains: PidGains<f64>,
    /// The design's label ([`DesignSpec::label`]).
    pub label: String,
    /// p/a of the pole-placement methods; `None` for robust-range.
    pub pole_ratio: Option<f64>,
    /// The closed-loop pole p (rad/s) of the pole-placement methods.
    pub pole_rad_s: Option<f64>,
    /// The figure of merit the method optimised: ρ at the design gap
    /// (pole placement) or the worst ρ over the range (robust-range).
    pub spectral_radius: f64,
}

/// Stop restarting the robust-range search when a restart improves the
/// worst radius by less than this.
pub const ROBUST_RESTART_TOL: f64 = 1e-7;
/// Most Nelder–Mead restarts of the robust-range search.
pub const ROBUST_MAX_RESTARTS: usize = 6;
/// Most evaluations of F per Nelder–Mead run.
pub const ROBUST_MAX_EVALS: usize = 400;

/// The linearization of the plant at gap `y0_m`: `(A, B)` of
/// `ẋ = A x + B u` in the state `[Y, Ẏ, I]`, u the current command I_cmd
/// (or the coil voltage of a voltage drive), by central differences at the
/// equilibrium input.
pub fn linearize(plant: &MaglevParams<f64>, y0_m: f64) -> ([[f64; 3]; 3], [f64; 3]) {
    let p = Maglev::new(*plant);
    let i0 = p.equilibrium_current(y0_m);
    let u0 = p.equilibrium_input(y0_m);
    let x0 = [y0_m, 0.0, i0];
    let steps = [1e-9, 1e-7, 1e-6];
    let mut a = [[0.0; 3]; 3];
    for j in 0..3 {
        let (mut xp, mut xm) = (x0, x0);
        xp[j] += steps[j];
        xm[j] -= steps[j];
        let (mut fp, mut fm) = ([0.0; 3], [0.0; 3]);
        p.derivative(0.0, &xp, &u0, &mut fp);
        p.derivative(0.0, &xm, &u0, &mut fm);
        for i in 0..3 {
            a[i][j] = (fp[i] - fm[i]) / (2.0 * steps[j]);
        }
    }
    let h = 1e-6;
    let (mut fp, mut fm) = ([0.0; 3], [0.0; 3]);
    p.derivative(0.0, &x0, &(u0 + h), &mut fp);
    p.derivative(0.0, &x0, &(u0 - h), &mut fm);
    let b = [0.0, 0.0, (fp[2] - fm[2]) / (2.0 * h)];
    (a, b)
}

/// `(e^{Ah}, ∫₀^h e^{As} ds B)` by one matrix exponential of the augmented
/// matrix `[[A, B], [0, 0]] h`.
fn zoh(a: &[[f64; 3]; 3], b: &[f64; 3], h: f64) -> Result<([[f64; 3]; 3], [f64; 3]), AnalysisError> {
    let mut aug = Matrix::zeros(4, 4);
    for i in 0..3 {
        for j in 0..3 {
            aug[(i, j)] = a[i][j] * h;
        }
        aug[(i, 3)] = b[i] * h;
    }
    let e = aug.expm()?;
    let mut phi = [[0.0; 3]; 3];
    let mut gamma = [0.0; 3];
    for i in 0..3 {
        for j in 0..3 {
            phi[i][j] = e[(i, j)];
        }
        gamma[i] = e[(i, 3)];
    }
    Ok((phi, gamma))
}

fn mat3_vec(m: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    let mut r = [0.0; 3];
    for i in 0..3 {
        r[i] = (0..3).map(|j| m[i][j] * v[j]).sum();
    }
    r
}

fn mat3_mul(x: &[[f64; 3]; 3], y: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| x[i][k] * y[k][j]).sum();
        }
    }
    r
}

/// The eq. (41) filter coefficients `(α, β)`: R(k) = α (S(k) + S(k−1)) + β R(k−1).
fn filter_coefficients(m: &LoopModel, hz: f64) -> (f64, f64) {
    let x = std::f64::consts::PI * hz * m.dt_s;
    let pt = if m.prewarp { 2.0 * x.tan() } else { 2.0 * x };
    (pt / (pt + 2.0), (2.0 - pt) / (pt + 2.0))
}

/// The eq. (41) low-pass as a one-state discrete model:
/// x(k+1) = β x + α(1 + β) S, R = x + α S.
pub fn low_pass(m: &LoopModel, hz: f64) -> Result<StateSpace, AnalysisError> {
    let (alpha, beta) = filter_coefficients(m, hz);
    StateSpace::siso(Matrix::from_rows(&[[beta]])?, &[alpha * (1.0 + beta)], &[1.0], alpha, Some(m.dt_s))
}

/// The incremental PID of eq. (26) from e to u, states [e(k−1), e(k−2), u(k−1)].
pub fn pid_model(gains: &PidGains<f64>, dt_s: f64) -> Result<StateSpace, AnalysisError> {
    let (kp, ki, kd) = (gains.kp, gains.ki, gains.kd);
    let (c1, c2, d) = (-(kp + 2.0 * kd), kd, kp + ki + kd);
    let a = Matrix::from_rows(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [c1, c2, 1.0]])?;
    StateSpace::siso(a, &[1.0, 0.0, d], &[c1, c2, 1.0], d, Some(dt_s))
}

impl LoopModel {
    /// The plant's input per DAC volt: σ (A/V) behind the current
    /// amplifier, G_v (V/V) for a voltage drive.
    pub fn input_gain(&self) -> f64 {
        match self.plant.drive {
            Drive::CurrentAmplifier => self.amp_gain_a_per_v,
            Drive::Voltage => self.voltage_gain_v_per_v,
        }
    }

    /// The coil current per DAC volt at DC (A/V): σ (the current loop has
    /// unit DC gain), or G_v / R for a voltage drive.
    pub fn dc_current_gain(&self) -> f64 {
        match self.plant.drive {
            Drive::CurrentAmplifier => self.amp_gain_a_per_v,
            Drive::Voltage => self.voltage_gain_v_per_v / self.plant.coil_resistance_ohm,
        }
    }

    /// The sampled plant seen by the PID at gap `gap_mm`: input ũ (V), output
    /// the gap (mm); states [Y (m), Ẏ (m/s), I (A)] and, with a computation
    /// delay, ũ(k−1) (V). Module docs, step 2.
    pub fn plant_at(&self, gap_mm: f64) -> Result<StateSpace, AnalysisError> {
        let (a, b) = linearize(&self.plant, gap_mm * 1e-3);
        let t = self.dt_s;
        let tau = self.delay_s.clamp(0.0, t);
        let (phi_late, gamma0) = zoh(&a, &b, t - tau)?;
        let sigma = -self.input_gain(); // I_cmd = σ (U₀ − ũ), or v = G_v (U₀ − ũ)
        if tau == 0.0 {
            let mut am = Matrix::zeros(3, 3);
            for i in 0..3 {
                for j in 0..3 {
                    am[(i, j)] = phi_late[i][j];
                }
            }
            let bm: Vec<f64> = gamma0.iter().map(|g| g * sigma).collect();
            return StateSpace::siso(am, &bm, &[1000.0, 0.0, 0.0], 0.0, Some(t));
        }
        let (phi_early, gamma_tau) = zoh(&a, &b, tau)?;
        let phi = mat3_mul(&phi_late, &phi_early);
        let gamma1 = mat3_vec(&phi_late, &gamma_tau);
        let mut am = Matrix::zeros(4, 4);
        for i in 0..3 {
            for j in 0..3 {
                am[(i, j)] = phi[i][j];
            }
            am[(i, 3)] = gamma1[i] * sigma;
        }
        let bm = [gamma0[0] * sigma, gamma0[1] * sigma, gamma0[2] * sigma, 1.0];
        StateSpace::siso(am, &bm, &[1000.0, 0.0, 0.0, 0.0], 0.0, Some(t))
    }

    /// The controller from the measured gap ỹ's input y (mm) to ũ (V), for
    /// the error e = −ỹ convention of negative feedback: LPF_u · PID · LPF_y.
    pub fn controller(&self, gains: &PidGains<f64>) -> Result<StateSpace, AnalysisError> {
        low_pass(self, self.measurement_filter_hz)?
            .series(&pid_model(gains, self.dt_s)?)?
            .series(&low_pass(self, self.output_filter_hz)?)
    }

    /// The open loop L = LPF_u · PID · LPF_y · G at `gap_mm` (unity negative
    /// feedback closes it).
    pub fn open_loop(&self, gains: &PidGains<f64>, gap_mm: f64) -> Result<StateSpace, AnalysisError> {
        self.plant_at(gap_mm)?.series(&self.controller(gains)?)
    }

    /// The closed-loop poles (z) at `gap_mm`.
    pub fn closed_loop_poles(&self, gains: &PidGains<f64>, gap_mm: f64) -> Result<Vec<Complex>, AnalysisError> {
        self.open_loop(gains, gap_mm)?.feedback()?.poles()
    }

    /// The spectral radius ρ = max |z| of the closed loop at `gap_mm` (< 1:
    /// locally stable there); +∞ if it cannot be computed.
    pub fn spectral_radius(&self, gains: &PidGains<f64>, gap_mm: f64) -> f64 {
        self.open_loop(gains, gap_mm).map_or(f64::INFINITY, |l| radius_of(&l))
    }

    /// The loop analysis (margins, sensitivity peak, modes) at `gap_mm`.
    pub fn analyze(&self, gains: &PidGains<f64>, gap_mm: f64) -> Result<LoopAnalysis, AnalysisError> {
        analyze_loop(&self.open_loop(gains, gap_mm)?)
    }

    /// The plant's true one-step sensitivity ∂ỹ(k)/∂ũ(k−1) (mm/V) at
    /// `gap_mm`: the first Markov parameter of the sampled plant from ũ to
    /// the *filtered* measurement ỹ, α_y · C Γ₀ (α_y the measurement
    /// filter's direct gain). Positive: more ũ is less current, a larger gap.
    pub fn one_step_sensitivity(&self, gap_mm: f64) -> f64 {
        let (a, b) = linearize(&self.plant, gap_mm * 1e-3);
        let tau = self.delay_s.clamp(0.0, self.dt_s);
        let Ok((_, gamma0)) = zoh(&a, &b, self.dt_s - tau) else {
            return f64::NAN;
        };
        let (alpha, _) = filter_coefficients(self, self.measurement_filter_hz);
        alpha * 1000.0 * gamma0[0] * -self.input_gain()
    }

    fn cache_key(&self) -> Vec<u64> {
        let p = &self.plant;
        let mut k = vec![
            p.mass_kg.to_bits(),
            p.force_constant.to_bits(),
            p.gravity_m_s2.to_bits(),
            p.coil_resistance_ohm.to_bits(),
            p.coil_inductance_h.to_bits(),
            p.amp_gain_v_per_a.to_bits(),
            p.rail_v.to_bits(),
            p.floor_m.to_bits(),
            p.y_min_m.to_bits(),
            self.amp_gain_a_per_v.to_bits(),
            self.voltage_gain_v_per_v.to_bits(),
            p.drive as u64,
            self.dt_s.to_bits(),
            self.delay_s.to_bits(),
            self.output_filter_hz.to_bits(),
            self.measurement_filter_hz.to_bits(),
            self.prewarp as u64,
        ];
        if let neuroctl_core::plants::maglev::ForceModel::Inductance { l_inf_h, l0_h, a_m } = p.force_model {
            k.extend([l_inf_h.to_bits(), l0_h.to_bits(), a_m.to_bits()]);
        }
        k
    }
}

/// Pole-placement gains for a triple closed-loop pole at `−ratio · a` at
/// `y0_mm`, and p (rad/s).
pub fn pole_placement(m: &LoopModel, y0_mm: f64, ratio: f64) -> (PidGains<f64>, f64) {
    let (a, _) = linearize(&m.plant, y0_mm * 1e-3);
    let a2 = a[1][0];
    let bi = -a[1][2];
    // The current loop has unit DC gain, so I ≈ I_cmd for the slow dynamics
    // (a voltage-driven coil: I ≈ v/R, its lag L/R left to the sampled
    // loop's analysis).
    let k = 1000.0 * bi * m.dc_current_gain();
    let p = ratio * a2.sqrt();
    let kd_c = 3.0 * p / k;
    let kp_c = (3.0 * p * p + a2) / k;
    let ki_c = p * p * p / k;
    (PidGains { kp: kp_c, ki: ki_c * m.dt_s, kd: kd_c / m.dt_s }, p)
}

/// `fastest-at-nominal`: scan p/a ∈ [0.5, 3] in steps of 0.01 and keep the
/// gains with the smallest sampled-loop spectral radius at `y0_mm`.
pub fn fastest_at(m: &LoopModel, y0_mm: f64) -> PidDesign {
    // The plant and the filters are the same for every ratio: built once.
    let fast = RangeModel::new(m, &[y0_mm]);
    let mut best: Option<PidDesign> = None;
    for step in 0..=250 {
        let ratio = 0.5 + 0.01 * step as f64;
        let (gains, p) = pole_placement(m, y0_mm, ratio);
        let rho = fast.radius_at(0, &gains);
        if best.as_ref().is_none_or(|b| rho < b.spectral_radius) {
            best = Some(PidDesign {
                gains,
                label: DesignMethod::FastestAtNominal.name().into(),
                pole_ratio: Some(ratio),
                pole_rad_s: Some(p),
                spectral_radius: rho,
            });
        }
    }
    best.expect("the scan is not empty")
}

/// `pole-ratio`: pole placement at `y0_mm` with p = `ratio` · a.
pub fn with_pole_ratio(m: &LoopModel, y0_mm: f64, ratio: f64) -> PidDesign {
    let (gains, p) = pole_placement(m, y0_mm, ratio);
    PidDesign {
        gains,
        label: format!("pole-ratio-{ratio:.1}"),
        pole_ratio: Some(ratio),
        pole_rad_s: Some(p),
        spectral_radius: m.spectral_radius(&gains, y0_mm),
    }
}

/// The worst spectral radius of `gains` over `gaps_mm`.
pub fn worst_radius(m: &LoopModel, gains: &PidGains<f64>, gaps_mm: &[f64]) -> f64 {
    gaps_mm
        .iter()
        .map(|&y| m.spectral_radius(gains, y))
        .fold(0.0, |a, b| if b.is_nan() { f64::INFINITY } else { a.max(b) })
}

/// Nelder–Mead minimisation of `f` from `x0` with initial steps `step`;
/// returns the best point and value.
fn nelder_mead(f: &dyn Fn(&[f64; 3]) -> f64, x0: [f64; 3], step: f64, max_evals: usize) -> ([f64; 3], f64) {
    let mut simplex: Vec<([f64; 3], f64)> = Vec::with_capacity(4);
    simplex.push((x0, f(&x0)));
    for i in 0..3 {
        let mut x = x0;
        x[i] += step;
        simplex.push((x, f(&x)));
    }
    let mut evals = 4;
    let combine = |a: &[f64; 3], b: &[f64; 3], t: f64| {
        let mut r = [0.0; 3];
        for i in 0..3 {
            r[i] = a[i] + t * (b[i] - a[i]);
        }
        r
    };
    while evals < max_evals {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[3].1);
        if (worst - best).abs() <= 1e-12 * best.abs().max(1e-12) {
            break;
        }
        let mut centroid = [0.0; 3];
        for (x, _) in &simplex[..3] {
            for i in 0..3 {
                centroid[i] += x[i] / 3.0;
            }
        }
        let xw = simplex[3].0;
        let xr = combine(&centroid, &xw, -1.0);
        let fr = f(&xr);
        evals += 1;
        if fr < simplex[0].1 {
            let xe = combine(&centroid, &xw, -2.0);
            let fe = f(&xe);
            evals += 1;
            simplex[3] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[2].1 {
            simplex[3] = (xr, fr);
        } else {
            let xc = if fr < simplex[3].1 { combine(&centroid, &xr, 0.5) } else { combine(&centroid, &xw, 0.5) };
            let fc = f(&xc);
            evals += 1;
            if fc < fr.min(simplex[3].1) {
                simplex[3] = (xc, fc);
            } else {
                let x0 = simplex[0].0;
                for s in simplex.iter_mut().skip(1) {
                    s.0 = combine(&x0, &s.0, 0.5);
                    s.1 = f(&s.0);
                    evals += 1;
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex[0]
}

/// Points of the frequency grid on which [`LoopModel::stability_margin`]
/// looks for min |1 + L|: log-spaced from [`MARGIN_GRID_LOW_HZ`] to the
/// Nyquist frequency (included); the grid minimum is then refined by
/// golden-section search between its neighbours.
pub const MARGIN_GRID_POINTS: usize = 120;
/// Golden-section iterations of the stability-margin refinement (each
/// shrinks the bracket by 0.618).
pub const MARGIN_REFINE_ITERATIONS: usize = 20;
/// Lowest frequency of the stability-margin grid (Hz).
pub const MARGIN_GRID_LOW_HZ: f64 = 0.1;

impl LoopModel {
    /// The stability margin s_m = min_ω |1 + L(e^{jωT})| = 1/M_s at
    /// `gap_mm` (python-control's `sm`: the distance of the Nyquist curve
    /// from −1), on [`MARGIN_GRID_POINTS`] log-spaced frequencies up to the
    /// Nyquist frequency, refined around the grid's minimum; 0 if it cannot
    /// be computed. The design's
    /// constraint; reports use [`Self::analyze`]'s refined sensitivity peak.
    pub fn stability_margin(&self, gains: &PidGains<f64>, gap_mm: f64) -> f64 {
        self.open_loop(gains, gap_mm).map_or(0.0, |l| margin_of(&l))
    }
}

/// The largest sampled plant (states) [`FastLoop`] takes.
const FAST_PLANT_STATES: usize = 4;
/// The controller's states: LPF_y, the PID's three, LPF_u.
const CONTROLLER_STATES: usize = 5;
const FAST_STATES: usize = FAST_PLANT_STATES + CONTROLLER_STATES;

/// `x · y` as the analysis module's matrix product of a 1-column by a
/// 1-row matrix computes it (an accumulator from 0, a zero left factor
/// skipped): `0.0 + x·y`, or 0 when x = 0.
#[inline]
fn product(x: f64, y: f64) -> f64 {
    if x != 0.0 {
        0.0 + x * y
    } else {
        0.0
    }
}

/// The loop at one gap for many gain sets: the spectral radius of the
/// unity-feedback closed loop of `plant.series(controller(gains))` with the
/// same floating-point operations, in the same order, as [`radius_of`] on
/// the models [`LoopModel::open_loop`] builds (the series connections, the
/// feedback and the eigenvalue iteration), bit for bit (tested), on stack
/// arrays: the scans and searches evaluate it hundreds of times.
#[derive(Debug, Clone)]
struct FastLoop {
    np: usize,
    ap: [[f64; FAST_PLANT_STATES]; FAST_PLANT_STATES],
    bp: [f64; FAST_PLANT_STATES],
    cp: [f64; FAST_PLANT_STATES],
    dp: f64,
    /// The two eq. (41) filters as built by [`low_pass`]: (β, α(1 + β), α).
    lpf_y: (f64, f64, f64),
    lpf_u: (f64, f64, f64),
}

impl FastLoop {
    /// The fast loop of a SISO plant with at most [`FAST_PLANT_STATES`]
    /// states and the two filters (one-state SISO models).
    fn new(plant: &StateSpace, lpf_y: &StateSpace, lpf_u: &StateSpace) -> Option<Self> {
        let np = plant.n_states();
        let siso = |l: &StateSpace| l.n_inputs() == 1 && l.n_outputs() == 1;
        if np > FAST_PLANT_STATES || !siso(plant) || lpf_y.n_states() != 1 || lpf_u.n_states() != 1 {
            return None;
        }
        if !(siso(lpf_y) && siso(lpf_u)) || lpf_y.c[(0, 0)] != 1.0 || lpf_u.c[(0, 0)] != 1.0 {
            return None;
        }
        let mut f = Self {
            np,
            ap: [[0.0; FAST_PLANT_STATES]; FAST_PLANT_STATES],
            bp: [0.0; FAST_PLANT_STATES],
            cp: [0.0; FAST_PLANT_STATES],
            dp: plant.d[(0, 0)],
            lpf_y: (lpf_y.a[(0, 0)], lpf_y.b[(0, 0)], lpf_y.d[(0, 0)]),
            lpf_u: (lpf_u.a[(0, 0)], lpf_u.b[(0, 0)], lpf_u.d[(0, 0)]),
        };
        for i in 0..np {
            for j in 0..np {
                f.ap[i][j] = plant.a[(i, j)];
            }
            f.bp[i] = plant.b[(i, 0)];
            f.cp[i] = plant.c[(0, i)];
        }
        Some(f)
    }

    /// ρ of the closed loop with `gains`; +∞ where [`radius_of`] gives +∞.
    fn radius(&self, gains: &PidGains<f64>) -> f64 {
        const INF: f64 = f64::INFINITY;
        let all_finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        // pid_model: states [e(k−1), e(k−2), u(k−1)].
        let (kp, ki, kd) = (gains.kp, gains.ki, gains.kd);
        let (c1, c2, dpid) = (-(kp + 2.0 * kd), kd, kp + ki + kd);
        if !all_finite(&[c1, c2, dpid]) {
            return INF;
        }
        let a_pid = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [c1, c2, 1.0]];
        let (b_pid, c_pid) = ([1.0, 0.0, dpid], [c1, c2, 1.0]);
        // X = LPF_y.series(PID): states [LPF_y, PID].
        let (ay, by, dy) = self.lpf_y;
        let mut ax = [[0.0; 4]; 4];
        ax[0][0] = ay;
        for i in 0..3 {
            ax[1 + i][0] = product(b_pid[i], 1.0);
            ax[1 + i][1..4].copy_from_slice(&a_pid[i]);
        }
        let bx = [by, product(b_pid[0], dy), product(b_pid[1], dy), product(b_pid[2], dy)];
        let cx = [product(dpid, 1.0), c_pid[0], c_pid[1], c_pid[2]];
        let dx = product(dpid, dy);
        if !(ax.iter().all(|r| all_finite(r)) && all_finite(&bx) && all_finite(&cx) && dx.is_finite()) {
            return INF;
        }
        // Controller = X.series(LPF_u): states [X, LPF_u].
        let (au, bu, du) = self.lpf_u;
        let mut ac = [[0.0; CONTROLLER_STATES]; CONTROLLER_STATES];
        for i in 0..4 {
            ac[i][..4].copy_from_slice(&ax[i]);
            ac[4][i] = product(bu, cx[i]);
        }
        ac[4][4] = au;
        let bc = [bx[0], bx[1], bx[2], bx[3], product(bu, dx)];
        let cc = [product(du, cx[0]), product(du, cx[1]), product(du, cx[2]), product(du, cx[3]), 1.0];
        let dc = product(du, dx);
        if !(ac.iter().all(|r| all_finite(r)) && all_finite(&bc) && all_finite(&cc) && dc.is_finite()) {
            return INF;
        }
        // Open loop = plant.series(controller): states [plant, controller].
        let (np, n) = (self.np, self.np + CONTROLLER_STATES);
        let mut a = [0.0; FAST_STATES * FAST_STATES];
        let (mut b, mut c) = ([0.0; FAST_STATES], [0.0; FAST_STATES]);
        for i in 0..np {
            a[i * n..i * n + np].copy_from_slice(&self.ap[i][..np]);
            b[i] = self.bp[i];
            c[i] = product(dc, self.cp[i]);
        }
        for i in 0..CONTROLLER_STATES {
            let row = &mut a[(np + i) * n..(np + i + 1) * n];
            for j in 0..np {
                row[j] = product(bc[i], self.cp[j]);
            }
            row[np..].copy_from_slice(&ac[i]);
            b[np + i] = product(bc[i], self.dp);
            c[np + i] = cc[i];
        }
        let d = product(dc, self.dp);
        if !(all_finite(&a[..n * n]) && all_finite(&b[..n]) && all_finite(&c[..n]) && d.is_finite()) {
            return INF;
        }
        // Unity negative feedback: A − B e C with e = 1/(1 + D).
        if 1.0 + d == 0.0 {
            return INF;
        }
        let e = 1.0 / (1.0 + d);
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] -= product(b[i], c[j]) * e;
            }
        }
        let scaled_finite = (0..n).all(|i| (b[i] * e).is_finite() && (c[i] * e).is_finite()) && (d * e).is_finite();
        if !scaled_finite {
            return INF;
        }
        neuroctl_analysis::eig::spectral_radius_in_place(
            &mut a[..n * n],
            n,
            neuroctl_analysis::eig::QR_MAX_ITERATIONS_PER_EIGENVALUE,
        )
        .unwrap_or(INF)
    }
}

/// ρ of the unity-feedback closed loop of `l`; +∞ if not computable.
fn radius_of(l: &StateSpace) -> f64 {
    l.feedback()
        .and_then(|c| c.poles())
        .map(|p| p.iter().map(|z| z.norm()).fold(0.0, f64::max))
        .unwrap_or(f64::INFINITY)
}

/// min |1 + L| of the discrete loop `l` (module docs of
/// [`LoopModel::stability_margin`]); 0 if not computable.
fn margin_of(l: &StateSpace) -> f64 {
    let Some(dt) = l.dt_s else { return 0.0 };
    let Ok(mut ev) = neuroctl_analysis::SisoResponse::new(l) else { return 0.0 };
    let (lo, hi) = (MARGIN_GRID_LOW_HZ.ln(), (0.5 / dt).ln());
    let n = MARGIN_GRID_POINTS;
    let at = |ev: &mut neuroctl_analysis::SisoResponse, ln_f: f64| {
        let f = if ln_f >= hi { 0.5 / dt } else { ln_f.exp() };
        ev.at_frequency(2.0 * std::f64::consts::PI * f).map_or(0.0, |v| (v + 1.0).norm())
    };
    let step = (hi - lo) / (n - 1) as f64;
    let (mut best_i, mut best) = (0, f64::INFINITY);
    for i in 0..n {
        let v = at(&mut ev, lo + step * i as f64);
        if v < best {
            (best_i, best) = (i, v);
        }
    }
    // Golden-section refinement between the neighbours of the grid minimum.
    let (mut a, mut b) = (lo + step * (best_i as f64 - 1.0).max(0.0), (lo + step * (best_i + 1) as f64).min(hi));
    let r = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..MARGIN_REFINE_ITERATIONS {
        let (c, d) = (b - r * (b - a), a + r * (b - a));
        if at(&mut ev, c) < at(&mut ev, d) {
            b = d;
        } else {
            a = c;
        }
    }
    best.min(at(&mut ev, 0.5 * (a + b)))
}

/// The loop at a set of gaps, with the sampled plants and the filters
/// built once (the searches evaluate thousands of gain sets).
#[derive(Debug, Clone)]
pub struct RangeModel {
    dt_s: f64,
    plants: Vec<Option<StateSpace>>,
    lpf_y: Option<StateSpace>,
    lpf_u: Option<StateSpace>,
    /// Per gap, the radius evaluator when the models fit it.
    fast: Vec<Option<FastLoop>>,
}

impl RangeModel {
    /// The loop of `m` at `gaps_mm`.
    pub fn new(m: &LoopModel, gaps_mm: &[f64]) -> Self {
        let plants: Vec<Option<StateSpace>> = gaps_mm.iter().map(|&y| m.plant_at(y).ok()).collect();
        let lpf_y = low_pass(m, m.measurement_filter_hz).ok();
        let lpf_u = low_pass(m, m.output_filter_hz).ok();
        let fast = plants
            .iter()
            .map(|p| match (p, &lpf_y, &lpf_u) {
                (Some(p), Some(ly), Some(lu)) => FastLoop::new(p, ly, lu),
                _ => None,
            })
            .collect();
        Self { dt_s: m.dt_s, plants, lpf_y, lpf_u, fast }
    }

    /// ρ of the closed loop with `gains` at the `i`-th gap: the value
    /// [`LoopModel::spectral_radius`] gives there (+∞ if not computable).
    fn radius_at(&self, i: usize, gains: &PidGains<f64>) -> f64 {
        match (&self.fast[i], &self.plants[i], &self.lpf_y, &self.lpf_u) {
            (Some(f), ..) => f.radius(gains),
            (None, Some(p), Some(ly), Some(lu)) => pid_model(gains, self.dt_s)
                .and_then(|pid| ly.series(&pid))
                .and_then(|x| x.series(lu))
                .and_then(|c| p.series(&c))
                .map_or(f64::INFINITY, |l| radius_of(&l)),
            _ => f64::INFINITY,
        }
    }

    /// The worst radius over the gaps (`fold` as the searches do: NaN → +∞).
    fn fold_radii(&self, gains: &PidGains<f64>) -> f64 {
        (0..self.plants.len()).map(|i| self.radius_at(i, gains)).fold(0.0, |a, b| {
            if b.is_nan() {
                f64::INFINITY
            } else {
                a.max(b)
            }
        })
    }

    fn open_loops(&self, gains: &PidGains<f64>) -> Vec<Option<StateSpace>> {
        let (Some(ly), Some(lu), Ok(pid)) = (&self.lpf_y, &self.lpf_u, pid_model(gains, self.dt_s)) else {
            return vec![None; self.plants.len()];
        };
        let Ok(c) = ly.series(&pid).and_then(|x| x.series(lu)) else {
            return vec![None; self.plants.len()];
        };
        self.plants.iter().map(|p| p.as_ref().and_then(|p| p.series(&c).ok())).collect()
    }

    /// The worst spectral radius of `gains` over the gaps.
    pub fn worst_radius(&self, gains: &PidGains<f64>) -> f64 {
        self.fold_radii(gains)
    }

    /// `(worst ρ, worst s_m)` of `gains` over the gaps (s_m only when every
    /// radius is below 1, else 0).
    pub fn worst_radius_and_margin(&self, gains: &PidGains<f64>) -> (f64, f64) {
        let rho = self.fold_radii(gains);
        if rho.is_nan() || rho >= 1.0 {
            return (rho, 0.0);
        }
        let loops = self.open_loops(gains);
        let sm = loops.iter().map(|l| l.as_ref().map_or(0.0, margin_of)).fold(f64::INFINITY, f64::min);
        (rho, sm)
    }
}

/// The worst stability margin min_Y s_m(Y) of `gains` over `gaps_mm`.
pub fn worst_stability_margin(m: &LoopModel, gains: &PidGains<f64>, gaps_mm: &[f64]) -> f64 {
    gaps_mm.iter().map(|&y| m.stability_margin(gains, y)).fold(f64::INFINITY, f64::min)
}

/// The robust-range objective to minimise: −k_i when the loop is stable
/// at every gap with min_Y s_m(Y) ≥ `sm_min` (a value < 0), else
/// 1 + (`sm_min` − min_Y s_m) when stable, else 2 + max_Y ρ (> 0: every
/// feasible gain set beats every infeasible one, and stability comes first).
pub fn robust_objective(r: &RangeModel, gains: &PidGains<f64>, sm_min: f64) -> f64 {
    let (rho, sm) = r.worst_radius_and_margin(gains);
    if rho.is_nan() || rho >= 1.0 {
        return if rho.is_finite() { 2.0 + rho } else { f64::MAX };
    }
    if sm >= sm_min {
        -gains.ki
    } else {
        1.0 + (sm_min - sm)
    }
}

/// The most robust stable gains: minimises `2 + ρ` while unstable, then
/// −min_Y s_m.
fn most_robust_objective(r: &RangeModel, gains: &PidGains<f64>) -> f64 {
    let (rho, sm) = r.worst_radius_and_margin(gains);
    if rho < 1.0 {
        -sm
    } else if rho.is_finite() {
        2.0 + rho
    } else {
        f64::MAX
    }
}

/// Minimises `f` over log-gains by Nelder–Mead from `g0`, restarted from
/// its own result (module docs); returns the gains and `f` there.
fn refine(f: &dyn Fn(&PidGains<f64>) -> f64, g0: PidGains<f64>) -> (PidGains<f64>, f64) {
    let to_gains = |th: &[f64; 3]| PidGains { kp: th[0].exp(), ki: th[1].exp(), kd: th[2].exp() };
    let ft = |th: &[f64; 3]| f(&to_gains(th));
    let mut theta = [g0.kp.ln(), g0.ki.ln(), g0.kd.ln()];
    let mut best = ft(&theta);
    for _ in 0..ROBUST_MAX_RESTARTS {
        let (th, v) = nelder_mead(&ft, theta, std::f64::consts::LN_2, ROBUST_MAX_EVALS);
        let improvement = best - v;
        if v < best {
            theta = th;
            best = v;
        }
        if improvement.is_nan() || improvement < ROBUST_RESTART_TOL {
            break;
        }
    }
    (to_gains(&theta), best)
}

/// `robust-range` (module docs, "The robust-range search"): the largest
/// k_i such that the loop is stable with M_s ≤ M_s,max at every gap of
/// `gaps_mm`, M_s,max the sensitivity peak of the `fastest-at-nominal`
/// design at `design_gap_mm`. Its `spectral_radius` is the worst radius.
pub fn robust_range(m: &LoopModel, gaps_mm: &[f64], design_gap_mm: f64) -> RobustDesign {
    let range = RangeModel::new(m, gaps_mm);
    // 1. Start: the pole-placement family over the range, by worst radius.
    let mut start: Option<(PidGains<f64>, f64)> = None;
    for &y in gaps_mm {
        for step in 0..=28 {
            let (g, _) = pole_placement(m, y, 0.2 + 0.1 * step as f64);
            let w = range.worst_radius(&g);
            if start.is_none_or(|(_, b)| w < b) {
                start = Some((g, w));
            }
        }
    }
    let g0 = start.map_or(PidGains { kp: 1.0, ki: 0.01, kd: 10.0 }, |(g, _)| g);
    // 2. The most robust stable gain set: max min_Y s_m (from g0).
    let (g1, f1) = refine(&|g| most_robust_objective(&range, g), g0);
    // 3. The bound: the stability margin the fastest design has at its own gap.
    let nominal = fastest_at(m, design_gap_mm);
    let sm_min = m.stability_margin(&nominal.gains, design_gap_mm);
    // 4. The largest integral gain within the bound (from g1).
    let (g2, f2) = refine(&|g| robust_objective(&range, g, sm_min), g1);
    let feasible = f2 < 0.0;
    let gains = if feasible { g2 } else { g1 };
    RobustDesign {
        design: PidDesign {
            gains,
            label: DesignMethod::RobustRange.name().into(),
            pole_ratio: None,
            pole_rad_s: None,
            spectral_radius: range.worst_radius(&gains),
        },
        max_sensitivity: 1.0 / sm_min,
        best_worst_sensitivity: if f1 < 0.0 { -1.0 / f1 } else { f64::INFINITY },
        worst_sensitivity: 1.0 / range.worst_radius_and_margin(&gains).1,
        feasible,
    }
}

/// What the robust-range search found, beside the design.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustDesign {
    /// The design.
    pub design: PidDesign,
    /// M_s,max: the bound on the sensitivity peak at every gap (the
    /// fastest-at-nominal design's own M_s at its design gap).
    pub max_sensitivity: f64,
    /// The smallest worst-case M_s any gain set of the search reached (step 2).
    pub best_worst_sensitivity: f64,
    /// The result's worst-case M_s over the range.
    pub worst_sensitivity: f64,
    /// False when no gain set met the bound: the result is then step 2's.
    pub feasible: bool,
}

type DesignKey = (Vec<u64>, DesignMethod, u64, u64, Vec<u64>);
/// The memo of [`design`], keyed by the bits of the loop model and the spec.
static CACHE: std::sync::Mutex<Vec<(DesignKey, PidDesign)>> = std::sync::Mutex::new(Vec::new());

/// Empties the memo of [`design`].
pub fn clear_cache() {
    CACHE.lock().unwrap_or_else(|e| e.into_inner()).clear();
}

/// The design `spec` on model `m`, memoized (the robust search costs
/// about a thousand loop evaluations).
pub fn design(m: &LoopModel, spec: &DesignSpec) -> PidDesign {
    let key: DesignKey = (
        m.cache_key(),
        spec.method,
        spec.pole_ratio.to_bits(),
        spec.gap_mm.to_bits(),
        spec.gaps_mm.iter().map(|v| v.to_bits()).collect(),
    );
    if let Some((_, d)) = CACHE.lock().expect("cache lock").iter().find(|(k, _)| *k == key) {
        return d.clone();
    }
    let d = match spec.method {
        DesignMethod::FastestAtNominal => fastest_at(m, spec.gap_mm),
        DesignMethod::PoleRatio => with_pole_ratio(m, spec.gap_mm, spec.pole_ratio),
        DesignMethod::RobustRange => robust_range(m, &spec.gaps_mm, spec.gap_mm).design,
    };
    let mut cache = CACHE.lock().expect("cache lock");
    if cache.len() > 256 {
        cache.clear();
    }
    cache.push((key, d.clone()));
    d
}

/// The designs `neuroctl design` and `reproduce` compare: `fastest-at-nominal`,
/// `pole-ratio` 1.0 and 1.5, `robust-range` (with the design gap and range
/// of `base`), and `base` itself if it is none of these.
pub fn compared_specs(base: &DesignSpec) -> Vec<DesignSpec> {
    let with = |method, pole_ratio| DesignSpec { method, pole_ratio, ..base.clone() };
    let mut v = vec![
        with(DesignMethod::FastestAtNominal, base.pole_ratio),
        with(DesignMethod::PoleRatio, 1.0),
        with(DesignMethod::PoleRatio, 1.5),
        with(DesignMethod::RobustRange, base.pole_ratio),
    ];
    if !v.iter().any(|s| s.label() == base.label()) {
        v.push(base.clone());
    }
    v
}

/// A gain set's continuous-time equivalents `(K_p V/mm, K_I V/(mm·s), K_D V·s/mm)`:
/// K_I = k_i / T, K_D = k_d · T.
pub fn continuous(g: &PidGains<f64>, dt_s: f64) -> (f64, f64, f64) {
    (g.kp, g.ki / dt_s, g.kd * dt_s)
}

/// One gap's analysis as JSON (module docs of [`neuroctl_analysis`] for the
/// definitions; `null` where a margin is infinite or not computable).
fn gap_json(m: &LoopModel, gains: &PidGains<f64>, gap_mm: f64) -> serde_json::Value {
    use serde_json::json;
    let sens = m.one_step_sensitivity(gap_mm);
    let a = match m.analyze(gains, gap_mm) {
        Ok(a) => a,
        Err(e) => return json!({ "gap_mm": gap_mm, "error": e.to_string(), "one_step_sensitivity_mm_per_v": sens }),
    };
    let gm = |upper: bool| {
        a.phase_crossovers
            .iter()
            .filter(|p| p.gain_margin.is_finite() && (p.gain_margin > 1.0) == upper)
            .map(|p| p.gain_margin_db)
            .fold(None, |best: Option<f64>, v| Some(best.map_or(v, |b| if upper { b.min(v) } else { b.max(v) })))
    };
    let poles: Vec<serde_json::Value> = a
        .closed_loop_poles
        .iter()
        .zip(&a.closed_loop_poles_s)
        .map(|(z, s)| json!({ "z": [z.re, z.im], "s_per_s": [s.re, s.im] }))
        .collect();
    json!({
        "gap_mm": gap_mm,
        "spectral_radius": a.spectral_radius,
        "stable": a.stable,
        "gain_margin_db": a.gain_margin.map(|g| g.gain_margin_db),
        "gain_margin_upper_db": gm(true),
        "gain_margin_lower_db": gm(false),
        "phase_margin_deg": a.phase_margin.map(|g| g.phase_margin_deg),
        "crossover_hz": a.phase_margin.map(|g| g.frequency_hz),
        "delay_margin_s": a.delay_margin.map(|d| d.delay_s),
        "delay_margin_samples": a.delay_margin.and_then(|d| d.delay_samples),
        "sensitivity_peak": a.stable.then_some(a.sensitivity_peak.ms),
        "closed_loop_poles": poles,
        "continuous_gains": gains_json(gains, m.dt_s).1,
        "one_step_sensitivity_mm_per_v": sens,
    })
}

fn gains_json(g: &PidGains<f64>, dt_s: f64) -> (serde_json::Value, serde_json::Value) {
    use serde_json::json;
    let (kp, ki, kd) = continuous(g, dt_s);
    (
        json!({
            "kp": { "value": g.kp, "unit": "V/mm" },
            "ki": { "value": g.ki, "unit": "V/mm per sample (K_I T)" },
            "kd": { "value": g.kd, "unit": "V/mm per sample (K_D / T)" },
        }),
        json!({
            "K_p": { "value": kp, "unit": "V/mm" },
            "K_I": { "value": ki, "unit": "V/(mm·s)" },
            "K_D": { "value": kd, "unit": "V·s/mm" },
        }),
    )
}

/// `neuroctl design SCENARIO --json`: the scenario's design, its gains
/// (discrete and continuous), the analysis of its loop at every gap of
/// `controller.design.gaps_mm`, and the compared designs' gains and radii.
pub fn json(s: &super::scenario::MaglevScenario) -> serde_json::Value {
    use serde_json::json;
    let (dm, lm) = (s.design_model(), s.loop_model());
    let spec = s.controller.design.spec();
    let d = design(&dm, &spec);
    let c = &s.controller.gains;
    let gains = PidGains { kp: c.kp, ki: c.ki, kd: c.kd };
    let (discrete, cont) = gains_json(&gains, lm.dt_s);
    let gaps: Vec<serde_json::Value> = spec.gaps_mm.iter().map(|&y| gap_json(&lm, &gains, y)).collect();
    let methods: Vec<serde_json::Value> = compared_specs(&spec)
        .iter()
        .map(|sp| {
            let dd = design(&dm, sp);
            let (g, gc) = gains_json(&dd.gains, dm.dt_s);
            json!({
                "label": sp.label(),
                "method": sp.method.name(),
                "pole_ratio": dd.pole_ratio,
                "gains": g,
                "continuous_gains": gc,
                "spectral_radius": spec.gaps_mm.iter().map(|&y| json!({ "gap_mm": y, "value": dm.spectral_radius(&dd.gains, y) })).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "system": "maglev",
        "docs": "docs/paper-b-maglev.md#pid-baseline-design",
        "loop": {
            "dt_s": lm.dt_s,
            "delay_s": lm.delay_s,
            "measurement_filter_hz": lm.measurement_filter_hz,
            "output_filter_hz": lm.output_filter_hz,
            "prewarp": lm.prewarp,
            "open_loop": "L = LPF_u · PID · LPF_y · G, unity negative feedback; G the sampled plant from ũ (V) to the gap (mm)",
        },
        "design": {
            "method": spec.method.name(),
            "label": spec.label(),
            "pole_ratio": d.pole_ratio,
            "pole_rad_s": d.pole_rad_s,
            "gap_mm": spec.gap_mm,
            "gaps_mm": spec.gaps_mm,
            "figure_of_merit_spectral_radius": d.spectral_radius,
        },
        "gains_source": if gains == d.gains { "design" } else { "controller.gains" },
        "gains": discrete,
        "continuous_gains": cont,
        "gaps": gaps,
        "methods": methods,
    })
}

/// `neuroctl design SCENARIO`: the compared designs' gains and spectral
/// radius at every gap, then the scenario's gains and their margins.
pub fn report(s: &super::scenario::MaglevScenario) -> String {
    use std::fmt::Write;
    let (dm, lm) = (s.design_model(), s.loop_model());
    let spec = s.controller.design.spec();
    let gaps = &spec.gaps_mm;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Baseline designs (docs/paper-b-maglev.md#pid-baseline-design, crates/maglev/src/design.rs) on the {} \
         plant: T = {} ms, computation delay {} ms, filters {} Hz (measurement) / {} Hz (output){}; design gap {} mm.",
        match (s.controller.design.plant, s.plant.drive) {
            (super::scenario::DesignPlant::Scenario, _) => "scenario's own",
            (_, super::scenario::DriveConfig::Voltage) => "nominal voltage-driven",
            _ => "nominal",
        },
        dm.dt_s * 1e3,
        dm.delay_s * 1e3,
        dm.measurement_filter_hz,
        dm.output_filter_hz,
        if dm.prewarp { ", pre-warped" } else { "" },
        spec.gap_mm
    );
    let (a, _) = linearize(&dm.plant, spec.gap_mm * 1e-3);
    let _ = writeln!(out, "Open-loop unstable pole at the design gap: a = {:.1} rad/s.", a[1][0].sqrt());
    let _ = writeln!(out, "{:<56}spectral radius ρ of the sampled loop at", "");
    let mut head = format!("{:<20} {:>5} {:>9} {:>9} {:>9}  ", " design", "p/a", "kp", "ki", "kd");
    for y in gaps {
        let _ = write!(head, " {:>9}", format!("{y} mm"));
    }
    let _ = writeln!(out, "{head}");
    for sp in compared_specs(&spec) {
        let d = design(&dm, &sp);
        let ratio = d.pole_ratio.map(|r| format!("{r:.2}")).unwrap_or_else(|| "-".into());
        let mark = if sp.label() == spec.label() { "*" } else { " " };
        let mut line = format!(
            "{mark}{:<19} {:>5} {:>9.4} {:>9.5} {:>9.3}  ",
            sp.label(),
            ratio,
            d.gains.kp,
            d.gains.ki,
            d.gains.kd
        );
        for &y in gaps {
            let _ = write!(line, " {:>9.4}", dm.spectral_radius(&d.gains, y));
        }
        let _ = writeln!(out, "{line}");
    }
    let _ = writeln!(
        out,
        "(* the scenario's controller.design.method; radius < 1: the sampled linear loop is stable there)"
    );
    let c = &s.controller.gains;
    let gains = PidGains { kp: c.kp, ki: c.ki, kd: c.kd };
    let d = design(&dm, &spec);
    let (kpc, kic, kdc) = continuous(&gains, lm.dt_s);
    let _ = writeln!(
        out,
        "\nScenario gains ({}): kp = {:.4}, ki = {:.5}, kd = {:.3} (V/mm per sample); continuous K_p = {:.4} V/mm, \
         K_I = {:.2} V/(mm·s), K_D = {:.5} V·s/mm.",
        if gains == d.gains { format!("designed, {}", spec.label()) } else { "given in [controller.gains]".into() },
        gains.kp,
        gains.ki,
        gains.kd,
        kpc,
        kic,
        kdc
    );
    let _ = writeln!(
        out,
        "Their sampled loop on the scenario's plant (GM: the gain margin nearest 1; delay margin from the gain \
         crossovers; M_s the sensitivity peak; both n/a for an unstable loop, which has no margin):"
    );
    let _ = writeln!(
        out,
        "  {:>6}  {:>8}  {:>9}  {:>8}  {:>9}  {:>13}  {:>6}  verdict",
        "gap", "radius", "GM (dB)", "PM (°)", "f_c (Hz)", "delay margin", "M_s"
    );
    let opt = |v: Option<f64>, p: usize| v.map(|x| format!("{x:.p$}")).unwrap_or_else(|| "inf".into());
    for &y in gaps {
        match lm.analyze(&gains, y) {
            Ok(a) => {
                let rho = a.spectral_radius.unwrap_or(f64::NAN);
                let dm_txt = match (a.stable, a.delay_margin) {
                    (false, _) => "n/a".to_string(),
                    (true, Some(d)) => format!("{:.2} samples", d.delay_samples.unwrap_or(f64::NAN)),
                    (true, None) => "inf".into(),
                };
                // A sensitivity peak is a margin of a stable loop only.
                let ms = if a.stable { format!("{:.2}", a.sensitivity_peak.ms) } else { "n/a".into() };
                let _ = writeln!(
                    out,
                    "  {:>3} mm  {:>8.4}  {:>9}  {:>8}  {:>9}  {:>13}  {:>6}  {}",
                    y,
                    rho,
                    opt(a.gain_margin.map(|g| g.gain_margin_db), 2),
                    opt(a.phase_margin.map(|g| g.phase_margin_deg), 1),
                    opt(a.phase_margin.map(|g| g.frequency_hz), 1),
                    dm_txt,
                    ms,
                    if a.stable { "stable" } else { "UNSTABLE" }
                );
            }
            Err(e) => {
                let _ = writeln!(out, "  {y:>3} mm  analysis failed: {e}");
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use neuroctl_core::rk4::Rk4;

    fn model() -> LoopModel {
        LoopModel {
            plant: MaglevParams::default(),
            amp_gain_a_per_v: 1.1,
            voltage_gain_v_per_v: 2.5,
            dt_s: 1e-3,
            delay_s: 0.0,
            output_filter_hz: 200.0,
            measurement_filter_hz: 300.0,
            prewarp: false,
        }
    }

    const GAPS: [f64; 7] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
    const POLE_TOLERANCE: f64 = 1e-4;
    /// |ρ − 1| at a margin: the crossing found by the frequency sweep (refined
    /// to 1e-12) against the eigenvalues of the scaled loop.
    const MARGIN_RADIUS_TOLERANCE: f64 = 1e-6;

    #[test]
    fn linearization_has_the_unstable_pole_sqrt_2g_over_y0() {
        for mm in [1.0, 4.0, 7.0] {
            let (a, _) = linearize(&MaglevParams::default(), mm * 1e-3);
            let pole = a[1][0].sqrt();
            let expected = (2.0 * 9.81 / (mm * 1e-3)).sqrt();
            assert!((pole / expected - 1.0).abs() < POLE_TOLERANCE, "{pole} vs {expected}");
        }
    }

    #[test]
    fn placed_poles_solve_the_characteristic_polynomial() {
        let m = model();
        for (mm, ratio) in [(4.0, 1.5), (2.0, 1.0), (6.0, 2.2)] {
            let (g, p) = pole_placement(&m, mm, ratio);
            let (a, _) = linearize(&m.plant, mm * 1e-3);
            let k = 1000.0 * -a[1][2] * m.amp_gain_a_per_v;
            let (kp, ki, kd) = continuous(&g, m.dt_s);
            // s³ + K K_D s² + (K K_p − a²) s + K K_I = (s + p)³: every coefficient.
            let c = [k * kd, k * kp - a[1][0], k * ki];
            let want = [3.0 * p, 3.0 * p * p, p * p * p];
            for (c, w) in c.iter().zip(want) {
                assert!((c / w - 1.0).abs() < 1e-9, "{c} vs {w}");
            }
        }
    }

    #[test]
    fn without_a_controller_the_sampled_loop_is_unstable_at_e_to_the_a_t() {
        let rho = model().spectral_radius(&PidGains::default(), 4.0);
        let expected = ((2.0 * 9.81 / 4e-3f64).sqrt() * 1e-3).exp();
        assert!((rho - expected).abs() < 1e-6, "{rho} vs {expected}");
    }

    #[test]
    fn fastest_at_nominal_is_the_minimum_of_its_scan_and_stable_there() {
        let m = model();
        let d = fastest_at(&m, 4.0);
        assert!(d.spectral_radius < 1.0);
        for ratio in [0.8, 1.2, 1.7, 1.9, 2.4] {
            let (g, _) = pole_placement(&m, 4.0, ratio);
            assert!(m.spectral_radius(&g, 4.0) >= d.spectral_radius);
        }
    }

    #[test]
    fn the_gain_margins_put_the_scaled_loop_on_the_unit_circle() {
        // L → c·L scales every PID gain by c: at c = GM the analysis module's
        // frequency-domain margin and the design's eigenvalues must agree.
        let m = model();
        let g = fastest_at(&m, 4.0).gains;
        let a = m.analyze(&g, 4.0).unwrap();
        assert!(a.stable && a.phase_crossovers.len() >= 2, "{a:?}");
        // (The crossover at ω = 0 is the integrator's: there c → 0 and the
        // integrator's pole sits at z = 1.)
        for pc in &a.phase_crossovers {
            let c = pc.gain_margin;
            let scaled = PidGains { kp: c * g.kp, ki: c * g.ki, kd: c * g.kd };
            let poles = m.closed_loop_poles(&scaled, 4.0).unwrap();
            let nearest = poles.iter().map(|z| (z.norm() - 1.0).abs()).fold(f64::INFINITY, f64::min);
            assert!(nearest < MARGIN_RADIUS_TOLERANCE, "GM {c} at {} Hz: nearest |z| − 1 = {nearest}", pc.frequency_hz);
        }
        // Inside the margins the loop is stable, outside it is not.
        let upper = a.phase_crossovers.iter().map(|p| p.gain_margin).filter(|c| *c > 1.0).fold(f64::INFINITY, f64::min);
        let lower = a.phase_crossovers.iter().map(|p| p.gain_margin).filter(|c| *c < 1.0).fold(0.0, f64::max);
        let scaled = |c: f64| m.spectral_radius(&PidGains { kp: c * g.kp, ki: c * g.ki, kd: c * g.kd }, 4.0);
        assert!(scaled(0.99 * upper) < 1.0 && scaled(1.01 * upper) > 1.0, "upper GM {upper}");
        assert!(scaled(1.01 * lower) < 1.0 && scaled(0.99 * lower) > 1.0, "lower GM {lower}");
        // The analysis module's author's numbers at 4 mm.
        assert!((a.gain_margin_db() - 3.85).abs() < 0.01, "{}", a.gain_margin_db());
        assert!((a.phase_margin_deg() - 16.6).abs() < 0.1, "{}", a.phase_margin_deg());
    }

    #[test]
    fn a_whole_sample_of_delay_is_the_zoh_plant_behind_a_unit_delay() {
        let m = model();
        let g = fastest_at(&m, 4.0).gains;
        let delayed = LoopModel { delay_s: m.dt_s, ..m };
        let z1 = StateSpace::siso(Matrix::from_rows(&[[0.0]]).unwrap(), &[1.0], &[1.0], 0.0, Some(m.dt_s)).unwrap();
        let explicit = z1.series(&m.plant_at(4.0).unwrap()).unwrap().series(&m.controller(&g).unwrap()).unwrap();
        let (a, b) = (radius_of(&delayed.open_loop(&g, 4.0).unwrap()), radius_of(&explicit));
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        // And it destabilizes the designed loop (delay margin 0.77 samples).
        assert!(a > 1.0, "{a}");
    }

    #[test]
    fn a_fractional_delay_at_the_delay_margin_puts_the_loop_near_the_unit_circle() {
        // The modified z-transform of a delay τ = DM is not exactly
        // e^{−jωτ}·L (the hold's aliasing), so the radius is near 1, not at it.
        const FRACTIONAL_DELAY_TOLERANCE: f64 = 0.01;
        let m = model();
        let g = fastest_at(&m, 4.0).gains;
        let dm = m.analyze(&g, 4.0).unwrap().delay_margin_s();
        assert!(dm > 0.0 && dm < m.dt_s, "{dm}");
        let at = |tau: f64| LoopModel { delay_s: tau, ..m }.spectral_radius(&g, 4.0);
        assert!((at(dm) - 1.0).abs() < FRACTIONAL_DELAY_TOLERANCE, "{}", at(dm));
        assert!(at(0.5 * dm) < 1.0 && at((1.5 * dm).min(m.dt_s)) > 1.0);
    }

    #[test]
    fn robust_range_is_stable_over_the_range_and_beats_fastest_at_nominal_there() {
        let m = model();
        let r = robust_range(&m, &GAPS, 4.0);
        let fastest = fastest_at(&m, 4.0);
        let worst = |g: &PidGains<f64>| GAPS.iter().map(|&y| m.spectral_radius(g, y)).fold(0.0, f64::max);
        assert!(r.feasible);
        assert!(worst(&r.design.gains) < 1.0, "{}", worst(&r.design.gains));
        assert!(worst(&r.design.gains) < worst(&fastest.gains));
        // Its sensitivity peak is within the bound at every gap (the
        // analysis module's refined peak; the search used a grid).
        for y in GAPS {
            let ms = m.analyze(&r.design.gains, y).unwrap().sensitivity_peak.ms;
            assert!(ms <= r.max_sensitivity * 1.001, "{y} mm: M_s {ms} > {}", r.max_sensitivity);
        }
        // The bound is the fastest design's own peak at 4 mm.
        let own = m.analyze(&fastest.gains, 4.0).unwrap().sensitivity_peak.ms;
        assert!((r.max_sensitivity / own - 1.0).abs() < 1e-3, "{} vs {own}", r.max_sensitivity);
    }

    #[test]
    fn the_one_step_sensitivity_is_the_nonlinear_plants_response_to_one_held_sample() {
        // At equilibrium, hold ũ = δ for one sample (I_cmd = σ(U₀ − δ)) and
        // read the gap: α_y · ΔY/δ is ∂ỹ(k)/∂ũ(k−1).
        let m = model();
        let plant = Maglev::new(m.plant);
        let (alpha, _) = filter_coefficients(&m, m.measurement_filter_hz);
        for mm in [1.0, 4.0, 7.0] {
            let i0 = plant.equilibrium_current(mm * 1e-3);
            let delta = 1e-4;
            let mut x = [mm * 1e-3, 0.0, i0];
            Rk4::<f64, 3>::new().advance(&plant, 0.0, &mut x, &(i0 - m.amp_gain_a_per_v * delta), m.dt_s, 64);
            let measured = alpha * (x[0] - mm * 1e-3) * 1e3 / delta;
            let s = m.one_step_sensitivity(mm);
            assert!(s > 0.0 && (measured / s - 1.0).abs() < 1e-3, "{mm} mm: {measured} vs {s}");
        }
        // It grows as the gap shrinks (the plant gain ∝ 1/Y₀).
        assert!(m.one_step_sensitivity(1.0) > m.one_step_sensitivity(4.0));
        assert!(m.one_step_sensitivity(4.0) > m.one_step_sensitivity(7.0));
    }

    #[test]
    fn the_stability_margin_is_the_inverse_of_the_analysis_sensitivity_peak() {
        const MARGIN_TOLERANCE: f64 = 1e-4;
        let m = model();
        let g = fastest_at(&m, 4.0).gains;
        for y in [3.0, 4.0, 7.0] {
            let sm = m.stability_margin(&g, y);
            let ms = m.analyze(&g, y).unwrap().sensitivity_peak.ms;
            assert!((sm * ms - 1.0).abs() < MARGIN_TOLERANCE, "{y} mm: {sm} vs 1/{ms}");
        }
    }

    /// The radius evaluator of the scans and searches is the state-space
    /// path bit for bit: with and without a computation delay (3- and
    /// 4-state plants), pre-warped or not, over gains from the scan's
    /// range, the robust search's extremes and values that overflow.
    #[test]
    fn the_fast_radius_is_the_state_space_radius_bit_for_bit() {
        let mut cases = 0;
        for (delay_s, prewarp) in [(0.0, false), (2.5e-4, false), (1e-4, true)] {
            let m = LoopModel { delay_s, prewarp, ..model() };
            let gaps = [1.0, 2.5, 4.0, 7.0];
            let range = RangeModel::new(&m, &gaps);
            for (i, &y) in gaps.iter().enumerate() {
                let mut gains: Vec<PidGains<f64>> =
                    (0..40).map(|k| pole_placement(&m, y, 0.2 + 0.07 * k as f64).0).collect();
                gains.push(PidGains { kp: 1e-9, ki: 1e-12, kd: 1e-9 });
                gains.push(PidGains { kp: 3e5, ki: 2e4, kd: 9e6 });
                gains.push(PidGains { kp: 1e300, ki: 1e300, kd: 1e300 });
                gains.push(PidGains { kp: f64::INFINITY, ki: 0.0, kd: 1.0 });
                gains.push(PidGains { kp: 0.0, ki: 0.0, kd: 0.0 });
                for g in &gains {
                    let (fast, slow) = (range.radius_at(i, g), m.spectral_radius(g, y));
                    assert_eq!(fast.to_bits(), slow.to_bits(), "{y} mm, {g:?}: {fast} vs {slow}");
                    cases += 1;
                }
            }
            assert!(range.fast.iter().all(Option::is_some), "the fast path is the one tested");
        }
        assert!(cases > 500);
    }
}
