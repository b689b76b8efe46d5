//! CNC X-Y table driven by two PMSMs in torque mode — paper A §II,
//! eqs. (1)–(6), docs/paper-a-xy-table.md#plant (corrected).
//!
//! Per axis i ∈ {x, y}, at the motor shaft (drive-level J, B, K_t; the
//! identified values are not the physical rotor ones):
//!
//! ```text
//! J_i θ̈_i + B_i θ̇_i + T_L,i + T_f,i(θ̇_i) = K_t,i i_q,i                (3)
//! τ_lag di_q,i/dt = U_i − i_q,i          (torque-loop lag, docs/paper-a-xy-table.md#plant)
//! T_f(ω) = [F_c + (F_s − F_c) exp(−(ω/ω_s)²)] sgn(ω) + K_v ω          (4)
//! T_L,i = κ_a J_i θ̈_j + κ_v B_i θ̇_j + T_rip sin(θ_i) + T_ext,i(t)
//! d_i = θ_i · lead / (2π)                                  (table position)
//! ```
//!
//! so θ̈ = A_p θ̇ + B_p U + C_p (T_L + T_f) with A_p = −B/J, B_p = K_t/J
//! (the paper prints J/K_t), C_p = −1/J.
//!
//! **sgn.** Fixed-step RK4 cannot integrate the discontinuous sgn: the model
//! uses the smooth sign `tanh(ω/ω_c)` with ω_c = 0.02 rad/s (12.7 µm/s at the
//! table), far below the Stribeck velocity ω_s = 0.785 rad/s, so away from
//! zero velocity the curve is eq. (4) to within `1 − tanh(|ω|/ω_c)` (below
//! 1e-12 relative for |ω| > 0.3 rad/s). Near zero it acts as a very stiff
//! viscous band, which is how stiction appears to a 1 kHz controller.
//!
//! **Cross-coupling.** T_L,i contains the other axis' acceleration, so the
//! two accelerations are solved together from the 2×2 system
//! `[[1, κ_a], [κ_a, 1]] [θ̈_x, θ̈_y]ᵀ = [f_x/J_x, f_y/J_y]ᵀ` (κ_a < 1).
//!
//! **Travel.** Each axis stops inelastically at 0 and at its travel length.
//!
//! **Two-mass option** ([`ComplianceParams`], off by default,
//! docs/paper-a-xy-table.md#rig-options). The screw and coupling compliance
//! splits an axis into a motor side J_m = (1 − ρ)J and a table side
//! J_l = ρJ joined by a torsional spring k and damper c (at the motor
//! shaft); B is split in the same ratio, friction, load and coupling act on
//! the table side, the ripple on the motor side:
//!
//! ```text
//! J_m θ̈_m = K_t i − (1 − ρ)B θ̇_m − T_s − T_rip sin θ_m
//! J_l θ̈_l = T_s − ρB θ̇_l − T_f(θ̇_l) − κ_a J θ̈_l,j − κ_v B θ̇_l,j − T_ext
//! T_s = k (θ_m − θ_l) + c (θ̇_m − θ̇_l),   k = ω_r² μ,  c = 2 ζ_r ω_r μ,  μ = ρ(1 − ρ)J
//! ```
//!
//! with ω_r = 2π f_r the free two-mass resonance. As k → ∞ this is eq. (3).
//! The coupled table-side accelerations solve
//! `[[M_x, κ_a J_x], [κ_a J_y, M_y]] [a_x, a_y]ᵀ = [f_x, f_y]ᵀ`, M = J for a
//! rigid axis and J_l for a two-mass one.
//!
//! State: `[θ_x, θ̇_x, i_q,x, θ_y, θ̇_y, i_q,y, θ_l,x, θ̇_l,x, θ_l,y, θ̇_l,y]`
//! (rad, rad/s, A); θ, θ̇ are the motor shaft, θ_l, θ̇_l the table side of a
//! two-mass axis (held at 0 for a rigid axis, whose table is at θ:
//! [`XyTable::table_angle`]).
//!
//! ```
//! use neuroctl_core::plants::xy_table::{XyInput, XyTable, XyTableParams, X_RATE};
//! use neuroctl_core::rk4::Rk4;
//!
//! // Coasting from 10 rad/s with no current, friction or coupling: the
//! // viscous decay θ̇(t) = θ̇₀ e^{−B t / J}.
//! let mut p = XyTableParams::<f64>::default();
//! p.x.friction.coulomb_nm = 0.0;
//! p.x.friction.static_nm = 0.0;
//! p.coupling.kappa_a = 0.0;
//! p.coupling.kappa_v = 0.0;
//! p.coupling.ripple_nm = 0.0;
//! let table = XyTable::new(p);
//! let mut x = [0.5, 10.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
//! let (mut rk, u) = (Rk4::new(), XyInput { current_cmd_a: [0.0; 2], load_nm: [0.0; 2] });
//! for k in 0..20 {
//!     rk.advance(&table, k as f64 * 1e-3, &mut x, &u, 1e-3, 8);
//! }
//! let expected = 10.0 * (-p.x.damping_nm_s_per_rad / p.x.inertia_kg_m2 * 0.02).exp();
//! assert!((x[X_RATE] / expected - 1.0).abs() < 1e-6);
//! ```

use crate::params::{check_range, ParamError};
use crate::plant::Plant;
use crate::signal::Signal;
use crate::Real;

/// Stribeck friction of eq. (4), torque at the motor shaft.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionParams<R> {
    /// F_c, Coulomb friction (N·m) *(est.)* 0.08.
    pub coulomb_nm: R,
    /// F_s, static (breakaway) friction (N·m) *(est.)* 0.12.
    pub static_nm: R,
    /// ω_s, Stribeck velocity (rad/s) *(est.)* 0.785 (0.5 mm/s).
    pub stribeck_rad_s: R,
    /// K_v, viscous coefficient (N·m·s/rad) *(est.)* 0.
    pub viscous_nm_s_per_rad: R,
    /// ω_c, the smooth-sign velocity (rad/s): sgn(ω) ≈ tanh(ω/ω_c).
    pub smooth_sign_rad_s: R,
}

impl<R: Real> Default for FrictionParams<R> {
    fn default() -> Self {
        Self {
            coulomb_nm: R::from_f64(0.08),
            static_nm: R::from_f64(0.12),
            stribeck_rad_s: R::from_f64(0.785),
            viscous_nm_s_per_rad: R::ZERO,
            smooth_sign_rad_s: R::from_f64(0.02),
        }
    }
}

impl<R: Real> FrictionParams<R> {
    /// T_f(ω) with the smooth sign. Beyond |ω| = 6 ω_s the Stribeck term
    /// exp(−(ω/ω_s)²) < 3e-16 is below one ulp of F_c and is skipped, and
    /// beyond |ω| = 20 ω_c, tanh(ω/ω_c) = ±1 to within 1e-17: both shortcuts
    /// change T_f by less than f64 rounding.
    #[inline]
    pub fn torque(&self, omega: R) -> R {
        self.torque_with(omega, R::ONE / self.stribeck_rad_s, R::ONE / self.smooth_sign_rad_s)
    }

    /// [`Self::torque`] with the reciprocals 1/ω_s and 1/ω_c precomputed.
    #[inline]
    fn torque_with(&self, omega: R, inv_stribeck: R, inv_smooth: R) -> R {
        let w = omega * inv_stribeck;
        let w2 = w * w;
        let stribeck = if w2 < R::from_f64(36.0) { (self.static_nm - self.coulomb_nm) * (-w2).exp() } else { R::ZERO };
        let z = omega * inv_smooth;
        let sign = if z > R::from_f64(20.0) {
            R::ONE
        } else if z < R::from_f64(-20.0) {
            -R::ONE
        } else {
            z.tanh()
        };
        (self.coulomb_nm + stribeck) * sign + self.viscous_nm_s_per_rad * omega
    }

    /// T_f(ω) of eq. (4) with the true sgn (for comparison and tests).
    pub fn torque_exact(&self, omega: R) -> R {
        let w = omega / self.stribeck_rad_s;
        let level = self.coulomb_nm + (self.static_nm - self.coulomb_nm) * (-(w * w)).exp();
        let sgn = if omega > R::ZERO {
            R::ONE
        } else if omega < R::ZERO {
            -R::ONE
        } else {
            R::ZERO
        };
        level * sgn + self.viscous_nm_s_per_rad * omega
    }

    /// Every coefficient finite and non-negative, ω_s and ω_c positive.
    pub fn validate(&self) -> Result<(), ParamError> {
        let big = R::from_f64(1e6);
        check_range("coulomb_nm", self.coulomb_nm, R::ZERO, big)?;
        check_range("static_nm", self.static_nm, R::ZERO, big)?;
        check_range("stribeck_rad_s", self.stribeck_rad_s, R::from_f64(1e-9), big)?;
        check_range("viscous_nm_s_per_rad", self.viscous_nm_s_per_rad, R::ZERO, big)?;
        check_range("smooth_sign_rad_s", self.smooth_sign_rad_s, R::from_f64(1e-9), big)
    }
}

