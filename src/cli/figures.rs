//! `mechgen figures`: the paper's Figs. 6-9 (Hurel, Mandow & García-Cerezo 2012) redrawn for every
//! registered model that has what each figure needs, one panel per model side by side with the other
//! models drawn faintly behind, as PNG and SVG with the numbers behind each figure as CSV.
//!
//! | figure | what | needs |
//! |---|---|---|
//! | 6 | sprung-mass displacement Zs (m) against time on the road of eq. (41), 0-50 s | coordinate `zs`, one input |
//! | 7 | sprung-mass acceleration (mm/s²) around the bump, 14.8-17 s (the paper prints 3-5 s; docs/mcpherson.md#redrawn-figures) | coordinate `zs`, one input |
//! | 8 | wheel vertical motion Zu (m) against camber angle (degree), kinematic sweep zs = 0, Zu ±0.1 m | coordinate `zu`, output `beta` |
//! | 9 | wheel vertical motion Zu (m) against track width variation (m), same sweep | coordinate `zu`, output `ytl` |
//! | double-wishbone | the shipped double wishbone's camber (degree), track change, wheel-centre shift, roll-centre height (mm), motion ratio and wheel rate (N/m) against wheel travel zu - zs (mm) over its domain ±0.12 m | the model `double-wishbone` |
//!
//! Track width variation is read as the lateral shift of the tyre contact point, the `ytl` output
//! (eq. (23): YC - R beta - YC0 in the paper model; docs/mcpherson.md#strut-and-tyre-deflections for the exact one).
//!
//! When the models' curves span comparable ranges, every panel shares one scale and shows the other
//! models faintly behind its own. When they do not (the paper model's camber spans ten times the exact
//! model's), a first panel shows every model on one scale and each other model's panel is zoomed in to
//! the models comparable to it, which it shows behind its own. The CSV columns are headed `name:model [unit]` in the units the
//! figure shows.

use std::path::{Path, PathBuf};

use mechgen::registry::{self, ModelEntry};
use mechgen_runtime::integrate::Dopri5Options;
use mechgen_runtime::{Method, SimOptions};

use super::CliError;
use super::format::Table;
use super::output::{self, CreatedDir, Output, Outputs};
use plotters::style::RGBColor;

use super::plot::{self, Figure, PALETTE, Panel, Series};
use super::simulate::{parse_roads, run_model, trajectory_table};
use super::sweep::kinematic_sweep;
use super::units;

/// The models the paper's figures compare, drawn first and in this order when registered.
pub const PAPER_MODELS: [&str; 2] = ["mcpherson-paper", "mcpherson-exact"];

const T_END: f64 = 50.0;
const OUTPUT_INTERVAL: f64 = 1e-3;
/// Fig. 6 is drawn and tabulated every this many recorded points (10 ms).
const FIG6_STRIDE: usize = 10;
/// The window of Fig. 7 (s).
const FIG7_WINDOW: (f64, f64) = (14.8, 17.0);
/// Wheel travel of Figs. 8 and 9 (m) and its number of points.
const SWEEP: (f64, f64, usize) = (-0.1, 0.1, 201);
/// The shipped double wishbone, and the wheel travel zu - zs of its figure (m; its declared domain) with
/// its number of points.
const DOUBLE_WISHBONE: &str = "double-wishbone";
const DOUBLE_WISHBONE_SWEEP: (f64, f64, usize) = (-0.12, 0.12, 241);
/// The double wishbone's outputs in its figure, each with the panel's title.
const DOUBLE_WISHBONE_PANELS: [(&str, &str); 6] = [
    ("beta", "Camber angle"),
    ("ytl", "Track change (contact point, lateral)"),
    ("yc_shift", "Wheel-centre lateral shift"),
    ("rc_height", "Roll-centre height"),
    ("motion_ratio", "Motion ratio (strut per wheel travel)"),
    ("wheel_rate", "Wheel rate"),
];

/// Arguments of `mechgen figures`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Writes figN.png, figN.svg and figN.csv for N = 6..9 into DIR (created if missing), \
                        and double-wishbone.png, .svg and .csv: the shipped double wishbone's kinematic \
                        curves against wheel travel. A figure that no registered model can draw is skipped \
                        with a note. The files are \
                        written once every figure is drawn, all of them or none; SIGINT and SIGTERM remove \
                        them, and DIR if it was created (exit status 130 and 143).")]
