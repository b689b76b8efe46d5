//! The FMU's variables, declared once per controller: name, FMI type, unit,
//! range, description and the accessor into the Rust struct that holds the
//! value. `modelDescription.xml`, the start values, the value references, the
//! `--set` keys, the documentation page and the C getters/setters are all
//! generated from that one declaration, and every start value is read from
//! the controller's Rust `Default` through the accessor, never copied.
//!
//! Every value crosses the FMI boundary as an `f64` (exact for the `i32` of
//! `fmi2Integer`, `fmi2Boolean` and enumerations); [`FmiValue`] maps a Rust
//! field type to its FMI type and back.

use neuroctl_core::control::robust::{Bound, SaturationRule};
use neuroctl_core::control::rrnn_smc::Law;
use neuroctl_core::control::self_tuning_pid::{Action, IdentifierInput};

/// An FMI 2.0 enumeration type (a `TypeDefinitions/SimpleType`): item `i`
/// (0-based) has the value `i + 1`.
#[derive(Debug, PartialEq, Eq)]
pub struct EnumType {
    /// The type's name.
    pub name: &'static str,
    /// What it chooses.
    pub description: &'static str,
    /// `(name, description)` of each item, in value order from 1.
    pub items: &'static [(&'static str, &'static str)],
}

impl EnumType {
    /// The value of the item named `name` (`-` read as `_`).
    pub fn value_of(&self, name: &str) -> Option<f64> {
        let name = name.replace('-', "_");
        self.items.iter().position(|(n, _)| *n == name).map(|i| (i + 1) as f64)
    }

    /// The name of the item with value `v`.
    pub fn name_of(&self, v: f64) -> Option<&'static str> {
        if v.fract() != 0.0 || v < 1.0 {
            return None;
        }
        self.items.get(v as usize - 1).map(|(n, _)| *n)
    }
}

/// Paper B's [`Action`].
pub static ACTION: EnumType = EnumType {
    name: "Action",
    description: "Which way the command acts on the measurement",
    items: &[
        ("direct", "More command raises the measurement: U = U0 + u"),
        ("reverse", "More command lowers the measurement: U = U0 - u (the maglev gap)"),
    ],
};

/// Paper B's [`IdentifierInput`]: what the identifier's first input is.
pub static IDENTIFIER_INPUT: EnumType = EnumType {
    name: "IdentifierInput",
    description: "The identifier's first input X1",
    items: &[
        ("command", "X1 = U(k-1), the command written (the units of the initial centres)"),
        ("pid_output", "X1 = the filtered PID output before the bias (eq. 16 as printed)"),
    ],
};

/// Paper A's [`Law`].
pub static LAW: EnumType = EnumType {
    name: "Law",
    description: "Which of paper A's controllers",
    items: &[
        ("rrnn_smc", "U = W_RNN + H + Ks S (the paper's robust RRNN sliding-mode control)"),
        ("rnn", "U = W_RNN + Ks S (no robust compensator; the paper's baseline)"),
        ("smc_pid", "U = Ks S (a PID with Kp = 2 lambda Ks, Ki = lambda^2 Ks, Kd = Ks)"),
    ],
};

/// The robust modifications' [`Bound`]: how a parameter is kept in its set.
pub static BOUND: EnumType = EnumType {
    name: "Bound",
    description: "How an adapted parameter is kept in its set",
    items: &[
        ("clamp", "Clamp into the set (the default: the code's historical clamp)"),
        ("project", "The smooth projection operator into the same set (Lavretsky and Wise 2013, ch. 11)"),
        ("off", "No bound: the unmodified law"),
    ],
};

/// The robust modifications' [`SaturationRule`].
pub static SATURATION_RULE: EnumType = EnumType {
    name: "SaturationRule",
    description: "What the adaptation does while the command is at its limit",
    items: &[
        ("ignore", "Adapt as if unsaturated (the papers' laws)"),
        ("freeze", "Hold every adapted parameter (and the integral) while saturated"),
        ("conditional", "Hold a step only while it pushes the command further into its limit"),
    ],
};

/// The FMI 2.0 base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    /// `fmi2Real`.
    Real,
    /// `fmi2Integer`.
    Integer,
    /// `fmi2Boolean`.
    Boolean,
    /// An enumeration, read and written with the Integer functions.
    Enumeration(&'static EnumType),
}