/// One axis: PMSM + drive + ball screw (docs/paper-a-xy-table.md#axis-parameters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisParams<R> {
    /// K_t, torque constant (N·m/A), eq. (5)–(6): 0.96.
    pub kt_nm_per_a: R,
    /// J, drive-level inertia (N·m·s²): 2.9e-3 (x), 2.79e-3 (y).
    pub inertia_kg_m2: R,
    /// B, damping (N·m·s/rad): 0.1003 (x), 0.1015 (y).
    pub damping_nm_s_per_rad: R,
    /// Screw lead (m/rev): 4 mm.
    pub lead_m: R,
    /// Travel (m): 215 mm (x), 118 mm (y).
    pub travel_m: R,
    /// Torque-loop lag time constant (s) *(est.)* 0.5 ms.
    pub torque_lag_s: R,
    /// Friction, eq. (4).
    pub friction: FrictionParams<R>,
    /// The two-mass option; `None` (the default) is the rigid axis of eq. (3).
    pub compliance: Option<ComplianceParams<R>>,
}

/// The screw and coupling compliance of a two-mass axis (module docs)
/// *(est.)*, docs/estimates.md#a33.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComplianceParams<R> {
    /// f_r, the free two-mass resonance (Hz).
    pub resonance_hz: R,
    /// ρ = J_l / J, the table side's share of J (and of B), 0 < ρ < 1.
    pub table_inertia_frac: R,
    /// ζ_r, the damping ratio of the resonance.
    pub damping_ratio: R,
}

impl<R: Real> ComplianceParams<R> {
    /// μ = ρ(1 − ρ)J, the reduced inertia of an axis of inertia `j`.
    pub fn reduced_inertia(&self, j: R) -> R {
        self.table_inertia_frac * (R::ONE - self.table_inertia_frac) * j
    }

    /// k = ω_r² μ (N·m/rad).
    pub fn stiffness(&self, j: R) -> R {
        let w = R::TWO * R::PI * self.resonance_hz;
        w * w * self.reduced_inertia(j)
    }

    /// c = 2 ζ_r ω_r μ (N·m·s/rad).
    pub fn damping(&self, j: R) -> R {
        R::TWO * self.damping_ratio * R::TWO * R::PI * self.resonance_hz * self.reduced_inertia(j)
    }

    /// f_r > 0, 0 < ρ < 1, ζ_r ≥ 0.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("resonance_hz", self.resonance_hz, R::from_f64(1e-3), R::from_f64(1e6))?;
        check_range("table_inertia_frac", self.table_inertia_frac, R::from_f64(1e-3), R::ONE - R::from_f64(1e-3))?;
        check_range("damping_ratio", self.damping_ratio, R::ZERO, R::from_f64(10.0))
    }
}

impl<R: Real> Default for AxisParams<R> {
    /// [`AxisParams::paper_x`].
    fn default() -> Self {
        Self::paper_x()
    }
}

impl<R: Real> AxisParams<R> {
    /// The x axis of paper A eq. (5).
    pub fn paper_x() -> Self {
        Self {
            kt_nm_per_a: R::from_f64(0.96),
            inertia_kg_m2: R::from_f64(2.9e-3),
            damping_nm_s_per_rad: R::from_f64(0.1003),
            lead_m: R::from_f64(4e-3),
            travel_m: R::from_f64(0.215),
            torque_lag_s: R::from_f64(0.5e-3),
            friction: FrictionParams::default(),
            compliance: None,
        }
    }

    /// The y axis of paper A eq. (6).
    pub fn paper_y() -> Self {
        Self {
            inertia_kg_m2: R::from_f64(2.79e-3),
            damping_nm_s_per_rad: R::from_f64(0.1015),
            travel_m: R::from_f64(0.118),
            ..Self::paper_x()
        }
    }

    /// Motor angle (rad) per metre of table travel: 2π / lead.
    #[inline]
    pub fn rad_per_m(&self) -> R {
        R::TWO * R::PI / self.lead_m
    }

    /// A_n = −B/J (1/s).
    pub fn a_n(&self) -> R {
        -self.damping_nm_s_per_rad / self.inertia_kg_m2
    }

    /// B_n = K_t/J (rad/s² per A).
    pub fn b_n(&self) -> R {
        self.kt_nm_per_a / self.inertia_kg_m2
    }

    /// Every parameter finite and positive (K_v, lag may be zero).
    pub fn validate(&self) -> Result<(), ParamError> {
        let big = R::from_f64(1e6);
        let tiny = R::from_f64(1e-12);
        check_range("kt_nm_per_a", self.kt_nm_per_a, tiny, big)?;
        check_range("inertia_kg_m2", self.inertia_kg_m2, tiny, big)?;
        check_range("damping_nm_s_per_rad", self.damping_nm_s_per_rad, R::ZERO, big)?;
        check_range("lead_m", self.lead_m, tiny, R::ONE)?;
        check_range("travel_m", self.travel_m, tiny, R::from_f64(100.0))?;
        check_range("torque_lag_s", self.torque_lag_s, R::ZERO, R::ONE)?;
        if let Some(c) = &self.compliance {
            c.validate()?;
        }
        self.friction.validate()
    }

    /// The inertia that carries the table and the coupling: J for a rigid
    /// axis, J_l = ρJ for a two-mass one.
    pub fn table_inertia(&self) -> R {
        self.compliance.map_or(self.inertia_kg_m2, |c| c.table_inertia_frac * self.inertia_kg_m2)
    }
}

/// Cross-coupling and load disturbance (docs/paper-a-xy-table.md#plant) *(est.)*.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingParams<R> {
    /// κ_a, acceleration coupling: 0.1.
    pub kappa_a: R,
    /// κ_v, velocity coupling: 0.05.
    pub kappa_v: R,
    /// T_rip, position-periodic ripple amplitude (N·m): 0.02.
    pub ripple_nm: R,
}

impl<R: Real> Default for CouplingParams<R> {
    fn default() -> Self {
        Self { kappa_a: R::from_f64(0.1), kappa_v: R::from_f64(0.05), ripple_nm: R::from_f64(0.02) }
    }
}

/// Both axes and their coupling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XyTableParams<R> {
    /// The x axis.
    pub x: AxisParams<R>,
    /// The y axis.
    pub y: AxisParams<R>,
    /// Coupling and ripple.
    pub coupling: CouplingParams<R>,
}

impl<R: Real> Default for XyTableParams<R> {
    fn default() -> Self {
        Self { x: AxisParams::paper_x(), y: AxisParams::paper_y(), coupling: CouplingParams::default() }
    }
}

impl<R: Real> XyTableParams<R> {
    /// Checks both axes and |κ_a| < 1 (the coupled accelerations are solvable).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.x.validate()?;
        self.y.validate()?;
        let c = &self.coupling;
        check_range("kappa_a", c.kappa_a, -R::ONE + R::from_f64(1e-6), R::ONE - R::from_f64(1e-6))?;
        // The coupled table-side accelerations must be solvable: M_x M_y > κ_a² J_x J_y.
        let det = self.x.table_inertia() * self.y.table_inertia()
            - c.kappa_a * c.kappa_a * self.x.inertia_kg_m2 * self.y.inertia_kg_m2;
        if !det.is_finite() || det <= R::from_f64(1e-6) * self.x.table_inertia() * self.y.table_inertia() {
            return Err(ParamError::OutOfRange("kappa_a"));
        }
        check_range("kappa_v", c.kappa_v, R::from_f64(-1e6), R::from_f64(1e6))?;
        check_range("ripple_nm", c.ripple_nm, R::ZERO, R::from_f64(1e6))
    }
}

/// What is held over one sample: the drives' current commands U (A), already
/// limited, and the external load torques T_ext (N·m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct XyInput<R> {
    /// U_x, U_y (A).
    pub current_cmd_a: [R; 2],
    /// T_ext,x, T_ext,y (N·m).
    pub load_nm: [R; 2],
}

/// Index of θ_x in the state.
pub const X_ANGLE: usize = 0;
/// Index of θ̇_x.
pub const X_RATE: usize = 1;
/// Index of i_q,x.
pub const X_CURRENT: usize = 2;
/// Index of θ_y.
pub const Y_ANGLE: usize = 3;
/// Index of θ̇_y.
pub const Y_RATE: usize = 4;
/// Index of i_q,y.
pub const Y_CURRENT: usize = 5;
/// Index of θ_l,x, the table side of a two-mass x axis.
pub const X_TABLE_ANGLE: usize = 6;
/// Index of θ̇_l,x.
pub const X_TABLE_RATE: usize = 7;
/// Index of θ_l,y.
pub const Y_TABLE_ANGLE: usize = 8;
/// Index of θ̇_l,y.
pub const Y_TABLE_RATE: usize = 9;
/// The number of states.
pub const STATES: usize = 10;

/// Per-axis quantities the derivative needs, precomputed once (the hot
/// path then multiplies instead of dividing).
#[derive(Debug, Clone, Copy)]
struct AxisDerived<R> {
    inv_tau: R,
    inv_stribeck: R,
    inv_smooth: R,
    end_rad: R,
    /// Two-mass: (1/J_m, B_m, B_l, k, c).
    flex: Option<(R, R, R, R, R)>,
    /// The states of the table side (angle, rate).
    table: (usize, usize),
}