pub struct Args {
    /// Directory for the figures.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

/// Runs `mechgen figures`.
pub fn run(args: &Args) -> Result<(), CliError> {
    let dir = &args.output;
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::Input(format!("cannot write figures to {}: it is not a directory", dir.display())));
    }
    // A directory created here is removed again if the figures are not written.
    let created = CreatedDir::create(dir)?;
    let report = draw_all(&registry::models(), dir)?;
    created.keep();
    for line in report {
        super::say(&line);
    }
    Ok(())
}

/// Draws every figure that some of `models` can, into `dir`, all or none; returns one report line per
/// figure.
pub fn draw_all(models: &[ModelEntry], dir: &Path) -> Result<Vec<String>, CliError> {
    let mut files = Files::default();
    let report = draw_into(models, dir, &mut files)?;
    output::commit_all(files.pending)?;
    Ok(report)
}

/// The files of the figures drawn so far, not yet committed.
#[derive(Default)]
struct Files {
    outputs: Outputs,
    pending: Vec<Output>,
}

fn draw_into(models: &[ModelEntry], dir: &Path, files: &mut Files) -> Result<Vec<String>, CliError> {
    let models = paper_order(models);
    let names = |ms: &[ModelEntry]| ms.iter().map(|m| m.name()).collect::<Vec<_>>().join(", ");
    let registered = names(&models);
    let mut report = Vec::new();

    let dynamic: Vec<ModelEntry> =
        models.iter().filter(|m| m.info.coordinates.contains(&"zs") && m.info.inputs.len() == 1).copied().collect();
    if dynamic.is_empty() {
        for fig in ["fig6", "fig7"] {
            report.push(format!("{fig}: skipped: no registered model has a coordinate `zs` and one road input"));
        }
    } else {
        let runs = dynamic.iter().map(paper_run).collect::<Result<Vec<_>, _>>()?;
        let (figure, table) = fig6(&dynamic, &runs);
        report.push(written(
            "fig6",
            "sprung mass displacement on the paper road",
            &dynamic,
            save(dir, "fig6", &figure, &table, files)?,
        ));
        let (figure, table) = fig7(&dynamic, &runs);
        report.push(written(
            "fig7",
            "sprung mass acceleration at the bump",
            &dynamic,
            save(dir, "fig7", &figure, &table, files)?,
        ));
    }

    for (fig, output, what) in [("fig8", "beta", "camber angle"), ("fig9", "ytl", "track width variation")] {
        let able: Vec<ModelEntry> = models
            .iter()
            .filter(|m| m.info.coordinates.contains(&"zu") && m.info.outputs.contains(&output))
            .copied()
            .collect();
        if able.is_empty() {
            report.push(format!(
                "{fig}: skipped: no registered model has a `{output}` output for the {what} \
                 (the McPherson models {} will; registered: {registered})",
                PAPER_MODELS.join(" and ")
            ));
            continue;
        }
        let sweeps = able
            .iter()
            .map(|m| kinematic_sweep(m.instantiate().as_ref(), SWEEP.0, SWEEP.1, SWEEP.2))
            .collect::<Result<Vec<_>, _>>()?;
        let (figure, table) = kinematic_figure(output, &able, &sweeps);
        report.push(written(
            fig,
            &format!("wheel vertical motion against {what}"),
            &able,
            save(dir, fig, &figure, &table, files)?,
        ));
    }

    match models.iter().find(|m| m.name() == DOUBLE_WISHBONE) {
        Some(m) => {
            let (lo, hi, n) = DOUBLE_WISHBONE_SWEEP;
            let sweep = kinematic_sweep(m.instantiate().as_ref(), lo, hi, n)?;
            let (figure, table) = double_wishbone_figure(&sweep);
            let files = save(dir, DOUBLE_WISHBONE, &figure, &table, files)?;
            report.push(written(DOUBLE_WISHBONE, "kinematic curves against wheel travel", &[*m], files));
        }
        None => report.push(format!(
            "{DOUBLE_WISHBONE}: skipped: the model `{DOUBLE_WISHBONE}` is not registered (registered: {registered})"
        )),
    }
    Ok(report)
}