/// The family of `fmi2Get*`/`fmi2Set*` functions a call came through.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// `fmi2GetReal`/`fmi2SetReal`.
    Real,
    /// `fmi2GetInteger`/`fmi2SetInteger` (Integer and enumeration variables).
    Integer,
    /// `fmi2GetBoolean`/`fmi2SetBoolean`.
    Boolean,
}

impl Type {
    /// The XML element name (`Real`, `Integer`, `Boolean`, `Enumeration`).
    pub fn element(&self) -> &'static str {
        match self {
            Type::Real => "Real",
            Type::Integer => "Integer",
            Type::Boolean => "Boolean",
            Type::Enumeration(_) => "Enumeration",
        }
    }

    /// The function family that reads and writes this type.
    pub fn family(&self) -> Family {
        match self {
            Type::Real => Family::Real,
            Type::Integer | Type::Enumeration(_) => Family::Integer,
            Type::Boolean => Family::Boolean,
        }
    }

    /// Checks that `v` is a value of this type (an `i32`, a known item, 0/1);
    /// any `f64` is a Real (finiteness is the controller's `validate()`).
    pub fn check(&self, v: f64) -> Result<(), String> {
        match self {
            Type::Real => Ok(()),
            Type::Integer if v.fract() == 0.0 && v >= i32::MIN as f64 && v <= i32::MAX as f64 => Ok(()),
            Type::Integer => Err(format!("{v} is not an Integer")),
            Type::Boolean if v == 0.0 || v == 1.0 => Ok(()),
            Type::Boolean => Err(format!("{v} is not a Boolean")),
            Type::Enumeration(e) => match e.name_of(v) {
                Some(_) => Ok(()),
                None => Err(format!(
                    "{v} is not a value of the enumeration {} ({})",
                    e.name,
                    e.items
                        .iter()
                        .enumerate()
                        .map(|(i, (n, _))| format!("{}={n}", i + 1))
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            },
        }
    }

    /// Parses a value written as text: a number for Real and Integer,
    /// `true`/`false` (or 1/0) for Boolean, an item name or value for an
    /// enumeration.
    pub fn parse(&self, text: &str) -> Result<f64, String> {
        let t = text.trim();
        let v = match self {
            Type::Real => t.parse::<f64>().map_err(|_| format!("`{t}` is not a number"))?,
            Type::Integer => t.parse::<i32>().map_err(|_| format!("`{t}` is not an integer"))? as f64,
            Type::Boolean => match t {
                "true" | "1" => 1.0,
                "false" | "0" => 0.0,
                _ => return Err(format!("`{t}` is not a Boolean (true or false)")),
            },
            Type::Enumeration(e) => match e.value_of(t) {
                Some(v) => v,
                None => t.parse::<i32>().map(f64::from).map_err(|_| {
                    let names: Vec<_> = e.items.iter().map(|(n, _)| *n).collect();
                    format!("`{t}` is not one of {}", names.join(", "))
                })?,
            },
        };
        self.check(v)?;
        Ok(v)
    }

    /// The value as FMI XML writes it (`start`, `min`, `max`).
    pub fn format(&self, v: f64) -> String {
        match self {
            Type::Real => format_real(v),
            Type::Integer | Type::Enumeration(_) => format!("{}", v as i64),
            Type::Boolean => (if v != 0.0 { "true" } else { "false" }).to_string(),
        }
    }

    /// The value for a person: an enumeration's item name, otherwise as
    /// [`Self::format`].
    pub fn display(&self, v: f64) -> String {
        match self {
            Type::Enumeration(e) => e.name_of(v).map(str::to_string).unwrap_or_else(|| self.format(v)),
            _ => self.format(v),
        }
    }
}

/// A real as the shortest text that reads back to the same `f64`
/// (`xs:double` syntax).
pub fn format_real(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A Rust field type and its FMI type.
pub trait FmiValue: Copy {
    /// Its FMI type.
    const TYPE: Type;
    /// As an FMI value.
    fn to_fmi(self) -> f64;
    /// From an FMI value that passed `TYPE.check`.
    fn from_fmi(v: f64) -> Self;
}

impl FmiValue for f64 {
    const TYPE: Type = Type::Real;
    fn to_fmi(self) -> f64 {
        self
    }
    fn from_fmi(v: f64) -> Self {
        v
    }
}

impl FmiValue for bool {
    const TYPE: Type = Type::Boolean;
    fn to_fmi(self) -> f64 {
        if self {
            1.0
        } else {
            0.0
        }
    }
    fn from_fmi(v: f64) -> Self {
        v != 0.0
    }
}

impl FmiValue for u32 {
    const TYPE: Type = Type::Integer;
    fn to_fmi(self) -> f64 {
        f64::from(self)
    }
    fn from_fmi(v: f64) -> Self {
        v.max(0.0) as u32
    }
}

impl FmiValue for Action {
    const TYPE: Type = Type::Enumeration(&ACTION);
    fn to_fmi(self) -> f64 {
        match self {
            Action::Direct => 1.0,
            Action::Reverse => 2.0,
        }
    }
    fn from_fmi(v: f64) -> Self {
        if v == 1.0 {
            Action::Direct
        } else {
            Action::Reverse
        }
    }
}

impl FmiValue for IdentifierInput {
    const TYPE: Type = Type::Enumeration(&IDENTIFIER_INPUT);
    fn to_fmi(self) -> f64 {
        match self {
            IdentifierInput::Command => 1.0,
            IdentifierInput::FilteredOutput => 2.0,
        }
    }
    fn from_fmi(v: f64) -> Self {
        if v == 2.0 {
            IdentifierInput::FilteredOutput
        } else {
            IdentifierInput::Command
        }
    }
}

impl FmiValue for Law {
    const TYPE: Type = Type::Enumeration(&LAW);
    fn to_fmi(self) -> f64 {
        match self {
            Law::RrnnSmc => 1.0,
            Law::Rnn => 2.0,
            Law::SmcPid => 3.0,
        }
    }
    fn from_fmi(v: f64) -> Self {
        match v as i64 {
            1 => Law::RrnnSmc,
            2 => Law::Rnn,
            _ => Law::SmcPid,
        }
    }
}

impl FmiValue for Bound {
    const TYPE: Type = Type::Enumeration(&BOUND);
    fn to_fmi(self) -> f64 {
        match self {
            Bound::Clamp => 1.0,
            Bound::Project => 2.0,
            Bound::Off => 3.0,
        }
    }
    fn from_fmi(v: f64) -> Self {
        match v as i64 {
            2 => Bound::Project,
            3 => Bound::Off,
            _ => Bound::Clamp,
        }
    }
}

impl FmiValue for SaturationRule {
    const TYPE: Type = Type::Enumeration(&SATURATION_RULE);
    fn to_fmi(self) -> f64 {
        match self {
            SaturationRule::Ignore => 1.0,
            SaturationRule::Freeze => 2.0,
            SaturationRule::Conditional => 3.0,
        }
    }
    fn from_fmi(v: f64) -> Self {
        match v as i64 {
            2 => SaturationRule::Freeze,
            3 => SaturationRule::Conditional,
            _ => SaturationRule::Ignore,
        }
    }
}

/// What a variable is to the importer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// A parameter (`variability="fixed"`): set before
    /// `fmi2ExitInitializationMode`.
    Parameter,
    /// An input, read at every communication point.
    Input,
    /// An output: the command or a diagnostic of the last sample.
    Output,
}

impl Causality {
    /// The XML `causality` attribute.
    pub fn attribute(&self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }

    /// The XML `variability` attribute: parameters are fixed, inputs
    /// continuous (sampled by the FMU at each communication point, so any
    /// signal can drive them), outputs discrete (held between samples).
    pub fn variability(&self) -> &'static str {
        match self {
            Causality::Parameter => "fixed",
            Causality::Input => "continuous",
            Causality::Output => "discrete",
        }
    }
}

