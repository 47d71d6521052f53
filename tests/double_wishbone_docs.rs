//! docs/double-wishbone.md, checked so that it cannot drift from the model: its `mech` declarations
//! compile and give the figures the text quotes, every entry of its tables of outputs is the value of
//! the solver it names, rounded as printed, and the figures it derives from the hardpoints and from the
//! run on the paper road are recomputed.
//!
//! A table of outputs is one whose header reads `| output | unit | x1 | x2 | ...` with wheel travels
//! `x1, x2, ...` (m); each row names an output in backticks and a unit (`deg` and `mm` are scaled from
//! rad and m) and gives its value at each travel with the chassis fixed.

#[allow(dead_code)]
#[path = "common/wishbone.rs"]
mod reference;

use mechgen::codegen::Compiled;
use mechgen::codegen::compile_file;
use mechgen::registry::{self, DynModel};
use mechgen::runtime::integrate::Dopri5Options;
use mechgen::runtime::{Method, SimOptions, road};

const DOC: &str = include_str!("../docs/double-wishbone.md");
const SHIPPED: &str = include_str!("../generated/models/double_wishbone.mech");

/// The fenced blocks of the document whose info string is `info`, in order.
fn blocks(info: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut open: Option<Vec<&str>> = None;
    for line in DOC.lines() {
        match open.take() {
            None if line.trim_end() == format!("```{info}") => open = Some(Vec::new()),
            None => {}
            Some(lines) if line.trim_end() == "```" => out.push(lines.iter().map(|l| format!("{l}\n")).collect()),
            Some(mut lines) => {
                lines.push(line);
                open = Some(lines);
            }
        }
    }
    out
}

/// The declaration among the document's `mech` blocks whose model is `name`, compiled.
fn declaration(name: &str) -> Compiled {
    let all = blocks("mech");
    let text = all
        .iter()
        .find(|b| b.contains(&format!("model {name} ")))
        .unwrap_or_else(|| panic!("no `mech` block declares model {name}"));
    compile_file(text, "docs/double-wishbone.md").unwrap_or_else(|e| panic!("model {name}: {e:?}"))
}

/// The outputs of a compiled declaration at rest at `(zs, zu)`, by the interpreter (as `mechgen eval
/// --mech` computes them).
fn interpreted(c: &Compiled, zs: f64, zu: f64) -> impl Fn(&str) -> f64 {
    let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
    let g = c.groupings_of(&params);
    let vals = c.eval(&params, &g, 0.0, &[zs, zu], &[0.0; 2], &[0.0], &[0.0]);
    move |name: &str| {
        vals.iter().find(|(k, _)| k == &format!("out:{name}")).unwrap_or_else(|| panic!("no output {name}")).1
    }
}

/// The shipped solver's output `name` at rest with the chassis fixed and the wheel at `zu`.
fn shipped(m: &dyn DynModel, name: &str, zu: f64) -> f64 {
    let mut out = vec![0.0; m.info().outputs.len()];
    let status = m.outputs(0.0, &[0.0, zu], &[0.0; 2], &[0.0], &[0.0], &mut out);
    assert!(status.is_ok(), "zu = {zu}: {status:?}");
    out[m.info().output_index(name).unwrap_or_else(|| panic!("no output {name}"))]
}

/// Asserts that `printed` is `value` rounded to the decimals it is printed with.
fn assert_printed(printed: &str, value: f64, what: &str) {
    let decimals = printed.split_once('.').map_or(0, |(_, d)| d.len());
    let number: f64 = printed.parse().unwrap_or_else(|_| panic!("{what}: `{printed}` is not a number"));
    let half = 0.5 * 10f64.powi(-(decimals as i32));
    assert!((value - number).abs() <= half * (1.0 + 1e-9), "{what}: printed {printed}, the value is {value}");
}

/// A table of outputs of the document.
struct Table {
    /// The wheel travels of its header (m).
    travels: Vec<f64>,
    /// Its rows: the output, its unit in the table, and the printed values, one per travel.
    rows: Vec<(String, String, Vec<String>)>,
}