/// The paper's models first (in [`PAPER_MODELS`] order), then the others in registry order.
fn paper_order(models: &[ModelEntry]) -> Vec<ModelEntry> {
    let rank = |m: &ModelEntry| PAPER_MODELS.iter().position(|p| *p == m.name()).unwrap_or(PAPER_MODELS.len());
    let mut v = models.to_vec();
    v.sort_by_key(rank);
    v
}

fn written(fig: &str, what: &str, models: &[ModelEntry], files: Vec<PathBuf>) -> String {
    let files: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    let models: Vec<&str> = models.iter().map(|m| m.name()).collect();
    format!("{fig}: {what} ({}): {}", models.join(", "), files.join(", "))
}

/// The paper scenario: eq. (41) from rest, 0-50 s, Dormand–Prince at rtol 1e-9.
fn paper_run(model: &ModelEntry) -> Result<Table, CliError> {
    let instance = model.instantiate();
    let roads = parse_roads(model.info, &["paper".to_string()])?;
    let options = SimOptions {
        t0: 0.0,
        t_end: T_END,
        method: Method::Dopri5(Dopri5Options::with_tolerances(1e-9, 1e-12)),
        output_interval: OUTPUT_INTERVAL,
        ..SimOptions::default()
    };
    let tr = run_model(instance.as_ref(), &roads, &options)?;
    Ok(trajectory_table(&tr, OUTPUT_INTERVAL))
}

fn column<'a>(table: &'a Table, name: &str) -> &'a [f64] {
    table.get(name).unwrap_or(&[])
}

/// Curves whose data spans differ by more than this factor are not drawn on one scale: the narrower
/// would be a near-flat line.
const SHARED_RANGE_RATIO: f64 = 3.0;

/// One panel per model: its curve in colour, the others faint behind it (cut at the axes). On an axis
/// where the models' spans differ by more than [`SHARED_RANGE_RATIO`], a first panel shows every model
/// on one scale, and each model's panel is zoomed in to the range of the models comparable to it, which
/// alone it shows behind its own (a model that sets the common scale needs no panel of its own).
fn side_by_side(
    models: &[ModelEntry],
    curves: &[(Vec<f64>, Vec<f64>)],
    base: &Panel,
    extra: impl Fn(&mut Panel),
) -> Vec<Panel> {
    let own: Vec<Panel> = curves
        .iter()
        .map(|(x, y)| {
            let mut p = base.clone();
            p.series.push(Series::line("", x.clone(), y.clone(), PALETTE[0]));
            extra(&mut p);
            p
        })
        .collect();
    let width = |i: usize, x: bool| own[i].data_range(x).map_or(0.0, |(lo, hi)| hi - lo);
    let comparable = |i: usize, j: usize, x: bool| {
        let (a, b) = (width(i, x), width(j, x));
        a > 0.0 && b > 0.0 && a.max(b) <= SHARED_RANGE_RATIO * a.min(b)
    };
    let fixed = |x: bool| if x { base.x_range } else { base.y_range };
    let shared = |x: bool| fixed(x).is_some() || (0..own.len()).all(|i| (0..own.len()).all(|j| comparable(i, j, x)));
    let (share_x, share_y) = (shared(true), shared(false));
    // The range on one axis of the panels of `members`, padded, unless the base panel fixes it.
    let range = |members: &[usize], x: bool| {
        let pad = if x { 0.04 } else { 0.06 };
        let spans = members.iter().filter_map(|&i| own[i].data_range(x));
        let lo = spans.clone().map(|r| r.0).reduce(f64::min);
        let hi = spans.map(|r| r.1).reduce(f64::max);
        fixed(x).or_else(|| lo.zip(hi).map(|r| plot::padded(r, pad)))
    };
    let everyone: Vec<usize> = (0..own.len()).collect();
    let one_scale = (range(&everyone, true), range(&everyone, false));
    let mut panels = Vec::new();
    if !(share_x && share_y) {
        let mut p = base.clone();
        p.title = Some("all models, one scale".to_string());
        (p.x_range, p.y_range) = one_scale;
        extra(&mut p);
        for (m, (x, y)) in models.iter().zip(curves) {
            p.series.push(Series::line(m.name(), x.clone(), y.clone(), color_of(m.name())));
        }
        panels.push(p);
    }
    for (i, m) in models.iter().enumerate() {
        let near: Vec<usize> = everyone
            .iter()
            .copied()
            .filter(|&j| (share_x || comparable(i, j, true)) && (share_y || comparable(i, j, false)))
            .collect();
        let mut p = base.clone();
        (p.x_range, p.y_range) = (range(&near, true), range(&near, false));
        if !(share_x && share_y) && (p.x_range, p.y_range) == one_scale {
            continue;
        }
        p.title = Some(if share_x && share_y { m.name().to_string() } else { format!("{}, zoomed in", m.name()) });
        extra(&mut p);
        for &j in near.iter().filter(|&&j| j != i) {
            let (other, (x, y)) = (&models[j], &curves[j]);
            p.series.push(Series::line(other.name(), x.clone(), y.clone(), color_of(other.name())).faint());
        }
        let (x, y) = &curves[i];
        p.series.push(Series::line(m.name(), x.clone(), y.clone(), color_of(m.name())));
        panels.push(p);
    }
    panels
}