/// What a controller FMU computes with: its parameters, inputs, state and
/// diagnostics, and how one sample is taken.
pub trait Model: 'static {
    /// The controller's `Params` struct.
    type Params: Copy + PartialEq + core::fmt::Debug + 'static;
    /// The inputs of one sample.
    type Inputs: Copy + Default + 'static;
    /// The controller (its state is a plain `Clone` struct).
    type Controller: Clone + 'static;
    /// Its diagnostics of one sample.
    type Diagnostics: Copy + Default + 'static;

    /// The library's `validate()`.
    fn validate(p: &Self::Params) -> Result<(), String>;
    /// The sample period T (s): the only communication step size accepted.
    fn sample_period_s(p: &Self::Params) -> f64;
    /// A controller at its initial state and its command before the first
    /// sample (`p` validated).
    fn build(p: &Self::Params) -> (Self::Controller, f64);
    /// One sample: the command and the diagnostics.
    fn update(c: &mut Self::Controller, i: &Self::Inputs) -> (f64, Self::Diagnostics);
}

/// The outputs of the last sample: the command and the diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Outputs<D> {
    /// The command.
    pub command: f64,
    /// The diagnostics.
    pub diag: D,
}

type Get<S> = Box<dyn Fn(&S) -> f64>;
type Set<S> = Box<dyn Fn(&mut S, f64)>;

