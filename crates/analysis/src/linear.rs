//! The linear models of a scenario's loop at one operating point —
//! `neuroctl linearize` and the figures of `neuroctl design --plots`.
//!
//! A system that has a linear loop model (the maglev at a gap, an X-Y axis)
//! returns, through `SystemScenario::linearize` (neuroctl-sim):
//!
//! - `plant`: the continuous linearisation of the plant (with its actuator
//!   and sensor scaling), `dt = 0`;
//! - `plant_discrete`: the plant as the controller samples it (ZOH, with
//!   the computation delay as one more state);
//! - `open_loop`: the loop L the design analyses
//!   (this crate: unity negative feedback closes it; its margins,
//!   Bode and Nyquist data are those of `neuroctl design`);
//! - `closed_loop`: from the reference to the measured output, with the
//!   controller's own error path (its poles are L's closed-loop poles).
//!
//! Each is exported by [`crate::StateSpace::to_json`] —
//! `{A, B, C, D, dt, states, inputs, outputs}` with names and units — plus a
//! one-line `description`, so that
//!
//! ```text
//! m = json.load(open("lin.json"))["plant"]; sys = control.ss(m["A"], m["B"], m["C"], m["D"], m["dt"])
//! d = jsondecode(fileread('lin.json')); sys = ss(d.plant.A, d.plant.B, d.plant.C, d.plant.D, d.plant.dt);
//! ```
//!
//! load one in python-control or MATLAB.

use crate::{AnalysisError, Matrix, SignalName, StateSpace};

/// Why a linearisation could not be done; every variant prints as one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearizeError {
    /// An operating-point key the system does not have.
    #[error("unknown operating-point key `{key}` for the {system} system; use {allowed}")]
    UnknownKey {
        /// The key given.
        key: String,
        /// The system.
        system: &'static str,
        /// What it accepts, e.g. `gap_mm=VALUE`.
        allowed: &'static str,
    },
    /// A value the key does not accept.
    #[error("--at {key}={value}: {reason}")]
    BadValue {
        /// The key.
        key: String,
        /// The value given.
        value: String,
        /// Why not.
        reason: String,
    },
    /// The analysis failed.
    #[error("linear model: {0}")]
    Analysis(#[from] AnalysisError),
}

/// The linear models at one operating point (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModels {
    /// The operating point, resolved: e.g. `[("gap_mm", "4")]`.
    pub at: Vec<(String, String)>,
    /// A short label for titles, e.g. `gap 4 mm`, `x axis`.
    pub label: String,
    /// A file-name-safe form, e.g. `gap-4mm`, `axis-x`.
    pub slug: String,
    /// The models, in export order: `(name, one-line description, model)`.
    pub models: Vec<(&'static str, String, StateSpace)>,
}

impl LinearModels {
    /// The model named `name` (`plant`, `plant_discrete`, `open_loop`, `closed_loop`).
    pub fn get(&self, name: &str) -> Option<&StateSpace> {
        self.models.iter().find(|(n, _, _)| *n == name).map(|(_, _, m)| m)
    }

    /// The open loop the design analyses.
    pub fn open_loop(&self) -> Option<&StateSpace> {
        self.get("open_loop")
    }

    /// The `neuroctl linearize` document: `{"scenario", "system",
    /// "operating_point": {key: value}, "<model>": {A, B, C, D, dt, states,
    /// inputs, outputs, description}, …}` (module docs). A value that reads
    /// as a number is written as one.
    pub fn to_json(&self, scenario: &str, system: &str) -> serde_json::Value {
        let mut doc = serde_json::Map::new();
        doc.insert("scenario".into(), scenario.into());
        doc.insert("system".into(), system.into());
        let at: serde_json::Map<String, serde_json::Value> = self
            .at
            .iter()
            .map(|(k, v)| (k.clone(), v.parse::<f64>().map_or_else(|_| v.as_str().into(), serde_json::Value::from)))
            .collect();
        doc.insert("operating_point".into(), at.into());
        for (name, description, m) in &self.models {
            let mut v: serde_json::Value = serde_json::from_str(&m.to_json()).unwrap_or_default();
            if let Some(o) = v.as_object_mut() {
                o.insert("description".into(), description.as_str().into());
            }
            doc.insert((*name).into(), v);
        }
        doc.into()
    }
}

/// The one `KEY=VALUE` of `at` for a system whose only key is `key`
/// (`None`: `at` is empty, use the default); errors on another key or more
/// than one pair.
pub fn single_key<'a>(
    at: &'a [(String, String)],
    key: &str,
    system: &'static str,
    allowed: &'static str,
) -> Result<Option<&'a str>, LinearizeError> {
    match at {
        [] => Ok(None),
        [(k, v)] if k == key => Ok(Some(v.as_str())),
        [(k, _)] => Err(LinearizeError::UnknownKey { key: k.clone(), system, allowed }),
        [_, (k, v), ..] => Err(LinearizeError::BadValue {
            key: k.clone(),
            value: v.clone(),
            reason: format!("the {system} system's operating point is one key ({allowed})"),
        }),
    }
}