/// A model's colour, the same in every figure: fixed for the shipped models, derived from the name
/// for the others.
fn color_of(name: &str) -> RGBColor {
    match name {
        "mcpherson-paper" => PALETTE[0],
        "mcpherson-exact" => PALETTE[1],
        "quarter-car-linear" => PALETTE[2],
        other => PALETTE[3 + other.bytes().map(usize::from).sum::<usize>() % (PALETTE.len() - 3)],
    }
}

fn figure(title: &str, panels: Vec<Panel>) -> Figure {
    // One panel gets more room, so that the title fits and the curve is not a thumbnail.
    let panel_size = match panels.len() {
        0 | 1 => (960, 600),
        2 => (760, 560),
        _ => (640, 500),
    };
    // Four panels make a square rather than a row of three and one below.
    let columns = match panels.len() {
        4 => 2,
        n => n.clamp(1, 3),
    };
    Figure::new(title, columns, panel_size, panels)
}

fn fig6(models: &[ModelEntry], runs: &[Table]) -> (Figure, Table) {
    let pick = |v: &[f64]| v.iter().step_by(FIG6_STRIDE).copied().collect::<Vec<f64>>();
    let t = pick(column(&runs[0], "t"));
    let zr = pick(column(&runs[0], "zr"));
    let curves: Vec<(Vec<f64>, Vec<f64>)> = runs.iter().map(|r| (t.clone(), pick(column(r, "zs")))).collect();
    let (t_unit, zs_unit) = (runs[0].unit("t"), runs[0].unit("zs"));
    let mut base = Panel::new(units::axis("Time", t_unit), units::axis("Sprung mass displacement Zs", zs_unit));
    base.x_range = Some((0.0, T_END));
    let road = Series::line("road Zr, eq. (41)", t.clone(), zr.clone(), plot::GREY).dashed().width(1);
    let panels = side_by_side(models, &curves, &base, |p| p.series.push(road.clone()));
    let mut table = Table::default();
    table.push("t", t_unit, t);
    table.push("zr", runs[0].unit("zr"), zr);
    for ((m, r), (_, zs)) in models.iter().zip(runs).zip(curves) {
        table.push(format!("zs:{}", m.name()), r.unit("zs"), zs);
    }
    (figure("Fig. 6: Zs response to the paper road (50 mm up at 15 s, down at 35 s)", panels), table)
}

/// The factor and unit an acceleration is shown in: mm/s² as in the paper when it is in m/s².
fn millimetres(unit: &str) -> (f64, String) {
    if unit == "m/s^2" { (1e3, "mm/s^2".to_string()) } else { (1.0, unit.to_string()) }
}