/// Where a variable's value lives.
pub enum Access<M: Model> {
    /// A field of the parameters.
    Parameter {
        /// Reads it.
        get: Get<M::Params>,
        /// Writes it (the value passed its type's check).
        set: Set<M::Params>,
    },
    /// A field of the inputs.
    Input {
        /// Reads it.
        get: Get<M::Inputs>,
        /// Writes it.
        set: Set<M::Inputs>,
    },
    /// A field of the last sample's outputs.
    Output(Get<Outputs<M::Diagnostics>>),
}

/// One variable of a controller FMU.
pub struct Variable<M: Model> {
    /// Its (structured) name, the Rust field path: `gains.kp`.
    pub name: &'static str,
    /// Its FMI type.
    pub ty: Type,
    /// Its unit ("" for none).
    pub unit: &'static str,
    /// The declared `min` (Real and Integer).
    pub min: Option<f64>,
    /// The declared `max`.
    pub max: Option<f64>,
    /// One line for the importer's dialog.
    pub description: &'static str,
    /// Where the value lives.
    pub access: Access<M>,
}

impl<M: Model> Variable<M> {
    /// Its causality.
    pub fn causality(&self) -> Causality {
        match self.access {
            Access::Parameter { .. } => Causality::Parameter,
            Access::Input { .. } => Causality::Input,
            Access::Output(_) => Causality::Output,
        }
    }
}

/// A parameter whose FMI type is that of the field (`T`).
pub fn param<M: Model, T: FmiValue + 'static>(
    name: &'static str,
    unit: &'static str,
    range: (Option<f64>, Option<f64>),
    description: &'static str,
    get: fn(&M::Params) -> T,
    set: fn(&mut M::Params, T),
) -> Variable<M> {
    Variable {
        name,
        ty: T::TYPE,
        unit,
        min: range.0,
        max: range.1,
        description,
        access: Access::Parameter {
            get: Box::new(move |p| get(p).to_fmi()),
            set: Box::new(move |p, v| set(p, T::from_fmi(v))),
        },
    }
}

/// An input.
pub fn input<M: Model, T: FmiValue + 'static>(
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    get: fn(&M::Inputs) -> T,
    set: fn(&mut M::Inputs, T),
) -> Variable<M> {
    Variable {
        name,
        ty: T::TYPE,
        unit,
        min: None,
        max: None,
        description,
        access: Access::Input {
            get: Box::new(move |p| get(p).to_fmi()),
            set: Box::new(move |p, v| set(p, T::from_fmi(v))),
        },
    }
}

/// An output.
pub fn output<M: Model, T: FmiValue + 'static>(
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    get: fn(&Outputs<M::Diagnostics>) -> T,
) -> Variable<M> {
    Variable {
        name,
        ty: T::TYPE,
        unit,
        min: None,
        max: None,
        description,
        access: Access::Output(Box::new(move |o| get(o).to_fmi())),
    }
}

/// The table macros below expand to calls typed by a type alias `M` (the
/// [`Model`]) that the calling table function declares.
///
/// A parameter in one line: `param!(name, unit, (min, max), description, p => p.field)`,
/// the field read and written through the same place expression.
#[macro_export]
#[doc(hidden)]
macro_rules! param {
    ($name:literal, $unit:literal, $range:expr, $desc:literal, $p:ident => $place:expr) => {
        $crate::vars::param::<M, _>($name, $unit, $range, $desc, |$p| $place, |$p, v| $place = v)
    };
}

/// An input in one line: `input!(name, unit, description, i => i.field)`.
#[macro_export]
#[doc(hidden)]
macro_rules! input {
    ($name:literal, $unit:literal, $desc:literal, $p:ident => $place:expr) => {
        $crate::vars::input::<M, _>($name, $unit, $desc, |$p| $place, |$p, v| $place = v)
    };
}

/// An output in one line: `output!(name, unit, description, o => o.diag.field)`.
#[macro_export]
#[doc(hidden)]
macro_rules! output {
    ($name:literal, $unit:literal, $desc:literal, $o:ident => $e:expr) => {
        $crate::vars::output::<M, _>($name, $unit, $desc, |$o| $e)
    };
}