impl<R: Real> AxisDerived<R> {
    fn new(a: &AxisParams<R>, motor: (usize, usize), load: (usize, usize)) -> Self {
        let j = a.inertia_kg_m2;
        let flex = a.compliance.map(|c| {
            let rho = c.table_inertia_frac;
            let jm = (R::ONE - rho) * j;
            (
                R::ONE / jm,
                (R::ONE - rho) * a.damping_nm_s_per_rad,
                rho * a.damping_nm_s_per_rad,
                c.stiffness(j),
                c.damping(j),
            )
        });
        Self {
            // A zero lag is approximated by 1 µs (instantaneous at any practical step).
            inv_tau: R::ONE / a.torque_lag_s.max(R::from_f64(1e-6)),
            inv_stribeck: R::ONE / a.friction.stribeck_rad_s,
            inv_smooth: R::ONE / a.friction.smooth_sign_rad_s,
            end_rad: a.travel_m * a.rad_per_m(),
            table: if flex.is_some() { load } else { motor },
            flex,
        }
    }
}

/// The two-axis table.
#[derive(Debug, Clone, Copy)]
pub struct XyTable<R> {
    params: XyTableParams<R>,
    derived: [AxisDerived<R>; 2],
    /// M_x, M_y: the inertias carrying the tables.
    m: [R; 2],
    /// κ_a J_x, κ_a J_y.
    coupling_j: [R; 2],
    inv_det: R,
}

impl<R: Real> XyTable<R> {
    /// A table with the given parameters (validate them first).
    pub fn new(params: XyTableParams<R>) -> Self {
        let k = params.coupling.kappa_a;
        let m = [params.x.table_inertia(), params.y.table_inertia()];
        let coupling_j = [k * params.x.inertia_kg_m2, k * params.y.inertia_kg_m2];
        Self {
            params,
            derived: [
                AxisDerived::new(&params.x, (X_ANGLE, X_RATE), (X_TABLE_ANGLE, X_TABLE_RATE)),
                AxisDerived::new(&params.y, (Y_ANGLE, Y_RATE), (Y_TABLE_ANGLE, Y_TABLE_RATE)),
            ],
            m,
            coupling_j,
            inv_det: R::ONE / (m[0] * m[1] - coupling_j[0] * coupling_j[1]),
        }
    }

    /// The table-side angle of axis `axis` (0 = x, 1 = y): θ for a rigid
    /// axis, θ_l for a two-mass one (rad).
    #[inline]
    pub fn table_angle(&self, x: &[R; STATES], axis: usize) -> R {
        x[self.derived[axis].table.0]
    }

    /// The table-side rate of axis `axis` (rad/s).
    #[inline]
    pub fn table_rate(&self, x: &[R; STATES], axis: usize) -> R {
        x[self.derived[axis].table.1]
    }

    /// The spring torque T_s of a two-mass axis (0 for a rigid one).
    pub fn spring_torque(&self, x: &[R; STATES], axis: usize) -> R {
        let (m, l) = if axis == 0 {
            ((X_ANGLE, X_RATE), (X_TABLE_ANGLE, X_TABLE_RATE))
        } else {
            ((Y_ANGLE, Y_RATE), (Y_TABLE_ANGLE, Y_TABLE_RATE))
        };
        match self.derived[axis].flex {
            Some((_, _, _, k, c)) => k * (x[m.0] - x[l.0]) + c * (x[m.1] - x[l.1]),
            None => R::ZERO,
        }
    }

    /// The state in which the table of each axis moves on a trajectory at
    /// `angle`, `rate`, `accel` (rad, rad/s, rad/s²) with the loads `load_nm`
    /// and the drive current that keeps it there: the steady current of
    /// eq. (3) with friction, coupling, ripple and (two-mass) the spring
    /// pre-deflection. Returns the state and the two currents (A).
    pub fn steady_state(&self, angle: [R; 2], rate: [R; 2], accel: [R; 2], load_nm: [R; 2]) -> ([R; STATES], [R; 2]) {
        let mut x = [R::ZERO; STATES];
        let mut current = [R::ZERO; 2];
        let c = &self.params.coupling;
        for axis in 0..2 {
            let a = if axis == 0 { &self.params.x } else { &self.params.y };
            let d = &self.derived[axis];
            let other = 1 - axis;
            // Table-side torque demand.
            let table_load = a.friction.torque_with(rate[axis], d.inv_stribeck, d.inv_smooth)
                + c.kappa_a * a.inertia_kg_m2 * accel[other]
                + c.kappa_v * a.damping_nm_s_per_rad * rate[other]
                + load_nm[axis];
            let (ia, ir, ic) = if axis == 0 { (X_ANGLE, X_RATE, X_CURRENT) } else { (Y_ANGLE, Y_RATE, Y_CURRENT) };
            match (d.flex, a.compliance) {
                (Some((_, bm, bl, k, _)), Some(cp)) => {
                    let jl = cp.table_inertia_frac * a.inertia_kg_m2;
                    let jm = a.inertia_kg_m2 - jl;
                    let spring = jl * accel[axis] + bl * rate[axis] + table_load;
                    let motor = angle[axis] + spring / k;
                    x[ia] = motor;
                    x[ir] = rate[axis];
                    x[d.table.0] = angle[axis];
                    x[d.table.1] = rate[axis];
                    let torque = jm * accel[axis] + bm * rate[axis] + spring + c.ripple_nm * motor.wrap_two_pi().sin();
                    current[axis] = torque / a.kt_nm_per_a;
                }
                _ => {
                    x[ia] = angle[axis];
                    x[ir] = rate[axis];
                    let torque = a.inertia_kg_m2 * accel[axis]
                        + a.damping_nm_s_per_rad * rate[axis]
                        + table_load
                        + c.ripple_nm * angle[axis].wrap_two_pi().sin();
                    current[axis] = torque / a.kt_nm_per_a;
                }
            }
            x[ic] = current[axis];
        }
        (x, current)
    }

    /// Its parameters.
    pub fn params(&self) -> &XyTableParams<R> {
        &self.params
    }

    /// Per axis: the net torque on the body that carries the table (except
    /// the coupling acceleration term) and, for a two-mass axis, the motor
    /// side's acceleration. Always inlined: called twice per derivative,
    /// 40 times per sample; the out-of-line call was 9 % of an xy-window
    /// run's instructions (the same operations in the same order, so the
    /// same bits).
    #[inline(always)]
    fn axis_forces(&self, axis: usize, x: &[R; STATES], u: &XyInput<R>) -> (R, Option<R>) {
        let a = if axis == 0 { &self.params.x } else { &self.params.y };
        let d = &self.derived[axis];
        let c = &self.params.coupling;
        let (ia, ir, ic) = if axis == 0 { (X_ANGLE, X_RATE, X_CURRENT) } else { (Y_ANGLE, Y_RATE, Y_CURRENT) };
        let other_rate = x[self.derived[1 - axis].table.1];
        let ripple = c.ripple_nm * x[ia].wrap_two_pi().sin();
        let drive = a.kt_nm_per_a * x[ic];
        match d.flex {
            None => {
                let omega = x[ir];
                let f = drive
                    - a.damping_nm_s_per_rad * omega
                    - a.friction.torque_with(omega, d.inv_stribeck, d.inv_smooth)
                    - c.kappa_v * a.damping_nm_s_per_rad * other_rate
                    - ripple
                    - u.load_nm[axis];
                (f, None)
            }
            Some((inv_jm, bm, bl, k, damp)) => {
                let (tl, wl) = (x[d.table.0], x[d.table.1]);
                let spring = k * (x[ia] - tl) + damp * (x[ir] - wl);
                let motor_acc = (drive - bm * x[ir] - spring - ripple) * inv_jm;
                let f = spring
                    - bl * wl
                    - a.friction.torque_with(wl, d.inv_stribeck, d.inv_smooth)
                    - c.kappa_v * a.damping_nm_s_per_rad * other_rate
                    - u.load_nm[axis];
                (f, Some(motor_acc))
            }
        }
    }
}

impl<R: Real> Plant<R, STATES> for XyTable<R> {
    type Input = XyInput<R>;
    const STATES: [Signal; STATES] = [
        Signal::new("x_angle", "rad"),
        Signal::new("x_rate", "rad/s"),
        Signal::new("x_current", "A"),
        Signal::new("y_angle", "rad"),
        Signal::new("y_rate", "rad/s"),
        Signal::new("y_current", "A"),
        Signal::new("x_table_angle", "rad"),
        Signal::new("x_table_rate", "rad/s"),
        Signal::new("y_table_angle", "rad"),
        Signal::new("y_table_rate", "rad/s"),
    ];