fn fig7(models: &[ModelEntry], runs: &[Table]) -> (Figure, Table) {
    let t_all = column(&runs[0], "t");
    let window: Vec<usize> =
        (0..t_all.len()).filter(|&i| t_all[i] >= FIG7_WINDOW.0 - 1e-9 && t_all[i] <= FIG7_WINDOW.1 + 1e-9).collect();
    let t: Vec<f64> = window.iter().map(|&i| t_all[i]).collect();
    let curves: Vec<(Vec<f64>, Vec<f64>)> = runs
        .iter()
        .map(|r| {
            let (a, factor) = (column(r, "zs_ddot"), millimetres(r.unit("zs_ddot")).0);
            (t.clone(), window.iter().map(|&i| a.get(i).map_or(f64::NAN, |v| v * factor)).collect())
        })
        .collect();
    let t_unit = runs[0].unit("t");
    let shown = millimetres(runs[0].unit("zs_ddot")).1;
    let mut base = Panel::new(units::axis("Time", t_unit), units::axis("Sprung mass acceleration", &shown));
    base.x_range = Some(FIG7_WINDOW);
    let panels = side_by_side(models, &curves, &base, |_| {});
    let mut table = Table::default();
    table.push("t", t_unit, t);
    for ((m, r), (_, a)) in models.iter().zip(runs).zip(curves) {
        table.push(format!("zs_ddot:{}", m.name()), millimetres(r.unit("zs_ddot")).1, a);
    }
    (figure("Fig. 7: sprung mass acceleration at the 50 mm step up (t = 15 s)", panels), table)
}

fn kinematic_figure(output: &str, models: &[ModelEntry], sweeps: &[Table]) -> (Figure, Table) {
    let (what, column_name, title) = if output == "beta" {
        ("Camber angle", "camber", "Fig. 8: wheel vertical motion vs camber angle")
    } else {
        ("Track width variation", "track_width_variation", "Fig. 9: wheel vertical motion vs track width variation")
    };
    // Each model's output in the unit plots show it in (camber in degrees).
    let shown: Vec<(f64, &str)> = sweeps.iter().map(|s| units::plotted(s.unit(output))).collect();
    let zu = column(&sweeps[0], "zu").to_vec();
    let zu_unit = sweeps[0].unit("zu");
    let curves: Vec<(Vec<f64>, Vec<f64>)> = sweeps
        .iter()
        .zip(&shown)
        .map(|(s, &(factor, _))| (column(s, output).iter().map(|v| v * factor).collect(), zu.clone()))
        .collect();
    let mut base = Panel::new(units::axis(what, shown[0].1), units::axis("Wheel vertical motion Zu", zu_unit));
    base.y_range = Some(plot::padded((SWEEP.0, SWEEP.1), 0.05));
    let panels = side_by_side(models, &curves, &base, |_| {});
    let mut table = Table::default();
    table.push("zu", zu_unit, zu);
    for ((m, (x, _)), &(_, unit)) in models.iter().zip(curves).zip(&shown) {
        table.push(format!("{column_name}:{}", m.name()), unit, x);
    }
    (figure(&format!("{title} (kinematic sweep, Zs = 0)"), panels), table)
}

/// The factor and unit a kinematic quantity is shown in: lengths in mm, angles in degrees.
fn kinematic_unit(unit: &str) -> (f64, String) {
    match unit {
        "m" => (1e3, "mm".to_string()),
        u => {
            let (factor, shown) = units::plotted(u);
            (factor, shown.to_string())
        }
    }
}