/// The document's tables of outputs, in order.
fn output_tables() -> Vec<Table> {
    let cells = |line: &str| -> Vec<String> {
        line.trim().trim_matches('|').split('|').map(|c| c.trim().to_string()).collect()
    };
    let lines: Vec<&str> = DOC.lines().collect();
    let mut tables = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        if !line.starts_with("| output | unit |") {
            continue;
        }
        let head = cells(line);
        let Ok(travels) = head[2..].iter().map(|c| c.parse::<f64>()).collect::<Result<Vec<_>, _>>() else { continue };
        let rows = lines[i + 2..]
            .iter()
            .take_while(|l| l.starts_with('|'))
            .map(|l| {
                let c = cells(l);
                assert_eq!(c.len(), travels.len() + 2, "a row of the table at line {}: {l}", i + 1);
                (c[0].trim_matches('`').to_string(), c[1].clone(), c[2..].to_vec())
            })
            .collect();
        tables.push(Table { travels, rows });
    }
    tables
}

/// The scale from the model's unit of an output to the table's.
fn scale(table: &str, model: &str) -> f64 {
    match (table, model) {
        ("deg", "rad") => 180.0 / std::f64::consts::PI,
        ("mm", "m") => 1000.0,
        (t, m) if t == m => 1.0,
        (t, m) => panic!("unit `{t}` in a table of outputs for an output in {m}"),
    }
}

#[test]
fn the_tables_of_outputs_are_the_solvers_values() {
    let tables = output_tables();
    assert_eq!(tables.len(), 2, "the table over the travel and the instant-centre table");
    // The first is the shipped solver's, as `mechgen sweep` gives it.
    let m = registry::find("double-wishbone").expect("the shipped model is registered");
    let Table { travels, rows } = &tables[0];
    assert_eq!(rows.len(), m.info().outputs.len(), "every shipped output has a row");
    for (name, unit, cells) in rows {
        for (zu, cell) in travels.iter().zip(cells) {
            let value = scale(unit, m.info().output_unit(name)) * shipped(&*m, name, *zu);
            assert_printed(cell, value, &format!("{name} at zu = {zu}"));
        }
    }
    // The second is the declaration of "Adding outputs".
    let c = declaration("wishbone_ic");
    let Table { travels, rows } = &tables[1];
    for (zu, k) in travels.iter().zip(0..) {
        let value = interpreted(&c, 0.0, *zu);
        for (name, unit, cells) in rows {
            let declared = &c.mechanism.outputs.iter().find(|o| o.name == *name).expect("a declared output").unit;
            assert_printed(&cells[k], scale(unit, declared) * value(name), &format!("{name} at zu = {zu}"));
        }
    }
}

#[test]
fn the_own_hardpoints_example_gives_the_quoted_figures() {
    let c = declaration("my_wishbone");
    assert_printed("-1.20", interpreted(&c, 0.0, 0.025)("beta").to_degrees(), "camber at 25 mm of bump");
    assert_printed("169.7", 1000.0 * interpreted(&c, 0.0, 0.0)("rc_height"), "roll centre at design");
    // The instant-centre example adds its outputs before the template's.
    let c = declaration("wishbone_ic");
    let names: Vec<&str> = c.mechanism.outputs.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names[..3], ["ic_y", "ic_z", "beta"]);
}

#[test]
fn a_travel_beyond_the_reach_is_refused_as_quoted() {
    let text = SHIPPED.replace("travel = 0.12,", "travel = 0.3,");
    assert_ne!(text, SHIPPED);
    let errors = compile_file(&text, "double_wishbone.mech").expect_err("a travel of 0.3 m is refused");
    let message = errors[0].to_string();
    assert!(message.starts_with("double_wishbone.mech:13:1: the pose is not certified"), "{message}");
    assert!(message.contains("at zu - zs = -0.255176 no pose connected to the design pose exists"), "{message}");
    assert!(
        message.contains("(in template `double_wishbone`, codegen/geometries/double_wishbone.mech:46:5)"),
        "{message}"
    );
}