    // Always inlined into RK4's stages (7 % of an xy-window run's
    // instructions were the call; results bit-identical).
    #[inline(always)]
    fn derivative(&self, _t: R, x: &[R; STATES], u: &XyInput<R>, dx: &mut [R; STATES]) {
        let [dxa, dya] = &self.derived;
        let (fx, mx) = self.axis_forces(0, x, u);
        let (fy, my) = self.axis_forces(1, x, u);
        // [[M_x, κ_a J_x], [κ_a J_y, M_y]] [ax, ay] = [fx, fy]
        let mut ax = (fx * self.m[1] - self.coupling_j[0] * fy) * self.inv_det;
        let mut ay = (fy * self.m[0] - self.coupling_j[1] * fx) * self.inv_det;
        let mut vx = x[dxa.table.1];
        let mut vy = x[dya.table.1];
        // At a travel end, the stop holds the table against outward motion.
        let at_stop = |theta: R, omega: R, acc: R, end: R| {
            (theta <= R::ZERO && omega <= R::ZERO && acc < R::ZERO)
                || (theta >= end && omega >= R::ZERO && acc > R::ZERO)
        };
        if at_stop(x[dxa.table.0], vx, ax, dxa.end_rad) {
            ax = R::ZERO;
            vx = R::ZERO;
        }
        if at_stop(x[dya.table.0], vy, ay, dya.end_rad) {
            ay = R::ZERO;
            vy = R::ZERO;
        }
        // A rigid axis' table is its motor; a two-mass axis has both.
        for (motor_acc, table, acc, vel, (ia, ir), (la, lr)) in [
            (mx, dxa.table, ax, vx, (X_ANGLE, X_RATE), (X_TABLE_ANGLE, X_TABLE_RATE)),
            (my, dya.table, ay, vy, (Y_ANGLE, Y_RATE), (Y_TABLE_ANGLE, Y_TABLE_RATE)),
        ] {
            match motor_acc {
                Some(am) => {
                    dx[ia] = x[ir];
                    dx[ir] = am;
                }
                None => {
                    dx[la] = R::ZERO;
                    dx[lr] = R::ZERO;
                }
            }
            dx[table.0] = vel;
            dx[table.1] = acc;
        }
        dx[X_CURRENT] = (u.current_cmd_a[0] - x[X_CURRENT]) * dxa.inv_tau;
        dx[Y_CURRENT] = (u.current_cmd_a[1] - x[Y_CURRENT]) * dya.inv_tau;
    }

