//! The sampled loop for paper B (SPEC §1, §3): every T the controller reads
//! the sensor chain and writes the actuator chain; between samples the plant
//! is integrated by RK4 with `n_sub` sub-steps under zero-order hold.
//!
//! ```text
//! sensor:   Y → V = poly⁻¹(Y) → + noise N(0, σ_v²) → ADC (16 bit, 0–5 V)
//! control:  (r(t_k), V_adc) → U                         (rbf-pid | pid | constant)
//! actuator: U → clamp(0–10 V) → DAC (14 bit) → I_cmd = clamp(σ U, 0, I_max)
//! plant:    ball + coil + current loop, integrated over [t_k, t_k + T]
//! ```
//!
//! Row k of the trace is taken at t_k: the reference, the true gap, the
//! filtered measured gap, the coil current, the DAC voltage written at t_k,
//! the gains used and the identified Jacobian.
//!
//! Faults end the run at once with a `fault` status, its reason, time and
//! sample, keeping the trace so far: a non-finite measurement, command or
//! state; with `faults.contact_is_fault`, the ball at the magnet ("ball
//! stuck to the magnet") or on the floor ("ball dropped to the floor") after
//! `faults.contact_after_s`; the DAC held at an end of its span for longer
//! than `faults.max_saturation_s`.

use neuroctl_core::control::maglev::{Constant, ConstantParams, MaglevDiagnostics, MaglevPid};
use neuroctl_core::control::Controller;
use neuroctl_core::plants::maglev::{volts_from_gap_mm, Maglev, CURRENT, GAP};
use neuroctl_core::real::all_finite;
use neuroctl_core::rk4::Rk4;

use crate::faults::SaturationWatch;
use crate::quantize::quantize;
use crate::reference::{positioning, sine, PiecewiseLinear};
use crate::rng::Rng;
use crate::scenario::{MaglevReference, MaglevScenario};
use crate::trace::{Status, Trace};

/// The trace columns after `t_s`, as `(name, unit)`.
pub const COLUMNS: [(&str, &str); 9] = [
    ("ref_gap", "mm"),
    ("gap", "mm"),
    ("gap_filtered", "mm"),
    ("current", "a"),
    ("dac", "v"),
    ("kp", ""),
    ("ki", ""),
    ("kd", ""),
    ("jacobian", ""),
];

/// A maglev controller chosen by name.
#[derive(Debug, Clone)]
pub enum MaglevController {
    /// `rbf-pid` or `pid`.
    Pid(Box<MaglevPid<f64>>),
    /// `constant`.
    Constant(Constant<f64>),
}

impl MaglevController {
    /// The controller named `name` with the scenario's parameters, or `None`
    /// for an unknown name.
    pub fn by_name(s: &MaglevScenario, name: &str) -> Option<Self> {
        match name {
            "rbf-pid" => Some(Self::Pid(Box::new(MaglevPid::new(s.pid_params(true))))),
            "pid" => Some(Self::Pid(Box::new(MaglevPid::new(s.pid_params(false))))),
            "constant" => Some(Self::Constant(Constant::new(ConstantParams { dac_v: s.controller.constant.dac_v }))),
            _ => None,
        }
    }

    fn update(&mut self, r_mm: f64, volts: f64) -> (f64, MaglevDiagnostics<f64>) {
        match self {
            Self::Pid(c) => c.update(&r_mm, &volts),
            Self::Constant(c) => c.update(&r_mm, &volts),
        }
    }
}

enum Reference {
    Staircase(PiecewiseLinear),
    Sine(crate::scenario::SineConfig),
}

impl Reference {
    fn at(&self, t: f64) -> f64 {
        match self {
            Reference::Staircase(p) => p.at(t),
            Reference::Sine(c) => sine(c, t),
        }
    }
}

/// Number of samples of a run.
pub fn samples(s: &MaglevScenario) -> usize {
    s.sim.samples()
}