/// The closed loop of a strictly proper SISO plant `plant` (u → y) and a
/// controller `controller` with inputs `[y, r₁, …, r_m]` and one output,
/// −u (the controller's output is fed back negatively, as
/// [`StateSpace::feedback`] does for the open loop): the model from
/// `r = [r₁ … r_m]` (named `refs`) to y. With the controller's D = [D_y, D_r]:
///
/// ```text
/// A = [[A_p − B_p D_y C_p, −B_p C_k], [B_ky C_p, A_k]],  B = [[−B_p D_r], [B_kr]],
/// C = [C_p, 0],  D = 0
/// ```
///
/// States: the plant's, then the controller's.
pub fn close_loop(
    plant: &StateSpace,
    controller: &StateSpace,
    refs: Vec<SignalName>,
) -> Result<StateSpace, AnalysisError> {
    let m = refs.len();
    if !plant.is_siso() || controller.n_outputs() != 1 || controller.n_inputs() != m + 1 {
        return Err(AnalysisError::Dimension(format!(
            "close_loop: a SISO plant and a controller with 1 + {m} inputs and 1 output, got {}x{} and {}x{}",
            plant.n_outputs(),
            plant.n_inputs(),
            controller.n_outputs(),
            controller.n_inputs()
        )));
    }
    if plant.d[(0, 0)] != 0.0 {
        return Err(AnalysisError::Dimension("close_loop: the plant must be strictly proper (D = 0)".into()));
    }
    if plant.dt_s.is_some() != controller.dt_s.is_some() {
        return Err(AnalysisError::Timebase("close_loop: plant and controller timebases differ".into()));
    }
    let (np, nk) = (plant.n_states(), controller.n_states());
    let n = np + nk;
    let b_ky = controller.b.block(0, 0, nk, 1)?;
    let b_kr = controller.b.block(0, 1, nk, m)?;
    let d_y = controller.d[(0, 0)];
    let d_r = controller.d.block(0, 1, 1, m)?;
    let mut a = Matrix::zeros(n, n);
    a.set_block(0, 0, &plant.a.sub(&plant.b.mul(&plant.c)?.scale(d_y))?)?;
    a.set_block(0, np, &plant.b.mul(&controller.c)?.scale(-1.0))?;
    a.set_block(np, 0, &b_ky.mul(&plant.c)?)?;
    a.set_block(np, np, &controller.a)?;
    let mut b = Matrix::zeros(n, m);
    b.set_block(0, 0, &plant.b.mul(&d_r)?.scale(-1.0))?;
    b.set_block(np, 0, &b_kr)?;
    let mut c = Matrix::zeros(1, n);
    c.set_block(0, 0, &plant.c)?;
    let mut states = plant.states.clone();
    states.extend(controller.states.iter().cloned());
    StateSpace::new(a, b, c, Matrix::zeros(1, m), plant.dt_s)?.with_names(states, refs, plant.outputs.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closing_a_loop_through_the_reference_path_keeps_the_unity_feedback_poles() {
        // Plant 1/(z − 0.9)·0.1, controller −u = k(y − r) + integral: the
        // poles of close_loop equal those of the open loop's feedback.
        let t = 0.01;
        let g = StateSpace::siso(Matrix::from_rows(&[[0.9]]).unwrap(), &[1.0], &[0.1], 0.0, Some(t)).unwrap();
        // Controller states: ∫(y − r); output 2(y − r) + 0.5 ∫.
        let k = StateSpace::new(
            Matrix::from_rows(&[[1.0]]).unwrap(),
            Matrix::from_rows(&[[t, -t]]).unwrap(),
            Matrix::from_rows(&[[0.5]]).unwrap(),
            Matrix::from_rows(&[[2.0, -2.0]]).unwrap(),
            Some(t),
        )
        .unwrap();
        let k_y = StateSpace::siso(Matrix::from_rows(&[[1.0]]).unwrap(), &[t], &[0.5], 2.0, Some(t)).unwrap();
        let cl = close_loop(&g, &k, vec![SignalName::new("r", "")]).unwrap();
        let mut a = cl.poles().unwrap();
        let mut b = g.series(&k_y).unwrap().feedback().unwrap().poles().unwrap();
        a.sort_by(|x, y| x.re.total_cmp(&y.re));
        b.sort_by(|x, y| x.re.total_cmp(&y.re));
        for (x, y) in a.iter().zip(&b) {
            assert!((*x - *y).norm() < 1e-12, "{x:?} vs {y:?}");
        }
        // Integral action: unit DC gain from r to y.
        let dc = cl.evaluate(crate::Complex::ONE).unwrap();
        assert!((dc.re - 1.0).abs() < 1e-12 && dc.im.abs() < 1e-12, "{dc:?}");
        // Wrong shapes are one-line errors.
        assert!(close_loop(&g, &k_y, vec![SignalName::new("r", "")]).is_err());
    }

    #[test]
    fn one_key_is_taken_others_are_refused_with_the_allowed_form() {
        let at = |v: &[(&str, &str)]| v.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect::<Vec<_>>();
        assert_eq!(single_key(&at(&[]), "gap_mm", "maglev", "gap_mm=VALUE").unwrap(), None);
        assert_eq!(single_key(&at(&[("gap_mm", "4")]), "gap_mm", "maglev", "gap_mm=VALUE").unwrap(), Some("4"));
        let e = single_key(&at(&[("axis", "x")]), "gap_mm", "maglev", "gap_mm=VALUE").unwrap_err();
        assert!(e.to_string().contains("gap_mm=VALUE") && !e.to_string().contains('\n'), "{e}");
        assert!(single_key(&at(&[("gap_mm", "4"), ("gap_mm", "5")]), "gap_mm", "maglev", "gap_mm=VALUE").is_err());
    }
}