    fn constrain(&self, x: &mut [R; STATES]) {
        for d in &self.derived {
            let (ia, iv) = d.table;
            let end = d.end_rad;
            if x[ia] <= R::ZERO {
                x[ia] = R::ZERO;
                x[iv] = x[iv].max(R::ZERO);
            } else if x[ia] >= end {
                x[ia] = end;
                x[iv] = x[iv].min(R::ZERO);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rk4::Rk4;

    const STEP_TOLERANCE: f64 = 2e-3;

    fn frictionless() -> XyTableParams<f64> {
        let mut p = XyTableParams::<f64>::default();
        for a in [&mut p.x, &mut p.y] {
            a.friction.coulomb_nm = 0.0;
            a.friction.static_nm = 0.0;
            a.torque_lag_s = 0.0;
        }
        p.coupling = CouplingParams { kappa_a: 0.0, kappa_v: 0.0, ripple_nm: 0.0 };
        p
    }

    #[test]
    fn open_loop_torque_step_gives_the_first_order_velocity_response() {
        // J ω̇ + B ω = K_t U: ω(t) = (K_t U / B)(1 − e^{−t B/J}), time constant J/B.
        let p = frictionless();
        let table = XyTable::new(p);
        let u = XyInput { current_cmd_a: [0.5, -0.3], load_nm: [0.0, 0.0] };
        let mut rk = Rk4::<f64, STATES>::new();
        let mid = |a: &AxisParams<f64>| 0.5 * a.travel_m * a.rad_per_m();
        let mut x = [mid(&p.x), 0.0, 0.5, mid(&p.y), 0.0, -0.3, 0.0, 0.0, 0.0, 0.0];
        let dt = 1e-4;
        for k in 1..=500 {
            rk.advance(&table, 0.0, &mut x, &u, dt, 1);
            let t = k as f64 * dt;
            for (axis, iv, cmd) in [(&p.x, X_RATE, 0.5), (&p.y, Y_RATE, -0.3)] {
                let tau = axis.inertia_kg_m2 / axis.damping_nm_s_per_rad;
                let w_inf = axis.kt_nm_per_a * cmd / axis.damping_nm_s_per_rad;
                let exact = w_inf * (1.0 - (-t / tau).exp());
                assert!((x[iv] - exact).abs() < STEP_TOLERANCE * w_inf.abs(), "t={t}: {} vs {exact}", x[iv]);
            }
        }
    }

    #[test]
    fn friction_curve_equals_eq4_away_from_zero_velocity() {
        let f = FrictionParams::<f64> { viscous_nm_s_per_rad: 0.01, ..Default::default() };
        for k in 1..200 {
            let w = 0.3 + k as f64 * 0.1;
            for s in [w, -w] {
                let rel = (f.torque(s) - f.torque_exact(s)).abs() / f.torque_exact(s).abs();
                assert!(rel < 1e-12, "ω = {s}: rel err {rel}");
            }
        }
        // Breakaway at low speed, Coulomb at high speed: the Stribeck dip.
        assert!((f.torque_exact(1e-6) - 0.12).abs() < 1e-6);
        assert!((f.torque_exact(50.0) - (0.08 + 0.5)).abs() < 1e-9);
        // The smooth sign is odd and zero at rest.
        assert_eq!(f.torque(0.0), 0.0);
        assert!((f.torque(0.01) + f.torque(-0.01)).abs() < 1e-15);
    }

    #[test]
    fn static_friction_holds_the_axis_below_breakaway_and_releases_it_above() {
        let p = XyTableParams::<f64> {
            coupling: CouplingParams { kappa_a: 0.0, kappa_v: 0.0, ripple_nm: 0.0 },
            ..Default::default()
        };
        let table = XyTable::new(p);
        let run = |torque: f64| {
            let i = torque / p.x.kt_nm_per_a;
            let u = XyInput { current_cmd_a: [i, 0.0], load_nm: [0.0; 2] };
            let mut x = [1.0, 0.0, i, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
            let mut rk = Rk4::<f64, STATES>::new();
            for _ in 0..1000 {
                rk.advance(&table, 0.0, &mut x, &u, 1e-3, 8);
            }
            x[X_RATE]
        };
        // Below F_s = 0.12 N·m the axis only creeps through the smooth-sign
        // band: the steady state solves T = T_f(ω) + B ω, a few % of ω_s.
        let creep = run(0.1);
        let f = &p.x.friction;
        let residual = 0.1 - f.torque(creep) - p.x.damping_nm_s_per_rad * creep;
        assert!(residual.abs() < 1e-6, "not at the creep equilibrium: {residual}");
        assert!(creep > 0.0 && creep < 0.05 * f.stribeck_rad_s, "creep {creep}");
        // Above breakaway it slides past the Stribeck region, to the speed
        // where the torque balances Coulomb friction plus damping.
        let slide = run(0.2);
        assert!(slide > f.stribeck_rad_s, "slide {slide}");
        let residual = 0.2 - f.torque(slide) - p.x.damping_nm_s_per_rad * slide;
        assert!(residual.abs() < 1e-6);
    }

    #[test]
    fn coupled_accelerations_satisfy_both_axis_equations() {
        let p = XyTableParams::<f64>::default();
        let table = XyTable::new(p);
        let x = [10.0, 3.0, 1.5, 20.0, -2.0, -0.7, 0.0, 0.0, 0.0, 0.0];
        let u = XyInput { current_cmd_a: [1.5, -0.7], load_nm: [0.1, -0.05] };
        let mut dx = [0.0; STATES];
        table.derivative(0.0, &x, &u, &mut dx);
        let c = &p.coupling;
        let res = |a: &AxisParams<f64>, th: f64, w: f64, i: f64, acc: f64, acc_o: f64, w_o: f64, load: f64| {
            a.inertia_kg_m2 * acc
                + a.damping_nm_s_per_rad * w
                + a.friction.torque(w)
                + c.kappa_a * a.inertia_kg_m2 * acc_o
                + c.kappa_v * a.damping_nm_s_per_rad * w_o
                + c.ripple_nm * th.sin()
                + load
                - a.kt_nm_per_a * i
        };
        assert!(res(&p.x, x[0], x[1], x[2], dx[1], dx[4], x[4], 0.1).abs() < 1e-12);
        assert!(res(&p.y, x[3], x[4], x[5], dx[4], dx[1], x[1], -0.05).abs() < 1e-12);
    }

    #[test]
    fn torque_loop_lag_is_first_order_with_its_time_constant() {
        let p = XyTableParams::<f64>::default();
        let table = XyTable::new(p);
        let u = XyInput { current_cmd_a: [1.0, 0.0], load_nm: [0.0; 2] };
        let mut x = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mut rk = Rk4::<f64, STATES>::new();
        rk.advance(&table, 0.0, &mut x, &u, p.x.torque_lag_s, 100);
        assert!((x[X_CURRENT] - (1.0 - (-1.0f64).exp())).abs() < 1e-8);
    }

    #[test]
    fn an_axis_stops_at_its_travel_end() {
        let p = frictionless();
        let table = XyTable::new(p);
        let end = p.x.travel_m * p.x.rad_per_m();
        let u = XyInput { current_cmd_a: [3.0, 0.0], load_nm: [0.0; 2] };
        let mut x = [end - 0.5, 0.0, 3.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mut rk = Rk4::<f64, STATES>::new();
        for _ in 0..2000 {
            rk.advance(&table, 0.0, &mut x, &u, 1e-3, 4);
            assert!(x[X_ANGLE] <= end);
        }
        assert_eq!(x[X_ANGLE], end);
        assert_eq!(x[X_RATE], 0.0);
    }

    fn two_mass(p: &mut XyTableParams<f64>, f_hz: f64, rho: f64, zeta: f64) {
        for a in [&mut p.x, &mut p.y] {
            a.compliance = Some(ComplianceParams { resonance_hz: f_hz, table_inertia_frac: rho, damping_ratio: zeta });
        }
    }

    #[test]
    fn a_two_mass_axis_rings_at_its_resonance_about_the_rigid_motion() {
        // Undamped, frictionless, no drive damping: a spring pre-deflection
        // oscillates at ω_r = sqrt(k (1/J_m + 1/J_l)) = 2π f_r while the
        // centre of mass keeps its momentum.
        let mut p = frictionless();
        for a in [&mut p.x, &mut p.y] {
            a.damping_nm_s_per_rad = 0.0;
        }
        two_mass(&mut p, 120.0, 0.3, 0.0);
        let table = XyTable::new(p);
        let mid = 0.5 * p.x.travel_m * p.x.rad_per_m();
        let mut x = [0.0; STATES];
        x[X_ANGLE] = mid + 1e-3;
        x[X_TABLE_ANGLE] = mid;
        x[Y_ANGLE] = 1.0;
        x[Y_TABLE_ANGLE] = 1.0;
        let u = XyInput::default();
        let mut rk = Rk4::<f64, STATES>::new();
        let dt = 1e-5;
        let (mut first, mut last, mut count) = (0.0, 0.0, 0usize);
        let mut prev = x[X_ANGLE] - x[X_TABLE_ANGLE];
        for k in 1..=20_000 {
            rk.advance(&table, 0.0, &mut x, &u, dt, 1);
            let d = x[X_ANGLE] - x[X_TABLE_ANGLE];
            if prev > 0.0 && d <= 0.0 {
                // Interpolated downward zero crossing of the deflection.
                let tc = (k as f64 - d / (d - prev)) * dt;
                if count == 0 {
                    first = tc;
                }
                last = tc;
                count += 1;
            }
            prev = d;
        }
        let period = (last - first) / (count - 1) as f64;
        assert!((1.0 / period - 120.0).abs() < 0.01, "f = {}", 1.0 / period);
        // Momentum J_m ω_m + J_l ω_l stays 0.
        let j = p.x.inertia_kg_m2;
        let momentum = 0.7 * j * x[X_RATE] + 0.3 * j * x[X_TABLE_RATE];
        assert!(momentum.abs() < 1e-12, "{momentum}");
    }

    #[test]
    fn a_stiff_two_mass_axis_follows_the_rigid_axis() {
        // As k → ∞ the two-mass axis is eq. (3): the same torque step moves
        // the table like the rigid axis, to within the tiny spring wind-up.
        let rigid = frictionless();
        let mut stiff = rigid;
        two_mass(&mut stiff, 2000.0, 0.5, 0.7);
        let mid = |a: &AxisParams<f64>| 0.5 * a.travel_m * a.rad_per_m();
        let u = XyInput { current_cmd_a: [0.5, -0.3], load_nm: [0.0; 2] };
        let (tr, ts) = (XyTable::new(rigid), XyTable::new(stiff));
        let mut xr = [mid(&rigid.x), 0.0, 0.5, mid(&rigid.y), 0.0, -0.3, 0.0, 0.0, 0.0, 0.0];
        let mut xs = xr;
        xs[X_TABLE_ANGLE] = xs[X_ANGLE];
        xs[Y_TABLE_ANGLE] = xs[Y_ANGLE];
        let mut rk = Rk4::<f64, STATES>::new();
        for _ in 0..100 {
            rk.advance(&tr, 0.0, &mut xr, &u, 1e-3, 40);
            rk.advance(&ts, 0.0, &mut xs, &u, 1e-3, 40);
        }
        for axis in 0..2 {
            let (a, b) = (tr.table_rate(&xr, axis), ts.table_rate(&xs, axis));
            assert!((a - b).abs() < 1e-3 * a.abs(), "axis {axis}: {a} vs {b}");
        }
    }

    /// rad/s²: round-off of torques of order 1 N·m over J ≈ 3e-3 with a stiff spring.
    const STEADY_TOLERANCE: f64 = 1e-6;

    #[test]
    fn the_steady_state_holds_the_trajectory_with_zero_acceleration_error() {
        // At the steady state of a constant-velocity motion the derivative
        // has zero table acceleration and the current needs no change.
        for flex in [false, true] {
            let mut p = XyTableParams::<f64>::default();
            if flex {
                two_mass(&mut p, 150.0, 0.4, 0.1);
            }
            let table = XyTable::new(p);
            let (x, i) = table.steady_state([300.0, 100.0], [15.0, -5.0], [0.0, 0.0], [0.1, 0.0]);
            let u = XyInput { current_cmd_a: i, load_nm: [0.1, 0.0] };
            let mut dx = [0.0; STATES];
            table.derivative(0.0, &x, &u, &mut dx);
            for axis in 0..2 {
                let acc = if flex { dx[[X_TABLE_RATE, Y_TABLE_RATE][axis]] } else { dx[[X_RATE, Y_RATE][axis]] };
                assert!(acc.abs() < STEADY_TOLERANCE, "flex {flex} axis {axis}: {acc}");
            }
            assert!(dx[X_CURRENT].abs() < 1e-12 && dx[Y_CURRENT].abs() < 1e-12);
            if flex {
                assert!(dx[X_RATE].abs() < STEADY_TOLERANCE, "motor side accelerates: {}", dx[X_RATE]);
            }
        }
    }

    /// N·m: the closed form and the code differ only by the rounding of
    /// ω·(1/ω_s) and of exp (torques of order 0.1 N·m).
    const FRICTION_TOLERANCE: f64 = 1e-15;

    #[test]
    fn the_stribeck_torque_at_half_one_and_two_stribeck_velocities_is_the_closed_form() {
        // Eq. (4) at ω = c·ω_s: T_f = F_c + (F_s − F_c) e^{−c²} + K_v ω, odd in ω.
        // At c = 1 and 2 the exponent's square shows: e^{−1} and e^{−4}
        // (an exponent 4 would give e^{−1} and e^{−16}); c = ½ gives e^{−1/4}.
        let f = FrictionParams::<f64> { viscous_nm_s_per_rad: 0.013, ..Default::default() };
        let (fc, fs, ws, kv) = (f.coulomb_nm, f.static_nm, f.stribeck_rad_s, f.viscous_nm_s_per_rad);
        assert!(fs > fc && fc > 0.0, "the defaults have a Stribeck dip");
        for (c, dip) in [(0.5, (-0.25f64).exp()), (1.0, (-1.0f64).exp()), (2.0, (-4.0f64).exp())] {
            let w = c * ws;
            let closed = fc + (fs - fc) * dip + kv * w;
            for (name, t) in [("smooth", f.torque(w)), ("exact", f.torque_exact(w))] {
                assert!((t - closed).abs() < FRICTION_TOLERANCE, "{name} ω = {c} ω_s: {t} vs {closed}");
            }
            assert!((f.torque(-w) + closed).abs() < FRICTION_TOLERANCE, "odd at ω = −{c} ω_s");
            assert!((f.torque_exact(-w) + closed).abs() < FRICTION_TOLERANCE);
        }
        // The plant applies the same curve: a rigid x axis without damping,
        // coupling or ripple has J θ̈ = K_t i − T_f(θ̇).
        let mut p = XyTableParams::<f64> {
            coupling: CouplingParams { kappa_a: 0.0, kappa_v: 0.0, ripple_nm: 0.0 },
            ..Default::default()
        };
        p.x.friction = f;
        p.x.damping_nm_s_per_rad = 0.0;
        let table = XyTable::new(p);
        for c in [1.0, 2.0] {
            let w = c * ws;
            let closed = fc + (fs - fc) * f64::exp(-(c * c)) + kv * w;
            let x = [1.0, w, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
            let mut dx = [0.0; STATES];
            table.derivative(0.0, &x, &XyInput { current_cmd_a: [0.5, 0.0], load_nm: [0.0; 2] }, &mut dx);
            let want = (p.x.kt_nm_per_a * 0.5 - closed) / p.x.inertia_kg_m2;
            assert!(
                (dx[X_RATE] - want).abs() < FRICTION_TOLERANCE / p.x.inertia_kg_m2,
                "ω = {c} ω_s: {} vs {want}",
                dx[X_RATE]
            );
        }
    }

    #[test]
    fn the_exact_friction_has_the_true_sign_zero_at_rest_and_the_viscous_term() {
        // Eq. (4) with sgn(0) = 0: no torque at rest, whatever F_s and K_v.
        let f = FrictionParams::<f64> { viscous_nm_s_per_rad: 0.013, ..Default::default() };
        assert_eq!(f.torque_exact(0.0), 0.0);
        assert_eq!(f.torque_exact(-0.0), 0.0);
        // Just off rest: ±F_s + K_v ω (the Stribeck factor e^{-(ω/ω_s)²} is 1 there).
        let tiny = 1e-9;
        let want = f.static_nm + f.viscous_nm_s_per_rad * tiny;
        assert!((f.torque_exact(tiny) - want).abs() < FRICTION_TOLERANCE);
        assert!((f.torque_exact(-tiny) + want).abs() < FRICTION_TOLERANCE);
        // Far beyond ω_s only F_c + K_v ω is left, in both functions.
        for w in [10.0f64, -10.0] {
            let want = f.coulomb_nm * w.signum() + f.viscous_nm_s_per_rad * w;
            assert!((f.torque_exact(w) - want).abs() < FRICTION_TOLERANCE, "{w}");
            assert!((f.torque(w) - want).abs() < FRICTION_TOLERANCE, "{w}");
        }
    }

    #[test]
    fn friction_validation_rejects_each_coefficient_out_of_its_range() {
        let ok = FrictionParams::<f64>::default();
        assert!(ok.validate().is_ok());
        let bad: [(&str, FrictionParams<f64>); 7] = [
            ("coulomb_nm", FrictionParams { coulomb_nm: -0.01, ..ok }),
            ("static_nm", FrictionParams { static_nm: f64::NAN, ..ok }),
            ("stribeck_rad_s", FrictionParams { stribeck_rad_s: 0.0, ..ok }),
            ("stribeck_rad_s", FrictionParams { stribeck_rad_s: f64::INFINITY, ..ok }),
            ("viscous_nm_s_per_rad", FrictionParams { viscous_nm_s_per_rad: -1.0, ..ok }),
            ("smooth_sign_rad_s", FrictionParams { smooth_sign_rad_s: 0.0, ..ok }),
            ("smooth_sign_rad_s", FrictionParams { smooth_sign_rad_s: -0.02, ..ok }),
        ];
        for (name, f) in bad {
            match f.validate() {
                Err(ParamError::OutOfRange(n)) | Err(ParamError::NotFinite(n)) => assert_eq!(n, name),
                other => panic!("{name}: {other:?}"),
            }
        }
    }

    #[test]
    fn the_paper_axes_carry_the_papers_inertia_damping_and_travel() {
        // Paper A §IV-C, eqs. (5)-(6): x J = 2.9e-3 N·m·s², B = 0.1003, 215 mm;
        // y J = 2.79e-3, B = 0.1015, 118 mm; the rest shared.
        let (x, y) = (AxisParams::<f64>::paper_x(), AxisParams::<f64>::paper_y());
        assert_eq!((x.inertia_kg_m2, x.damping_nm_s_per_rad, x.travel_m), (2.9e-3, 0.1003, 0.215));
        assert_eq!((y.inertia_kg_m2, y.damping_nm_s_per_rad, y.travel_m), (2.79e-3, 0.1015, 0.118));
        assert_eq!((y.kt_nm_per_a, y.lead_m, y.torque_lag_s), (x.kt_nm_per_a, x.lead_m, x.torque_lag_s));
    }

    #[test]
    fn a_damped_two_mass_axis_rings_down_with_the_log_decrement_of_its_damping_ratio() {
        // The deflection d = θ_m − θ_l obeys μ d̈ + c ḋ + k d = 0, so with
        // c = 2 ζ_r ω_r μ its successive peaks fall by the log decrement
        // δ = 2π ζ_r / sqrt(1 − ζ_r²) per period.
        let zeta = 0.05;
        let mut p = frictionless();
        for a in [&mut p.x, &mut p.y] {
            a.damping_nm_s_per_rad = 0.0;
        }
        two_mass(&mut p, 120.0, 0.3, zeta);
        let table = XyTable::new(p);
        let mid = 0.5 * p.x.travel_m * p.x.rad_per_m();
        let mut x = [0.0; STATES];
        x[X_ANGLE] = mid + 1e-3;
        x[X_TABLE_ANGLE] = mid;
        x[Y_ANGLE] = 1.0;
        x[Y_TABLE_ANGLE] = 1.0;
        let u = XyInput::default();
        let mut rk = Rk4::<f64, STATES>::new();
        // Peaks of d: local maxima of the sampled deflection (833 samples a period).
        let (mut first, mut last, mut count) = (0.0, 0.0, 0usize);
        let (mut d_prev2, mut d_prev) = (f64::NAN, x[X_ANGLE] - x[X_TABLE_ANGLE]);
        for _ in 0..10_000 {
            rk.advance(&table, 0.0, &mut x, &u, 1e-5, 1);
            let d = x[X_ANGLE] - x[X_TABLE_ANGLE];
            if d_prev > d && d_prev > d_prev2 && d_prev > 0.0 {
                if count == 0 {
                    first = d_prev;
                }
                last = d_prev;
                count += 1;
            }
            (d_prev2, d_prev) = (d_prev, d);
        }
        assert!(count >= 8, "{count} peaks");
        let delta = (first / last).ln() / (count - 1) as f64;
        let want = 2.0 * core::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt();
        assert!((delta / want - 1.0).abs() < 0.01, "δ = {delta}, want {want}");
    }

    #[test]
    fn one_lead_of_travel_is_one_motor_revolution() {
        let a = AxisParams::<f64>::paper_x();
        assert!((a.rad_per_m() * a.lead_m - 2.0 * core::f64::consts::PI).abs() < 1e-12);
        let b = AxisParams::<f64> { lead_m: 10e-3, ..a };
        assert!((b.rad_per_m() * 10e-3 - 2.0 * core::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn axis_and_compliance_validation_reject_each_parameter_out_of_its_range() {
        let ok = AxisParams::<f64>::paper_x();
        assert!(ok.validate().is_ok());
        let c = ComplianceParams { resonance_hz: 120.0, table_inertia_frac: 0.3, damping_ratio: 0.05 };
        assert!(AxisParams { compliance: Some(c), ..ok }.validate().is_ok());
        let bad: [(&str, AxisParams<f64>); 9] = [
            ("kt_nm_per_a", AxisParams { kt_nm_per_a: 0.0, ..ok }),
            ("inertia_kg_m2", AxisParams { inertia_kg_m2: f64::NAN, ..ok }),
            ("damping_nm_s_per_rad", AxisParams { damping_nm_s_per_rad: -0.1, ..ok }),
            ("lead_m", AxisParams { lead_m: 2.0, ..ok }),
            ("travel_m", AxisParams { travel_m: 0.0, ..ok }),
            ("torque_lag_s", AxisParams { torque_lag_s: -1e-3, ..ok }),
            ("resonance_hz", AxisParams { compliance: Some(ComplianceParams { resonance_hz: 0.0, ..c }), ..ok }),
            (
                "table_inertia_frac",
                AxisParams { compliance: Some(ComplianceParams { table_inertia_frac: 1.0, ..c }), ..ok },
            ),
            ("coulomb_nm", AxisParams { friction: FrictionParams { coulomb_nm: -1.0, ..ok.friction }, ..ok }),
        ];
        for (name, a) in bad {
            match a.validate() {
                Err(ParamError::OutOfRange(n)) | Err(ParamError::NotFinite(n)) => assert_eq!(n, name),
                other => panic!("{name}: {other:?}"),
            }
        }
        // ρ just inside (0, 1) is accepted; the damping ratio may be 0.
        for rho in [0.002, 0.998] {
            assert!(ComplianceParams { table_inertia_frac: rho, damping_ratio: 0.0, ..c }.validate().is_ok(), "{rho}");
        }
        assert!(ComplianceParams { damping_ratio: -0.1, ..c }.validate().is_err());
    }
    fn expect_rejected(p: &XyTableParams<f64>, name: &str) {
        match p.validate() {
            Err(ParamError::OutOfRange(n)) | Err(ParamError::NotFinite(n)) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }

    /// `XyTableParams::validate`'s relative margin on the coupled system's
    /// determinant: det > 1e-6 · M_x M_y (and |κ_a| ≤ 1 − 1e-6).
    const SOLVABILITY_MARGIN: f64 = 1e-6;

    #[test]
    fn the_acceleration_coupling_is_accepted_of_either_sign_up_to_the_solvability_bound_and_rejected_beyond() {
        let ok = XyTableParams::<f64>::default();
        assert!(ok.validate().is_ok());
        let with_kappa = |p: &XyTableParams<f64>, kappa_a: f64| XyTableParams {
            coupling: CouplingParams { kappa_a, ..p.coupling },
            ..*p
        };
        // Rigid axes: M = J, det = J_x J_y (1 − κ_a²). Either sign of the
        // coupling is physical; |κ_a| must stay below 1 − margin.
        for s in [1.0, -1.0] {
            assert!(with_kappa(&ok, 0.5 * s).validate().is_ok(), "κ_a = {}", 0.5 * s);
            // 1 − κ² ≈ 4e-6 > margin: solvable and inside the range.
            assert!(with_kappa(&ok, s * (1.0 - 2.0 * SOLVABILITY_MARGIN)).validate().is_ok());
            // Outside the range though the determinant (1 − κ² ≈ 1.5e-6) would pass.
            expect_rejected(&with_kappa(&ok, s * (1.0 - 0.75 * SOLVABILITY_MARGIN)), "kappa_a");
            expect_rejected(&with_kappa(&ok, s), "kappa_a");
        }
        expect_rejected(&with_kappa(&ok, f64::NAN), "kappa_a");
        // Two-mass axes carry the table on J_l = ρJ only, so the bound is
        // κ_a² < ρ_x ρ_y: det / (M_x M_y) = 1 − κ_a² / (ρ_x ρ_y).
        let mut flex = ok;
        flex.x.compliance =
            Some(ComplianceParams { resonance_hz: 120.0, table_inertia_frac: 0.3, damping_ratio: 0.05 });
        flex.y.compliance = Some(ComplianceParams { resonance_hz: 90.0, table_inertia_frac: 0.4, damping_ratio: 0.1 });
        let crit2 = 0.3 * 0.4;
        for s in [1.0, -1.0] {
            let at = |rel_det: f64| with_kappa(&flex, s * (crit2 * (1.0 - rel_det)).sqrt());
            assert!(at(0.5).validate().is_ok(), "half the critical κ_a²");
            assert!(at(2.0 * SOLVABILITY_MARGIN).validate().is_ok(), "det twice the margin");
            expect_rejected(&at(0.5 * SOLVABILITY_MARGIN), "kappa_a");
            expect_rejected(&at(0.0), "kappa_a");
            expect_rejected(&at(-0.02), "kappa_a");
        }
        // The rigid bound does not apply to a two-mass table and vice versa:
        // κ_a = 0.5 is fine on rigid axes, unsolvable here.
        expect_rejected(&with_kappa(&flex, 0.5), "kappa_a");
        // The velocity coupling may have either sign; the ripple is an amplitude.
        let kv = |kappa_v: f64| XyTableParams { coupling: CouplingParams { kappa_v, ..ok.coupling }, ..ok };
        assert!(kv(-0.05).validate().is_ok());
        assert!(kv(0.0).validate().is_ok());
        expect_rejected(&kv(f64::NAN), "kappa_v");
        expect_rejected(&kv(-2e6), "kappa_v");
        let rip = |ripple_nm: f64| XyTableParams { coupling: CouplingParams { ripple_nm, ..ok.coupling }, ..ok };
        assert!(rip(0.0).validate().is_ok());
        expect_rejected(&rip(-0.01), "ripple_nm");
        // Each axis is checked.
        let mut bad_x = ok;
        bad_x.x.kt_nm_per_a = 0.0;
        expect_rejected(&bad_x, "kt_nm_per_a");
        let mut bad_y = ok;
        bad_y.y.inertia_kg_m2 = f64::NAN;
        expect_rejected(&bad_y, "inertia_kg_m2");
    }

    /// A state whose every entry differs (angles in rad, rates in rad/s, currents in A).
    fn distinct_state() -> [f64; STATES] {
        [300.0, 12.0, 0.4, 100.0, -7.0, -0.3, 299.998, 12.5, 100.003, -6.2]
    }

    fn compliance_xy() -> [ComplianceParams<f64>; 2] {
        [
            ComplianceParams { resonance_hz: 120.0, table_inertia_frac: 0.3, damping_ratio: 0.05 },
            ComplianceParams { resonance_hz: 90.0, table_inertia_frac: 0.4, damping_ratio: 0.1 },
        ]
    }

    /// The default table with both axes two-mass ([`compliance_xy`]).
    fn two_mass_params() -> XyTableParams<f64> {
        let mut p = XyTableParams::<f64>::default();
        let [cx, cy] = compliance_xy();
        p.x.compliance = Some(cx);
        p.y.compliance = Some(cy);
        p
    }

    #[test]
    fn the_table_of_a_rigid_axis_is_its_motor_and_of_a_two_mass_axis_its_own_states() {
        let x = distinct_state();
        let [cx, cy] = compliance_xy();
        // Rigid x, two-mass y, and the other way round.
        for (flex_x, flex_y) in [(false, false), (true, false), (false, true), (true, true)] {
            let mut p = XyTableParams::<f64>::default();
            p.x.compliance = flex_x.then_some(cx);
            p.y.compliance = flex_y.then_some(cy);
            let table = XyTable::new(p);
            let (xa, xr) = if flex_x { (X_TABLE_ANGLE, X_TABLE_RATE) } else { (X_ANGLE, X_RATE) };
            let (ya, yr) = if flex_y { (Y_TABLE_ANGLE, Y_TABLE_RATE) } else { (Y_ANGLE, Y_RATE) };
            assert_eq!(table.table_angle(&x, 0), x[xa], "{flex_x} {flex_y}");
            assert_eq!(table.table_rate(&x, 0), x[xr]);
            assert_eq!(table.table_angle(&x, 1), x[ya]);
            assert_eq!(table.table_rate(&x, 1), x[yr]);
        }
    }

    /// Relative: the spring torque's rounding (k ≈ 300–600 N·m/rad times
    /// deflections of a few mrad taken from angles of a few hundred rad).
    const SPRING_TOLERANCE: f64 = 1e-9;

    #[test]
    fn the_spring_torque_is_k_times_the_deflection_plus_c_times_its_rate_with_k_and_c_of_the_resonance() {
        // T_s = k (θ_m − θ_l) + c (θ̇_m − θ̇_l), k = ω_r² μ, c = 2 ζ_r ω_r μ,
        // μ = ρ(1 − ρ)J, per axis with its own f_r, ρ, ζ_r and J.
        let x = distinct_state();
        let p = two_mass_params();
        let comp = compliance_xy();
        let table = XyTable::new(p);
        let axes = [
            (&p.x, X_ANGLE, X_RATE, X_TABLE_ANGLE, X_TABLE_RATE),
            (&p.y, Y_ANGLE, Y_RATE, Y_TABLE_ANGLE, Y_TABLE_RATE),
        ];
        for (axis, (a, ia, ir, la, lr)) in axes.into_iter().enumerate() {
            let cp = comp[axis];
            let w = 2.0 * core::f64::consts::PI * cp.resonance_hz;
            let mu = cp.table_inertia_frac * (1.0 - cp.table_inertia_frac) * a.inertia_kg_m2;
            let (k, c) = (w * w * mu, 2.0 * cp.damping_ratio * w * mu);
            let want = k * (x[ia] - x[la]) + c * (x[ir] - x[lr]);
            let got = table.spring_torque(&x, axis);
            assert!((got - want).abs() < SPRING_TOLERANCE * want.abs(), "axis {axis}: {got} vs {want}");
            assert!(want.abs() > 0.1, "the test state deflects the spring");
        }
        // A rigid axis has no spring, whatever the (unused) table states hold.
        let rigid = XyTable::new(XyTableParams::<f64>::default());
        assert_eq!(rigid.spring_torque(&x, 0), 0.0);
        assert_eq!(rigid.spring_torque(&x, 1), 0.0);
    }

    /// rad/s²: round-off of the two-mass equations (torques of order 1–10
    /// N·m over inertias of order 1e-3 N·m·s²).
    const TWO_MASS_TOLERANCE: f64 = 1e-8;

    #[test]
    fn a_two_mass_axis_obeys_its_motor_and_coupled_table_equations() {
        // J_m θ̈_m = K_t i − (1 − ρ)B θ̇_m − T_s − T_rip sin θ_m
        // J_l θ̈_l + κ_a J θ̈_l,j = T_s − ρB θ̇_l − T_f(θ̇_l) − κ_v B θ̇_l,j − T_ext
        // with T_s in closed form, θ̇_m and θ̇_l the angles' derivatives.
        let x = distinct_state();
        let p = two_mass_params();
        let comp = compliance_xy();
        let table = XyTable::new(p);
        let u = XyInput { current_cmd_a: [0.9, -0.6], load_nm: [0.07, -0.04] };
        let mut dx = [0.0; STATES];
        table.derivative(0.0, &x, &u, &mut dx);
        let c = &p.coupling;
        let idx = [
            (X_ANGLE, X_RATE, X_CURRENT, X_TABLE_ANGLE, X_TABLE_RATE),
            (Y_ANGLE, Y_RATE, Y_CURRENT, Y_TABLE_ANGLE, Y_TABLE_RATE),
        ];
        for axis in 0..2 {
            let a = if axis == 0 { &p.x } else { &p.y };
            let cp = comp[axis];
            let (ia, ir, ic, la, lr) = idx[axis];
            let olr = idx[1 - axis].4;
            let rho = cp.table_inertia_frac;
            let w = 2.0 * core::f64::consts::PI * cp.resonance_hz;
            let mu = rho * (1.0 - rho) * a.inertia_kg_m2;
            let ts = w * w * mu * (x[ia] - x[la]) + 2.0 * cp.damping_ratio * w * mu * (x[ir] - x[lr]);
            assert_eq!(dx[ia], x[ir], "axis {axis}: motor angle rate");
            assert_eq!(dx[la], x[lr], "axis {axis}: table angle rate");
            let jm = (1.0 - rho) * a.inertia_kg_m2;
            let motor = jm * dx[ir]
                - (a.kt_nm_per_a * x[ic]
                    - (1.0 - rho) * a.damping_nm_s_per_rad * x[ir]
                    - ts
                    - c.ripple_nm * x[ia].sin());
            assert!(motor.abs() / jm < TWO_MASS_TOLERANCE, "axis {axis}: motor residual {motor}");
            let jl = rho * a.inertia_kg_m2;
            let table_eq = jl * dx[lr] + c.kappa_a * a.inertia_kg_m2 * dx[olr]
                - (ts
                    - rho * a.damping_nm_s_per_rad * x[lr]
                    - a.friction.torque(x[lr])
                    - c.kappa_v * a.damping_nm_s_per_rad * x[olr]
                    - u.load_nm[axis]);
            assert!(table_eq.abs() / jl < TWO_MASS_TOLERANCE, "axis {axis}: table residual {table_eq}");
        }
    }

    #[test]
    fn the_steady_state_reproduces_a_demanded_acceleration_on_both_sides_of_a_two_mass_axis() {
        // On an accelerating trajectory the steady state's derivative has the
        // demanded table velocity and acceleration, the motor side moves with
        // the table (constant spring pre-deflection: the same velocity and
        // acceleration), and the current needs no change.
        let angle = [300.0, 100.0];
        let rate = [15.0, -5.0];
        let accel = [200.0, -150.0];
        let load = [0.1, -0.05];
        for flex in [false, true] {
            let p = if flex { two_mass_params() } else { XyTableParams::<f64>::default() };
            let table = XyTable::new(p);
            let (x, i) = table.steady_state(angle, rate, accel, load);
            assert_eq!((x[X_CURRENT], x[Y_CURRENT]), (i[0], i[1]));
            let u = XyInput { current_cmd_a: i, load_nm: load };
            let mut dx = [0.0; STATES];
            table.derivative(0.0, &x, &u, &mut dx);
            for axis in 0..2 {
                assert_eq!(table.table_angle(&x, axis), angle[axis]);
                assert_eq!(table.table_rate(&x, axis), rate[axis]);
                let (motor_angle, motor_rate) = [(X_ANGLE, X_RATE), (Y_ANGLE, Y_RATE)][axis];
                let table_rate = [X_TABLE_RATE, Y_TABLE_RATE][axis];
                let acc = if flex { dx[table_rate] } else { dx[motor_rate] };
                assert!((acc - accel[axis]).abs() < STEADY_TOLERANCE, "flex {flex} axis {axis}: {acc}");
                assert_eq!(dx[motor_angle], rate[axis]);
                if flex {
                    assert!(
                        (dx[motor_rate] - accel[axis]).abs() < STEADY_TOLERANCE,
                        "axis {axis} motor: {}",
                        dx[motor_rate]
                    );
                    // The spring carries the table side's whole demand:
                    // T_s = J_l a + ρB ω + T_f(ω) + κ_a J a_j + κ_v B ω_j + T_ext.
                    let (a, c, o) = (if axis == 0 { &p.x } else { &p.y }, &p.coupling, 1 - axis);
                    let rho = a.compliance.unwrap().table_inertia_frac;
                    let demand = rho * a.inertia_kg_m2 * accel[axis]
                        + rho * a.damping_nm_s_per_rad * rate[axis]
                        + a.friction.torque(rate[axis])
                        + c.kappa_a * a.inertia_kg_m2 * accel[o]
                        + c.kappa_v * a.damping_nm_s_per_rad * rate[o]
                        + load[axis];
                    let ts = table.spring_torque(&x, axis);
                    assert!((ts - demand).abs() < SPRING_TOLERANCE * demand.abs(), "axis {axis}: {ts} vs {demand}");
                }
            }
            assert!(dx[X_CURRENT].abs() < 1e-12 && dx[Y_CURRENT].abs() < 1e-12);
        }
    }

    #[test]
    fn a_stop_holds_the_table_only_while_it_is_pushed_outwards_at_either_end_of_either_axis() {
        // Frictionless, uncoupled axes with damping B: away from a stop, or at
        // one and pushed or moving inwards, J θ̈ = K_t i − B θ̇; at a stop,
        // at rest or moving outwards and pushed outwards, θ̈ = θ̇ = 0.
        let p = frictionless();
        let table = XyTable::new(p);
        let axes = [(&p.x, X_ANGLE, X_RATE, X_CURRENT), (&p.y, Y_ANGLE, Y_RATE, Y_CURRENT)];
        for (axis, (a, ia, ir, ic)) in axes.into_iter().enumerate() {
            let end = a.travel_m * a.rad_per_m();
            // (angle, outward unit) at the lower and the upper stop.
            for (theta, out) in [(0.0, -1.0), (end, 1.0)] {
                // (rate, current, held?)
                let cases = [
                    (0.0, out, true),
                    (0.2 * out, out, true),
                    (0.0, -out, false),
                    (-0.2 * out, out, false),
                    (-0.2 * out, -out, false),
                ];
                for (w, i, held) in cases {
                    let mut x = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
                    x[ia] = theta;
                    x[ir] = w;
                    x[ic] = i;
                    let mut dx = [f64::NAN; STATES];
                    table.derivative(
                        0.0,
                        &x,
                        &XyInput { current_cmd_a: [x[X_CURRENT], x[Y_CURRENT]], load_nm: [0.0; 2] },
                        &mut dx,
                    );
                    let free = (a.kt_nm_per_a * i - a.damping_nm_s_per_rad * w) / a.inertia_kg_m2;
                    let (want_v, want_a) = if held { (0.0, 0.0) } else { (w, free) };
                    assert_eq!(dx[ia], want_v, "axis {axis} θ = {theta} ω = {w} i = {i}");
                    assert!(
                        (dx[ir] - want_a).abs() < 1e-12 * free.abs().max(1.0),
                        "axis {axis} θ = {theta} ω = {w} i = {i}: {}",
                        dx[ir]
                    );
                }
                // Just inside the travel the stop does nothing.
                let mut x = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
                x[ia] = theta - out * 1e-3;
                x[ir] = 0.2 * out;
                x[ic] = out;
                let mut dx = [f64::NAN; STATES];
                table.derivative(
                    0.0,
                    &x,
                    &XyInput { current_cmd_a: [x[X_CURRENT], x[Y_CURRENT]], load_nm: [0.0; 2] },
                    &mut dx,
                );
                assert_eq!(dx[ia], 0.2 * out);
                let free = (a.kt_nm_per_a * out - a.damping_nm_s_per_rad * 0.2 * out) / a.inertia_kg_m2;
                assert!((dx[ir] - free).abs() < 1e-12 * free.abs(), "axis {axis} inside {theta}");
            }
        }
    }

    #[test]
    fn each_axis_current_lags_its_own_command_with_its_own_time_constant() {
        // τ_i di/dt = U_i − i_i, per axis.
        let mut p = XyTableParams::<f64>::default();
        p.x.torque_lag_s = 0.5e-3;
        p.y.torque_lag_s = 0.8e-3;
        let table = XyTable::new(p);
        let x = [1.0, 0.0, 0.25, 1.0, 0.0, -0.4, 0.0, 0.0, 0.0, 0.0];
        let u = XyInput { current_cmd_a: [1.0, 0.6], load_nm: [0.0; 2] };
        let mut dx = [0.0; STATES];
        table.derivative(0.0, &x, &u, &mut dx);
        assert!((dx[X_CURRENT] - (1.0 - 0.25) / 0.5e-3).abs() < 1e-9);
        assert!((dx[Y_CURRENT] - (0.6 + 0.4) / 0.8e-3).abs() < 1e-9);
    }
    #[test]
    fn a_coasting_axis_comes_to_rest_on_its_stop_in_the_step_its_free_path_reaches_it() {
        // No current, friction, damping, coupling or ripple: the net torque is
        // exactly zero, so the table coasts at constant speed, θ(t) = θ₀ + ω t,
        // and the inelastic stop holds it from the step in which that path
        // reaches the end: after one step of h from 0.9·|ω|h before the stop
        // the table rests on it. (The intermediate RK4 stages lie beyond the
        // stop with zero force: a stop that also held those would leave the
        // table short of it, still moving.)
        let mut p = frictionless();
        for a in [&mut p.x, &mut p.y] {
            a.damping_nm_s_per_rad = 0.0;
        }
        let table = XyTable::new(p);
        let (h, speed) = (1e-3, 0.5);
        let axes = [(&p.x, X_ANGLE, X_RATE), (&p.y, Y_ANGLE, Y_RATE)];
        for (axis, (a, ia, ir)) in axes.into_iter().enumerate() {
            let end = a.travel_m * a.rad_per_m();
            for (stop, out) in [(0.0, -1.0), (end, 1.0)] {
                let mut x = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
                x[ia] = stop - out * 0.9 * speed * h;
                x[ir] = out * speed;
                let mut rk = Rk4::<f64, STATES>::new();
                rk.advance(&table, 0.0, &mut x, &XyInput::default(), h, 1);
                assert_eq!((x[ia], x[ir]), (stop, 0.0), "axis {axis} stop at {stop}");
                // Mid-travel the same step is free flight.
                let mut y = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
                y[ia] = 0.5 * end;
                y[ir] = out * speed;
                rk.advance(&table, 0.0, &mut y, &XyInput::default(), h, 1);
                assert!((y[ia] - (0.5 * end + out * speed * h)).abs() < 1e-12 && y[ir] == out * speed, "axis {axis}");
            }
        }
    }
}