#[test]
fn the_figures_derived_from_the_hardpoints_are_as_quoted() {
    use reference::{SEAT, YB0, YC0, YCL, YD0, YE0, YK0, ZB0, ZC0, ZD0, ZE0, ZK0};
    let r = reference::Params::default().r;
    let deg = |y: f64, z: f64| z.atan2(y).to_degrees();
    let ground = ZC0 - r;
    assert_printed("-0.20", ground, "ground");
    assert_printed("1.54", 2.0 * (YC0 - YCL), "track");
    assert_printed("0.377", YB0.hypot(ZB0), "lower arm");
    assert_printed("-5.3", deg(YB0, ZB0), "lower arm angle");
    assert_printed("0.165", ZB0 - ground, "B above the ground");
    let upper = (YE0 - YD0).hypot(ZE0 - ZD0);
    assert_printed("0.270", upper, "upper arm");
    assert_printed("0.72", upper / YB0.hypot(ZB0), "arm ratio");
    assert_printed("3.6", deg(YE0 - YD0, ZE0 - ZD0), "upper arm angle");
    assert_printed("8.9", deg(YE0 - YD0, ZE0 - ZD0) - deg(YB0, ZB0), "angle between the arms");
    // The instant centre at design and its distance from the contact point.
    let (u, w) = ([YB0, ZB0], [YE0 - YD0, ZE0 - ZD0]);
    let t = (YD0 * w[1] - ZD0 * w[0]) / (u[0] * w[1] - u[1] * w[0]);
    let ic = [t * u[0], t * u[1]];
    assert_printed("-1.562", ic[0], "instant centre Y");
    assert_printed("0.146", ic[1], "instant centre Z");
    assert_printed("2.02", YC0 - ic[0], "front-view swing arm");
    assert_printed("46", 1000.0 * (ic[1] - ZC0), "wheel centre below the instant centre (mm)");
    assert_printed("346", 1000.0 * (ic[1] - ground), "contact point below the instant centre (mm)");
    // The kingpin B-E and the scrub radius at the ground.
    let k = [YE0 - YB0, ZE0 - ZB0];
    assert_printed("9.5", k[0].atan2(k[1]).to_degrees().abs(), "kingpin inclination");
    assert_printed("57.5", 1000.0 * (YC0 - (YB0 + (ground - ZB0) / k[1] * k[0])), "scrub radius (mm)");
    assert_printed("0.160", (YB0 - YC0).hypot(ZB0 - ZC0), "B to C");
    assert!((YB0 - YC0).hypot(ZB0 - ZC0) < 16.0 * 0.0254 / 2.0);
    // The coil-over and where it crosses the upper arm's line.
    let s0 = [SEAT * YB0, SEAT * ZB0];
    assert_printed("0.2625", s0[0], "S0 Y");
    assert_printed("-0.0245", s0[1], "S0 Z");
    let v = [YK0 - s0[0], ZK0 - s0[1]];
    assert_printed("0.495", v[0].hypot(v[1]), "coil-over length");
    assert_printed("-2.6", v[0].atan2(v[1]).to_degrees(), "coil-over from vertical, top inboard");
    let a = ((YD0 - s0[0]) * w[1] - (ZD0 - s0[1]) * w[0]) / (v[0] * w[1] - v[1] * w[0]);
    assert_printed("0.250", s0[0] + a * v[0], "coil-over across the upper arm");
    // The arms turn parallel at 0.159 m of rebound: the cross product of the arm vectors changes sign.
    let cross_at = |travel: f64| {
        let (y, beta) = reference::pose(0.0, travel);
        let q = [0.0, y, ZC0 + travel, beta];
        let (sb, cb) = beta.sin_cos();
        let rot = |p: [f64; 2]| [q[1] + cb * p[0] + sb * p[1], q[2] - sb * p[0] + cb * p[1]];
        let (b, e) = (rot([YB0 - YC0, ZB0 - ZC0]), rot([YE0 - YC0, ZE0 - ZC0]));
        b[0] * (e[1] - ZD0) - b[1] * (e[0] - YD0)
    };
    assert!(cross_at(-0.158) * cross_at(-0.160) < 0.0 && cross_at(-0.12) * cross_at(-0.158) > 0.0);
    // Ride and wheel-hop estimates.
    let p = reference::Params::default();
    let rate = reference::outputs(&p, 0.0, 0.0).wheel_rate;
    let ride = rate * p.kt / (rate + p.kt);
    assert_printed("16033", ride, "ride rate");
    assert_printed("0.96", (ride / p.ms).sqrt() / (2.0 * std::f64::consts::PI), "body frequency");
    assert_printed("14", ((rate + p.kt) / p.mu).sqrt() / (2.0 * std::f64::consts::PI), "wheel-hop frequency");
}