/// `Some(lo), Some(hi)`.
pub fn range(lo: f64, hi: f64) -> (Option<f64>, Option<f64>) {
    (Some(lo), Some(hi))
}

/// `Some(lo), None`.
pub fn at_least(lo: f64) -> (Option<f64>, Option<f64>) {
    (Some(lo), None)
}

/// No declared range (any finite value).
pub const ANY: (Option<f64>, Option<f64>) = (None, None);

/// A variable as the XML, the documentation and the CLI see it: its
/// metadata, value reference and start value.
#[derive(Debug, Clone, PartialEq)]
pub struct VarInfo {
    /// Value reference (unique across types).
    pub vr: u32,
    /// Name.
    pub name: &'static str,
    /// Type.
    pub ty: Type,
    /// Causality.
    pub causality: Causality,
    /// Unit ("" for none).
    pub unit: &'static str,
    /// Declared min.
    pub min: Option<f64>,
    /// Declared max.
    pub max: Option<f64>,
    /// Description.
    pub description: &'static str,
    /// Start value (parameters and inputs; outputs are calculated).
    pub start: Option<f64>,
}

/// The metadata and start values of `vars`, with the parameters `p` and
/// inputs `i`; the value reference of a variable is its index.
pub fn describe<M: Model>(vars: &[Variable<M>], p: &M::Params, i: &M::Inputs) -> Vec<VarInfo> {
    vars.iter()
        .enumerate()
        .map(|(k, v)| VarInfo {
            vr: k as u32,
            name: v.name,
            ty: v.ty,
            causality: v.causality(),
            unit: v.unit,
            min: v.min,
            max: v.max,
            description: v.description,
            start: match &v.access {
                Access::Parameter { get, .. } => Some(get(p)),
                Access::Input { get, .. } => Some(get(i)),
                Access::Output(_) => None,
            },
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reals_are_written_so_they_read_back_exactly() {
        for v in [0.0, 1e-3, 8.900439965320341, 3.2878438763682043, f64::EPSILON, 1e-12, 1e9, -2.5e-7, 1e300] {
            let s = format_real(v);
            assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
        }
        assert_eq!(format_real(0.001), "0.001");
        assert_eq!(format_real(1e-6), "1e-6");
    }

    #[test]
    fn type_checks_reject_what_the_type_cannot_hold() {
        assert!(Type::Integer.check(1.5).is_err());
        assert!(Type::Integer.check(3e9).is_err());
        assert!(Type::Boolean.check(2.0).is_err());
        assert!(Type::Enumeration(&LAW).check(0.0).is_err());
        assert!(Type::Enumeration(&LAW).check(4.0).is_err());
        assert!(Type::Enumeration(&LAW).check(3.0).is_ok());
        assert_eq!(Type::Enumeration(&LAW).parse("smc-pid"), Ok(3.0));
        assert_eq!(Type::Enumeration(&ACTION).parse("2"), Ok(2.0));
        assert!(Type::Enumeration(&ACTION).parse("sideways").is_err());
        assert_eq!(Type::Boolean.parse("true"), Ok(1.0));
        assert!(Type::Real.parse("fast").is_err());
    }

    #[test]
    fn enum_values_round_trip_through_fmi() {
        for law in [Law::RrnnSmc, Law::Rnn, Law::SmcPid] {
            assert_eq!(Law::from_fmi(law.to_fmi()), law);
            assert!(Law::TYPE.check(law.to_fmi()).is_ok());
        }
        for i in [IdentifierInput::Command, IdentifierInput::FilteredOutput] {
            assert_eq!(IdentifierInput::from_fmi(i.to_fmi()), i);
        }
        for a in [Action::Direct, Action::Reverse] {
            assert_eq!(Action::from_fmi(a.to_fmi()), a);
        }
        for b in [Bound::Clamp, Bound::Project, Bound::Off] {
            assert_eq!(Bound::from_fmi(b.to_fmi()), b);
            assert!(Bound::TYPE.check(b.to_fmi()).is_ok());
        }
        for r in [SaturationRule::Ignore, SaturationRule::Freeze, SaturationRule::Conditional] {
            assert_eq!(SaturationRule::from_fmi(r.to_fmi()), r);
            assert!(SaturationRule::TYPE.check(r.to_fmi()).is_ok());
        }
        assert_eq!(Type::Enumeration(&BOUND).parse("project"), Ok(2.0));
        assert_eq!(Type::Enumeration(&SATURATION_RULE).parse("conditional"), Ok(3.0));
    }
}
