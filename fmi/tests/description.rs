//! The model description without an importer: well-formed XML (balanced tags, quoted attributes),
//! the variables in value-reference order with their causalities and units, a deterministic GUID that
//! changes with what it describes, and refusals.

use mechgen_fmi::description::DescriptionError;
use mechgen_fmi::{Config, Kinds, guid, model_description_xml, model_identifier};
use mechgen_generated::mcpherson_paper;

const CONFIG: Config = Config { kinds: Kinds::Both, step: 1e-3 };

/// The tags of an XML text, checked to nest: `Err` names the first mismatch.
fn check_well_formed(xml: &str) -> Result<Vec<String>, String> {
    let mut stack: Vec<String> = Vec::new();
    let mut seen = Vec::new();
    let mut rest = xml.strip_prefix("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n").ok_or("no XML declaration")?;
    while let Some(open) = rest.find('<') {
        let text = &rest[..open];
        if text.contains('>') || text.contains('&') && !text.contains(';') {
            return Err(format!("stray character in text {text:?}"));
        }
        let close = rest[open..].find('>').ok_or("unclosed tag")? + open;
        let tag = &rest[open + 1..close];
        if tag.matches('"').count() % 2 != 0 {
            return Err(format!("unbalanced quotes in <{tag}>"));
        }
        if let Some(name) = tag.strip_prefix('/') {
            let top = stack.pop().ok_or(format!("</{name}> closes nothing"))?;
            if top != name {
                return Err(format!("</{name}> closes <{top}>"));
            }
        } else {
            let name = tag.split_whitespace().next().unwrap_or("").trim_end_matches('/').to_string();
            seen.push(name.clone());
            if !tag.ends_with('/') {
                stack.push(name);
            }
        }
        rest = &rest[close + 1..];
    }
    if stack.is_empty() { Ok(seen) } else { Err(format!("unclosed {stack:?}")) }
}

/// The value of attribute `name` in the first `<ScalarVariable>` line naming `variable`.
fn attr(xml: &str, variable: &str, name: &str) -> Option<String> {
    let line = xml.lines().find(|l| l.contains(&format!("<ScalarVariable name=\"{variable}\"")))?;
    let start = line.find(&format!(" {name}=\""))? + name.len() + 3;
    Some(line[start..].split('"').next()?.to_string())
}

#[test]
fn the_paper_model_description_is_well_formed_and_lists_every_variable_in_order() {
    let xml = model_description_xml(&mcpherson_paper::INFO, "{x}", Kinds::Both, 1e-3).unwrap();
    let tags = check_well_formed(&xml).unwrap();
    // The sections in the order of the FMI 2.0 schema.
    let sections = [
        "fmiModelDescription",
        "ModelExchange",
        "CoSimulation",
        "UnitDefinitions",
        "LogCategories",
        "DefaultExperiment",
        "ModelVariables",
        "ModelStructure",
    ];
    let found: Vec<&str> = tags.iter().map(String::as_str).filter(|t| sections.contains(t)).collect();
    assert_eq!(found, sections);
    assert_eq!(tags.iter().filter(|t| *t == "ScalarVariable").count(), 23);
    let names: Vec<&str> =
        xml.lines().filter_map(|l| l.trim().strip_prefix("<ScalarVariable name=\"")?.split('"').next()).collect();
    assert_eq!(
        names,
        [
            "time", "zs", "zu", "zs_dot", "zu_dot", "zs_ddot", "zu_ddot", "zr", "zr_dot", "yc", "beta", "theta", "l",
            "ytl", "ms", "mu", "ks", "bs", "kt", "ktl", "bt", "R", "IC"
        ]
    );
    for (vr, name) in names.iter().enumerate() {
        assert_eq!(attr(&xml, name, "valueReference"), Some(vr.to_string()), "{name}");
    }
    assert_eq!(attr(&xml, "zr", "causality").as_deref(), Some("input"));
    assert_eq!(attr(&xml, "zs", "causality").as_deref(), Some("output"));
    assert_eq!(attr(&xml, "zs_ddot", "derivative").as_deref(), Some("4"));
    assert_eq!(attr(&xml, "ks", "variability").as_deref(), Some("tunable"));
    assert_eq!(attr(&xml, "ks", "start").as_deref(), Some("38404.0"));
    assert_eq!(attr(&xml, "ks", "unit").as_deref(), Some("N/m"));
    assert_eq!(attr(&xml, "ms", "min").as_deref(), Some("0.0"));
    assert!(xml.contains(r#"<Unit name="N*s/m"><BaseUnit kg="1" s="-1"/></Unit>"#));
    assert!(xml.contains(r#"canInterpolateInputs="true""#));
    assert!(xml.contains(r#"<DefaultExperiment startTime="0.0" stepSize="0.001"/>"#));
}

#[test]
fn kinds_choose_the_interface_elements() {
    let cs = model_description_xml(&mcpherson_paper::INFO, "", Kinds::CoSimulation, 1e-3).unwrap();
    assert!(cs.contains("<CoSimulation ") && !cs.contains("<ModelExchange "));
    let me = model_description_xml(&mcpherson_paper::INFO, "", Kinds::ModelExchange, 1e-3).unwrap();
    assert!(me.contains("<ModelExchange ") && !me.contains("<CoSimulation "));
}

#[test]
fn the_guid_is_deterministic_and_follows_the_description() {
    let a = guid(&mcpherson_paper::INFO, &CONFIG).unwrap();
    assert_eq!(a, guid(&mcpherson_paper::INFO, &CONFIG).unwrap());
    assert_eq!(a.len(), 38);
    assert!(a.starts_with('{') && a.ends_with('}') && a.matches('-').count() == 4);
    let other_step = guid(&mcpherson_paper::INFO, &Config { step: 5e-4, ..CONFIG }).unwrap();
    let other_model = guid(&mechgen_generated::mcpherson_exact::INFO, &CONFIG).unwrap();
    assert_ne!(a, other_step);
    assert_ne!(a, other_model);
}

#[test]
fn bad_steps_names_and_duplicate_variables_are_refused() {
    for step in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            model_description_xml(&mcpherson_paper::INFO, "", Kinds::Both, step),
            Err(DescriptionError::BadStep { .. })
        ));
    }
    assert_eq!(model_identifier("mcpherson-paper").unwrap(), "mcpherson_paper");
    assert_eq!(model_identifier("2car").unwrap(), "_2car");
    assert!(model_identifier("--").is_err());
    static CLASH: mechgen_runtime::ModelInfo = mechgen_runtime::ModelInfo {
        name: "clash",
        coordinates: &["x"],
        coordinate_units: &["m"],
        inputs: &["u"],
        input_units: &["m"],
        outputs: &["x_dot"],
        output_units: &["m/s"],
        parameters: &[],
    };
    assert_eq!(
        model_description_xml(&CLASH, "", Kinds::Both, 1e-3),
        Err(DescriptionError::DuplicateName { name: "x_dot".into() })
    );
}