#[test]
fn the_paper_road_figures_are_as_quoted() {
    // As `mechgen simulate --model double-wishbone` runs it: the paper road, Dormand-Prince at rtol 1e-8.
    let m = registry::find("double-wishbone").expect("the shipped model is registered");
    let roads = [road::parse("paper").expect("the paper road")];
    let opts = SimOptions {
        t0: 0.0,
        t_end: 50.0,
        method: Method::Dopri5(Dopri5Options::with_tolerances(1e-8, 1e-11)),
        output_interval: 1e-3,
        ..SimOptions::default()
    };
    let run = m.simulate(&[&roads[0]], &[0.0; 4], &opts).expect("the run stays inside the travel");
    let column = |name: &str| run.column(name, 0).unwrap_or_else(|| panic!("no column {name}"));
    let (t, zs, zu, beta) = (column("t"), column("zs"), column("zu"), column("beta"));
    let peak = |x: &[f64]| (0..x.len()).fold(0, |best, i| if x[i] > x[best] { i } else { best });
    let (ks, ku) = (peak(&zs), peak(&zu));
    assert_printed("76.4", 1000.0 * zs[ks], "body peak");
    assert_printed("15.415", t[ks], "time of the body peak");
    assert_printed("55.9", 1000.0 * zu[ku], "wheel peak");
    assert_printed("15.037", t[ku], "time of the wheel peak");
    let (lo, hi) = beta.iter().fold((0f64, 0f64), |(lo, hi), &b| (lo.min(b), hi.max(b)));
    assert_printed("-1.68", lo.to_degrees(), "least camber");
    assert_printed("1.26", hi.to_degrees(), "largest camber");
    let travel = zs.iter().zip(&zu).map(|(s, u)| (u - s).abs()).fold(0.0, f64::max);
    assert_printed("52", 1000.0 * travel, "largest wheel travel (mm)");
    let at_30 = t.iter().position(|&x| x >= 30.0).expect("the run reaches 30 s");
    assert!((zs[at_30] - 0.05).abs() < 1e-9 && (zu[at_30] - 0.05).abs() < 1e-9, "settled at 50 mm");
}

#[test]
fn the_rates_and_extremes_over_the_travel_are_as_quoted() {
    let m = registry::find("double-wishbone").expect("the shipped model is registered");
    let at = |name: &str, zu: f64| shipped(&*m, name, zu);
    let rate = |name: &str| (at(name, 1e-4) - at(name, -1e-4)) / 2e-4;
    assert_printed("-0.495", rate("beta"), "camber gain (rad/m)");
    assert_printed("-0.71", 0.025 * rate("beta").to_degrees(), "camber gain (deg per 25 mm)");
    assert_printed("0.171", rate("ytl"), "track change rate");
    assert_printed("0.023", rate("yc_shift"), "wheel-centre lateral rate");
    // On a 0.1 mm grid over the bump travel.
    let bump: Vec<f64> = (0..=1200).map(|k| k as f64 / 1e4).collect();
    let largest = |name: &str| {
        bump.iter().copied().map(|zu| (at(name, zu), zu)).fold((f64::MIN, 0.0), |a, b| if b.0 > a.0 { b } else { a })
    };
    let (ytl, zu_ytl) = largest("ytl");
    assert_printed("7.3", 1000.0 * ytl, "largest outboard track change (mm)");
    assert_printed("87", 1000.0 * zu_ytl, "where (mm of bump)");
    let (yc, zu_yc) = largest("yc_shift");
    assert_printed("0.09", 1000.0 * yc, "largest outboard wheel-centre shift (mm)");
    assert_printed("8", 1000.0 * zu_yc, "where (mm of bump)");
    let level = bump.windows(2).find(|w| at("rc_height", w[0]) > 0.0 && at("rc_height", w[1]) <= 0.0).expect("a zero");
    assert_printed("87", 1000.0 * level[0], "roll centre level with the contact point (mm of bump)");
}