/// Runs the scenario with `controller` and returns its trace.
pub fn simulate(s: &MaglevScenario, mut controller: MaglevController) -> Trace {
    let plant = Maglev::new(s.plant.params());
    let reference = match &s.reference {
        MaglevReference::Positioning(p) => Reference::Staircase(positioning(p).0),
        MaglevReference::Sine(c) => Reference::Sine(c.clone()),
    };
    let dt = s.sim.dt_s;
    let n = samples(s);
    let mut x = [s.plant.initial_gap_mm * 1e-3, 0.0, s.plant.initial_current_a.unwrap_or(0.0)];
    let mut rk = Rk4::<f64, 3>::new();
    let mut rng = Rng::new(s.sim.seed);
    let (se, act) = (&s.sensor, &s.actuator);
    let mut trace = Trace::new(&COLUMNS);
    // With the computation delay, the command written at t_k acts from t_{k+1}.
    let mut pending_dac = quantize(s.controller.bias_v, act.dac_min_v, act.dac_max_v, act.dac_bits);
    trace.reserve(n);
    let f = &s.faults;
    let mut saturation = SaturationWatch::new(f.max_saturation_s);
    let floor_m = s.plant.floor_mm * 1e-3;
    for k in 0..n {
        let t = k as f64 * dt;
        let fault = |reason: &str, t_s: f64, sample: usize| Status::Fault { reason: reason.into(), t_s, sample };
        let gap_mm = x[GAP] * 1e3;
        let noise = if se.noise_v_rms > 0.0 { se.noise_v_rms * rng.normal() } else { 0.0 };
        let v_adc = if f.sensor_nan_at_s.is_some_and(|t0| t >= t0) {
            f64::NAN
        } else {
            quantize(volts_from_gap_mm(gap_mm) + noise, se.adc_min_v, se.adc_max_v, se.adc_bits)
        };
        if !v_adc.is_finite() {
            trace.status = fault("non-finite measurement", t, k);
            break;
        }
        let r = reference.at(t);
        let (u, d) = controller.update(r, v_adc);
        if !u.is_finite() {
            trace.status = fault("non-finite controller output", t, k);
            break;
        }
        let dac = quantize(u.clamp(act.dac_min_v, act.dac_max_v), act.dac_min_v, act.dac_max_v, act.dac_bits);
        let applied = if s.sim.computation_delay { std::mem::replace(&mut pending_dac, dac) } else { dac };
        let i_cmd = (act.amp_gain_a_per_v * applied).clamp(0.0, act.current_max_a);
        trace.push(t, &[r, gap_mm, d.gap_filtered_mm, x[CURRENT], dac, d.gains.kp, d.gains.ki, d.gains.kd, d.jacobian]);
        let saturated = dac <= act.dac_min_v || dac >= act.dac_max_v || i_cmd >= act.current_max_a;
        if let Some(why) = saturation.check(t, saturated) {
            trace.status = fault(&why, t, k);
            break;
        }
        rk.advance(&plant, t, &mut x, &i_cmd, dt, s.sim.n_sub);
        if !all_finite(&x) {
            trace.status = fault("non-finite plant state", t + dt, k + 1);
            break;
        }
        if f.contact_is_fault && t + dt >= f.contact_after_s {
            if x[GAP] <= 0.0 {
                trace.status = fault("ball stuck to the magnet", t + dt, k + 1);
                break;
            }
            if x[GAP] >= floor_m {
                trace.status = fault("ball dropped to the floor", t + dt, k + 1);
                break;
            }
        }
    }
    trace
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Scenario, SineConfig};

    fn sine_scenario(extra: &str) -> MaglevScenario {
        let text = format!(
            "[meta]\nname = \"t\"\nsystem = \"maglev\"\ncontroller = \"pid\"\n[sim]\nduration_s = 2.0\n\
             [plant]\ninitial_gap_mm = 4.0\n[reference.sine]\nfreq_hz = 1.0\nlead_s = 0.5\n[metrics]\nsettle_s = 0.5\n{extra}"
        );
        match Scenario::parse("test", &text, &[]).unwrap() {
            Scenario::Maglev(s) => s,
            Scenario::XyTable(_) => unreachable!("a maglev scenario"),
        }
    }

    #[test]
    fn constant_equilibrium_voltage_cannot_hold_a_displaced_ball() {
        // Open loop at the equilibrium current is an unstable equilibrium: a
        // ball 1 µm below it has less force than weight and falls to the floor.
        let mut s = sine_scenario("");
        s.sensor.noise_v_rms = 0.0;
        s.reference = MaglevReference::Sine(SineConfig { amplitude_mm: 0.0, ..Default::default() });
        s.plant.initial_gap_mm = 4.001;
        let i0 = Maglev::new(s.plant.params()).equilibrium_current(4e-3);
        s.plant.initial_current_a = Some(i0);
        s.controller.constant.dac_v = i0 / s.actuator.amp_gain_a_per_v;
        let c = MaglevController::by_name(&s, "constant").unwrap();
        let tr = simulate(&s, c);
        let gap = tr.get("gap").unwrap();
        // It falls to the floor (more gap than equilibrium: less force).
        assert_eq!(*gap.last().unwrap(), 8.0);
        assert_eq!(tr.status, Status::Ok);
    }

    #[test]
    fn pid_holds_4mm_and_the_trace_has_every_column() {
        let s = sine_scenario("");
        let tr = simulate(&s, MaglevController::by_name(&s, "pid").unwrap());
        assert_eq!(tr.status, Status::Ok);
        assert_eq!(tr.len(), samples(&s));
        assert_eq!(tr.signals.len(), COLUMNS.len() + 1);
        let gap = tr.get("gap").unwrap();
        let r = tr.get("ref_gap").unwrap();
        let worst = gap.iter().zip(r).skip(1000).map(|(g, r)| (g - r).abs()).fold(0.0, f64::max);
        assert!(worst < 0.1, "worst tracking error {worst} mm");
    }

    #[test]
    fn same_seed_gives_identical_traces_and_another_seed_differs() {
        let s = sine_scenario("");
        let a = simulate(&s, MaglevController::by_name(&s, "rbf-pid").unwrap());
        let b = simulate(&s, MaglevController::by_name(&s, "rbf-pid").unwrap());
        assert_eq!(a, b);
        let mut s2 = s.clone();
        s2.sim.seed += 1;
        let c = simulate(&s2, MaglevController::by_name(&s2, "rbf-pid").unwrap());
        assert_ne!(a.get("gap"), c.get("gap"));
    }
}
