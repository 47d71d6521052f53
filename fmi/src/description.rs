//! `modelDescription.xml` of a model: the FMI 2.0 description of its variables (see
//! [`crate::variables`] for the value references), units, capabilities and structure. Deterministic:
//! the same model, kinds and step give the same bytes, and the GUID is a hash of them.

use core::fmt::Write as _;

use mechgen_runtime::ModelInfo;

use crate::units;
use crate::variables::{self, Layout, Var};

/// Which FMI interfaces an FMU provides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kinds {
    /// Co-Simulation only.
    CoSimulation,
    /// Model Exchange only.
    ModelExchange,
    /// Both.
    Both,
}

impl Kinds {
    /// Whether Co-Simulation is provided.
    pub fn co_simulation(self) -> bool {
        matches!(self, Kinds::CoSimulation | Kinds::Both)
    }
    /// Whether Model Exchange is provided.
    pub fn model_exchange(self) -> bool {
        matches!(self, Kinds::ModelExchange | Kinds::Both)
    }
}

/// What an FMU is built with besides its model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    /// The interfaces provided.
    pub kinds: Kinds,
    /// The fixed RK4 step (s) of Co-Simulation: a communication step is cut into
    /// `ceil(h / step)` equal sub-steps.
    pub step: f64,
}

/// Why a model cannot be described.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DescriptionError {
    /// Two variables would have the same name.
    #[error(
        "two FMI variables would be named `{name}` (a coordinate, input, output or parameter, or a `_dot`/`_ddot` of one)"
    )]
    DuplicateName {
        /// The name.
        name: String,
    },
    /// The Co-Simulation step is not a positive finite number.
    #[error("the Co-Simulation step must be a positive finite number of seconds, not {step}")]
    BadStep {
        /// The step given.
        step: f64,
    },
    /// The model name gives no C identifier.
    #[error("the model name `{name}` gives no C identifier for the FMU's modelIdentifier")]
    BadName {
        /// The model name.
        name: String,
    },
}

/// The FMI `modelIdentifier` of a model: its name with every character that is not an ASCII letter,
/// digit or `_` replaced by `_` (`mcpherson-paper` → `mcpherson_paper`), prefixed by `_` when it
/// would start with a digit. It names the shared library and prefixes nothing (the functions are
/// exported under their standard names).
pub fn model_identifier(name: &str) -> Result<String, DescriptionError> {
    let mut id: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
    if id.is_empty() || id.chars().all(|c| c == '_') {
        return Err(DescriptionError::BadName { name: name.into() });
    }
    if id.starts_with(|c: char| c.is_ascii_digit()) {
        id.insert(0, '_');
    }
    Ok(id)
}

/// The GUID of an FMU of this model: a 128-bit FNV-1a hash of its model description (written with an
/// empty GUID), as `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`. Any change to the variables, units,
/// defaults, kinds, step or generating version changes it.
pub fn guid(info: &ModelInfo, config: &Config) -> Result<String, DescriptionError> {
    let text = model_description_xml(info, "", config.kinds, config.step)?;
    let h = hash128(text.as_bytes());
    let hex = format!("{h:032x}");
    Ok(format!("{{{}-{}-{}-{}-{}}}", &hex[..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..]))
}

/// The 128-bit FNV-1a hash of `bytes` (stable across builds and platforms: the GUID and cache keys use it).
pub fn hash128(bytes: &[u8]) -> u128 {
    const OFFSET: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;
    bytes.iter().fold(OFFSET, |h, &b| (h ^ u128::from(b)).wrapping_mul(PRIME))
}

/// The log categories the FMU sends messages in (`fmi2SetDebugLogging` accepts these names).
pub const LOG_CATEGORIES: [(&str, &str); 5] = [
    ("logStatusWarning", "Messages sent with fmi2Warning."),
    ("logStatusDiscard", "Messages sent with fmi2Discard: a model evaluation or step that failed."),
    ("logStatusError", "Messages sent with fmi2Error: a call that was wrong and had no effect."),
    ("logStatusFatal", "Messages sent with fmi2Fatal: an internal error."),
    ("logAll", "Every message, also informational ones (only while debug logging is on)."),
];