/// The double wishbone's kinematic curves against the wheel travel zu - zs of a sweep at zs = 0, one
/// panel per output, with the CSV of the curves in the units shown.
fn double_wishbone_figure(sweep: &Table) -> (Figure, Table) {
    let (travel_factor, travel_unit) = kinematic_unit(sweep.unit("zu"));
    let travel: Vec<f64> = column(sweep, "zu").iter().map(|z| z * travel_factor).collect();
    let x_label = units::axis("Wheel travel zu - zs", &travel_unit);
    let mut table = Table::default();
    table.push("wheel_travel", &travel_unit, travel.clone());
    let mut panels = Vec::new();
    for (k, (name, title)) in DOUBLE_WISHBONE_PANELS.into_iter().enumerate() {
        let Some(values) = sweep.get(name) else { continue };
        let (factor, unit) = kinematic_unit(sweep.unit(name));
        let y: Vec<f64> = values.iter().map(|v| v * factor).collect();
        let mut panel = Panel::new(x_label.clone(), units::axis(name, &unit));
        panel.title = Some(title.to_string());
        let mut line = Series::line(name, travel.clone(), y.clone(), PALETTE[k % PALETTE.len()]);
        line.label = None;
        panel.series.push(line);
        if panel.clip_far_tails(&unit) > 0 {
            panel.title = panel.title.map(|t| format!("{t} (axis clipped)"));
        }
        panels.push(panel);
        table.push(name, unit, y);
    }
    let (lo, hi, _) = DOUBLE_WISHBONE_SWEEP;
    let title = format!(
        "{DOUBLE_WISHBONE}: kinematic curves over wheel travel {} to {} mm (kinematic sweep, Zs = 0)",
        lo * 1e3,
        hi * 1e3
    );
    (figure(&title, panels), table)
}