/// The modelDescription.xml of an FMU of `info` with the given GUID, interfaces and Co-Simulation step.
pub fn model_description_xml(
    info: &ModelInfo,
    guid: &str,
    kinds: Kinds,
    step: f64,
) -> Result<String, DescriptionError> {
    if !(step > 0.0 && step.is_finite()) {
        return Err(DescriptionError::BadStep { step });
    }
    let id = model_identifier(info.name)?;
    let layout = Layout::of(info);
    let vars: Vec<Var> = layout.all().collect();
    let mut names: Vec<String> = vars.iter().map(|&v| variables::name(info, v)).collect();
    names.sort();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        return Err(DescriptionError::DuplicateName { name: w[0].clone() });
    }
    let mut x = String::new();
    // Writing to a String cannot fail; the results are ignored on that ground.
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{}" description="{}" generationTool="mechgen {}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        esc(info.name),
        esc(guid),
        esc(&format!("{} mechanism generated by mechgen", info.name)),
        env!("CARGO_PKG_VERSION"),
    );
    if kinds.model_exchange() {
        let _ = writeln!(
            x,
            r#"  <ModelExchange modelIdentifier="{id}" completedIntegratorStepNotNeeded="true" canGetAndSetFMUstate="true" canSerializeFMUstate="false" providesDirectionalDerivative="false" canNotUseMemoryManagementFunctions="true"/>"#
        );
    }
    if kinds.co_simulation() {
        let _ = writeln!(
            x,
            r#"  <CoSimulation modelIdentifier="{id}" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" maxOutputDerivativeOrder="0" canGetAndSetFMUstate="true" canSerializeFMUstate="false" providesDirectionalDerivative="false" canNotUseMemoryManagementFunctions="true"/>"#
        );
    }

    write_units(&mut x, info, &vars);
    let _ = writeln!(x, "  <LogCategories>");
    for (name, doc) in LOG_CATEGORIES {
        let _ = writeln!(x, r#"    <Category name="{name}" description="{}"/>"#, esc(doc));
    }
    let _ = writeln!(x, "  </LogCategories>");
    let _ = writeln!(x, r#"  <DefaultExperiment startTime="0.0" stepSize="{}"/>"#, num(step));

    write_variables(&mut x, info, &layout, &vars);
    write_structure(&mut x, &layout);
    let _ = writeln!(x, "</fmiModelDescription>");
    Ok(x)
}

/// `<UnitDefinitions>`: every unit a variable uses, in SI base units where known.
fn write_units(x: &mut String, info: &ModelInfo, vars: &[Var]) {
    let mut unit_names: Vec<String> = vars.iter().filter_map(|&v| variables::unit(info, v)).collect();
    unit_names.sort();
    unit_names.dedup();
    if !unit_names.is_empty() {
        let _ = writeln!(x, "  <UnitDefinitions>");
        for u in &unit_names {
            match units::parse(u) {
                Some(base) => {
                    let mut attrs = String::new();
                    for (name, e) in units::BASE_NAMES.iter().zip(base.exponents) {
                        if e != 0 {
                            let _ = write!(attrs, r#" {name}="{e}""#);
                        }
                    }
                    if base.factor != 1.0 {
                        let _ = write!(attrs, r#" factor="{}""#, num(base.factor));
                    }
                    let _ = writeln!(x, r#"    <Unit name="{}"><BaseUnit{attrs}/></Unit>"#, esc(u));
                }
                None => {
                    let _ = writeln!(x, r#"    <Unit name="{}"/>"#, esc(u));
                }
            }
        }
        let _ = writeln!(x, "  </UnitDefinitions>");
    }
}

/// `<ModelVariables>`, in value-reference order.
fn write_variables(x: &mut String, info: &ModelInfo, layout: &Layout, vars: &[Var]) {
    let index = |v: Var| layout.vr(v) as usize + 1;
    let _ = writeln!(x, "  <ModelVariables>");
    for &v in vars {
        let name = variables::name(info, v);
        let vr = layout.vr(v);
        let coordinate = |i: usize| info.coordinates.get(i).copied().unwrap_or("?");
        let input = |j: usize| info.inputs.get(j).copied().unwrap_or("?");
        let (attrs, description, mut real) = match v {
            Var::Time => {
                (r#"causality="independent" variability="continuous""#, "Simulation time".to_string(), String::new())
            }
            Var::Q(i) => (
                r#"causality="output" variability="continuous" initial="exact""#,
                format!("Generalized coordinate {} (continuous state)", coordinate(i)),
                r#" start="0.0""#.to_string(),
            ),
            Var::Qd(i) => (
                r#"causality="output" variability="continuous" initial="exact""#,
                format!("Velocity of {} (continuous state)", coordinate(i)),
                format!(r#" start="0.0" derivative="{}""#, index(Var::Q(i))),
            ),
            Var::Qdd(i) => (
                r#"causality="local" variability="continuous" initial="calculated""#,
                format!("Acceleration of {}", coordinate(i)),
                format!(r#" derivative="{}""#, index(Var::Qd(i))),
            ),
            Var::U(j) => (
                r#"causality="input" variability="continuous""#,
                format!(
                    "Input {} (Co-Simulation: its first derivative may be given by fmi2SetRealInputDerivatives)",
                    input(j)
                ),
                r#" start="0.0""#.to_string(),
            ),
            Var::Ud(j) => (
                r#"causality="input" variability="continuous""#,
                format!(
                    "Rate of input {} (Co-Simulation: replaced by the derivative of {} when one is given for the step)",
                    input(j),
                    input(j)
                ),
                r#" start="0.0""#.to_string(),
            ),
            Var::Out(_) => (
                r#"causality="output" variability="continuous" initial="calculated""#,
                "Declared output".into(),
                String::new(),
            ),
            Var::Param(l) => {
                let Some(p) = info.parameters.get(l) else { continue };
                let mut real = format!(r#" start="{}""#, num(p.default));
                if p.range.lo.is_finite() {
                    let _ = write!(real, r#" min="{}""#, num(p.range.lo));
                }
                if p.range.hi.is_finite() {
                    let _ = write!(real, r#" max="{}""#, num(p.range.hi));
                }
                let doc = if p.doc.is_empty() { format!("Parameter {}", p.name) } else { p.doc.to_string() };
                (r#"causality="parameter" variability="tunable" initial="exact""#, doc, real)
            }
        };
        if let Some(u) = variables::unit(info, v) {
            let _ = write!(real, r#" unit="{}""#, esc(&u));
        }
        let _ = writeln!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{vr}" description="{}" {attrs}><Real{real}/></ScalarVariable>"#,
            esc(&name),
            esc(&description),
        );
    }
    let _ = writeln!(x, "  </ModelVariables>");
}

/// `<ModelStructure>`: the outputs, the state derivatives and the initial unknowns, by index.
fn write_structure(x: &mut String, layout: &Layout) {
    let index = |v: Var| layout.vr(v) as usize + 1;
    let n = layout.n;
    let outputs: Vec<usize> = (0..n)
        .map(|i| index(Var::Q(i)))
        .chain((0..n).map(|i| index(Var::Qd(i))))
        .chain((0..layout.k).map(|o| index(Var::Out(o))))
        .collect();
    let derivatives: Vec<usize> = (0..n).map(|i| index(Var::Qd(i))).chain((0..n).map(|i| index(Var::Qdd(i)))).collect();
    let mut initial: Vec<usize> =
        (0..n).map(|i| index(Var::Qdd(i))).chain((0..layout.k).map(|o| index(Var::Out(o)))).collect();
    initial.sort_unstable();
    let _ = writeln!(x, "  <ModelStructure>");
    for (tag, list) in [("Outputs", &outputs), ("Derivatives", &derivatives), ("InitialUnknowns", &initial)] {
        if list.is_empty() {
            continue;
        }
        let _ = writeln!(x, "    <{tag}>");
        for i in list {
            let _ = writeln!(x, r#"      <Unknown index="{i}"/>"#);
        }
        let _ = writeln!(x, "    </{tag}>");
    }
    let _ = writeln!(x, "  </ModelStructure>");
}

/// A number as xs:double: Rust's shortest round-trip form (`0.3`, `38404.0`, `1e-7`).
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// Text escaped for an XML attribute value.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 => out.push(' '),
            c => out.push(c),
        }
    }
    out
}