/// Writes `stem.png`, `stem.svg` and `stem.csv` into temporary files in `dir`, committed with the
/// other figures.
fn save(dir: &Path, stem: &str, figure: &Figure, table: &Table, files: &mut Files) -> Result<Vec<PathBuf>, CliError> {
    let paths: Vec<PathBuf> = ["png", "svg", "csv"].iter().map(|e| dir.join(format!("{stem}.{e}"))).collect();
    let mut outs = paths.iter().map(|p| files.outputs.create("", p)).collect::<Result<Vec<_>, _>>()?;
    plot::save(figure, &mut outs[0])?;
    plot::save(figure, &mut outs[1])?;
    outs[2].write_with(|f| table.write_csv(f))?;
    files.pending.extend(outs);
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mechgen::registry::register;
    use mechgen_runtime::models::QuarterCar;
    use mechgen_runtime::{Model, ModelInfo, Status};

    /// The quarter car with the McPherson outputs of the paper model's exact limit
    /// (docs/mcpherson.md#the-shipped-paper-model-in-closed-form) bolted on: enough to draw every figure before the generated solvers exist.
    /// `V` tells two variants apart (the second has a 10 % shorter lever `e`).
    #[derive(Clone, Default)]
    struct MockMcPherson<const V: u8>(QuarterCar<f64>);

    const OUTPUTS: &[&str] = &["yc", "beta", "theta", "l", "ytl"];
    const UNITS: &[&str] = &["m", "rad", "rad", "m", "m"];
    const INFO_A: ModelInfo = ModelInfo { name: "mcpherson-paper", outputs: OUTPUTS, output_units: UNITS, ..QUARTER };
    const INFO_B: ModelInfo = ModelInfo { name: "mcpherson-exact", outputs: OUTPUTS, output_units: UNITS, ..QUARTER };
    const QUARTER: ModelInfo = mechgen_runtime::models::QUARTER_CAR_INFO;

    impl<const V: u8> Model<f64> for MockMcPherson<V> {
        const INFO: &'static ModelInfo = if V == 0 { &INFO_A } else { &INFO_B };
        fn accelerations(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], qdd: &mut [f64]) -> Status {
            self.0.accelerations(t, q, qd, u, ud, qdd)
        }
        fn outputs(&self, _t: f64, q: &[f64], _qd: &[f64], _u: &[f64], _ud: &[f64], out: &mut [f64]) -> Status {
            let (yp0, zp0, yc0, zc0, r) = (0.2490, -0.0608, 0.4279, 0.0388, 0.3);
            let e = (yp0 - yc0) * if V == 0 { 1.0 } else { 0.9 };
            let f = zp0 - zc0;
            let (zs, zu) = (q[0], q[1]);
            let a = zp0 / yp0;
            out.copy_from_slice(&[
                yc0 + a * zs - f / e * zu,
                zu / e,
                zs / yp0,
                (0.58736f64.powi(2) + 0.28632 * zs / yp0).sqrt() - 0.58736,
                a * zs - (f + r) / e * zu,
            ]);
            Status::OK
        }
        fn param(&self, index: usize) -> f64 {
            self.0.param(index)
        }
        fn set_param(&mut self, index: usize, value: f64) {
            self.0.set_param(index, value)
        }
    }

    #[test]
    fn every_figure_is_drawn_side_by_side_when_the_mcpherson_models_are_registered() {
        let models = [
            register::<QuarterCar<f64>>("linear"),
            register::<MockMcPherson<1>>("mock exact"),
            register::<MockMcPherson<0>>("mock paper"),
        ];
        let keep = std::env::var_os("MECHGEN_FIGURES_DIR").map(PathBuf::from);
        let temp = tempfile::tempdir().unwrap();
        let dir = keep.as_deref().unwrap_or(temp.path());
        let report = draw_all(&models, dir).unwrap();
        assert_eq!(report.len(), 5, "{report:#?}");
        assert!(report[4].starts_with("double-wishbone: skipped: the model `double-wishbone` is not registered"));
        for (line, fig) in report.iter().zip(["fig6", "fig7", "fig8", "fig9"]) {
            assert!(line.starts_with(fig) && !line.contains("skipped"), "{line}");
        }
        assert!(report[0].contains("(mcpherson-paper, mcpherson-exact, quarter-car-linear)"), "{}", report[0]);
        assert!(report[2].contains("(mcpherson-paper, mcpherson-exact)"), "{}", report[2]);
        let csv = std::fs::read_to_string(dir.join("fig8.csv")).unwrap();
        assert_eq!(csv.lines().next().unwrap(), "zu [m],camber:mcpherson-paper [deg],camber:mcpherson-exact [deg]");
        assert_eq!(csv.lines().count(), 202);
        for stem in ["fig6", "fig7", "fig8", "fig9"] {
            let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        }
    }

    #[test]
    fn models_of_far_wider_span_get_one_common_panel_and_the_others_are_zoomed_in() {
        let models = [
            register::<MockMcPherson<0>>("wide"),
            register::<MockMcPherson<1>>("narrow"),
            register::<QuarterCar<f64>>("narrower"),
        ];
        let y: Vec<f64> = (0..=10).map(|i| i as f64).collect();
        let curve =
            |from: f64, to: f64| (y.iter().map(|v| from + (to - from) * v / 10.0).collect::<Vec<f64>>(), y.clone());
        // The wide model sets the common scale, so it needs no panel of its own.
        let curves = [curve(-1.0, 60.0), curve(0.0, 6.0), curve(5.0, 0.0)];
        let panels = side_by_side(&models, &curves, &Panel::new("x", "y"), |_| {});
        let titles: Vec<&str> = panels.iter().map(|p| p.title.as_deref().unwrap()).collect();
        assert_eq!(titles, ["all models, one scale", "mcpherson-exact, zoomed in", "quarter-car-linear, zoomed in"]);
        assert_eq!(panels[0].series.len(), 3);
        // The two narrow models share one range that holds them both, and each shows the other behind.
        let (lo, hi) = panels[1].x_range.unwrap();
        assert_eq!(panels[1].x_range, panels[2].x_range);
        assert!(lo < 0.0 && hi > 6.0 && hi - lo < 7.0, "({lo}, {hi})");
        assert_eq!(panels[1].series.len(), 2);
        assert!((lo, hi) != panels[0].x_range.unwrap());
        // Comparable spans: one panel per model on one scale.
        let curves = [curve(0.0, 6.0), curve(0.0, 5.0), curve(0.0, -4.0)];
        let panels = side_by_side(&models, &curves, &Panel::new("x", "y"), |_| {});
        assert_eq!(panels.len(), 3);
        assert!(panels.iter().all(|p| p.x_range == panels[0].x_range && p.series.len() == 3));
    }

    #[test]
    fn figures_without_a_capable_model_are_skipped_with_a_note() {
        let temp = tempfile::tempdir().unwrap();
        let report = draw_all(&[register::<QuarterCar<f64>>("linear")], temp.path()).unwrap();
        assert!(report[0].starts_with("fig6: sprung mass displacement"), "{}", report[0]);
        assert!(report[2].starts_with("fig8: skipped: no registered model has a `beta` output"), "{}", report[2]);
        assert!(report[3].contains("mcpherson-paper and mcpherson-exact will"), "{}", report[3]);
        assert!(!temp.path().join("fig8.png").exists());
    }
}
