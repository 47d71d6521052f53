//! The examples of `docs/language.md`, checked, so that the reference of the declaration language
//! cannot drift from the language.
//!
//! The document's fenced blocks are read by their info string:
//!
//! * ```` ```mech ````: a declaration (the text of a `.mech` file). It must compile through the file
//!   door, `mechgen::codegen::compile_file(text, "example.mech")`, and its solver module must emit.
//! * ```` ```mech,fails ````: a declaration that must be refused. Its first line is a comment
//!   `// error: SUBSTRING`, and `compile_file` must fail with an error whose message contains
//!   `SUBSTRING`.
//! * ```` ```rust ````: Rust code. Each such block is a real test in this file: its text appears here
//!   verbatim, every non-empty line indented by four spaces, as the body of a module `mod NAME {...}`
//!   that follows a line holding only the marker comment `// From docs/language.md.`; the module's
//!   `#[test] fn runs()` calls the block's `fn main`. Edit the block in the document and here together
//!   (the test names the block it cannot find). The file holds exactly as many marked modules as the
//!   document has `rust` blocks, so an example removed from the document does not linger here.
//! * ```` ```rust,ignore ````: Rust code that only makes sense inside a user's crate (it names files of
//!   that crate); not checked.
//!
//! Any other info string that starts with `mech` or `rust` is refused, so a misspelt marker cannot
//! silently skip an example. Blocks with other info strings (`text`, `sh`, `toml`) are prose.

use std::path::Path;

/// One fenced block of the document.
#[derive(Debug)]
struct Block {
    /// The info string after the opening fence (`mech`, `mech,fails`, `rust`, ...).
    info: String,
    /// Line of the opening fence (1-based), for messages.
    line: usize,
    /// The lines between the fences, each ending with `\n`.
    text: String,
}

/// The fenced blocks of a Markdown text (fences of three backticks, optionally indented; the
/// indentation of the opening fence is removed from the block's lines).
fn blocks(doc: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<(String, usize, usize, Vec<String>)> = None;
    for (k, line) in doc.lines().enumerate() {
        let trimmed = line.trim_start();
        let indent = line.len() - trimmed.len();
        match open.take() {
            None => {
                if let Some(info) = trimmed.strip_prefix("```") {
                    open = Some((info.trim().to_string(), k + 1, indent, Vec::new()));
                }
            }
            Some((info, at, ind, mut lines)) => {
                if trimmed.trim_end() == "```" {
                    let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
                    out.push(Block { info, line: at, text });
                } else {
                    let cut = line.bytes().take(ind).take_while(|&b| b == b' ').count();
                    lines.push(line[cut..].to_string());
                    open = Some((info, at, ind, lines));
                }
            }
        }
    }
    assert!(open.is_none(), "docs/language.md: a fenced block is not closed");
    out
}

fn document() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/language.md");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The expected error of a `mech,fails` block: the text after `// error: ` on its first line.
fn expected_error(block: &Block) -> &str {
    let first = block.text.lines().next().unwrap_or("");
    first.strip_prefix("// error: ").map(str::trim).filter(|s| !s.is_empty()).unwrap_or_else(|| {
        panic!("docs/language.md:{}: a `mech,fails` block starts with `// error: SUBSTRING`", block.line)
    })
}

#[test]
fn every_mech_example_compiles_or_fails_as_marked() {
    let doc = document();
    let (mut compiled, mut refused) = (0, 0);
    for block in blocks(&doc) {
        let at = format!("docs/language.md:{}", block.line);
        match block.info.as_str() {
            "mech" => {
                let c = mechgen::codegen::compile_file(&block.text, "example.mech").unwrap_or_else(|errors| {
                    let list: Vec<String> = errors.iter().map(ToString::to_string).collect();
                    panic!("{at}: the example does not compile:\n{}\n{}", list.join("\n"), block.text)
                });
                let options = mechgen::codegen::EmitOptions::default();
                let tokens = mechgen::codegen::emit_module(&c, &options)
                    .unwrap_or_else(|e| panic!("{at}: the example's solver does not emit: {e}"));
                mechgen::codegen::pretty(&tokens)
                    .unwrap_or_else(|e| panic!("{at}: the emitted solver is not Rust: {e}"));
                compiled += 1;
            }
            "mech,fails" => {
                let want = expected_error(&block);
                match mechgen::codegen::compile_file(&block.text, "example.mech") {
                    Ok(_) => panic!("{at}: the example compiles, but is marked to fail with `{want}`"),
                    Err(errors) => {
                        let list: Vec<String> = errors.iter().map(ToString::to_string).collect();
                        assert!(
                            errors.iter().any(|e| e.message.contains(want)),
                            "{at}: expected an error containing `{want}`, got:\n{}",
                            list.join("\n")
                        );
                    }
                }
                refused += 1;
            }
            "rust" | "rust,ignore" => {}
            other if other.starts_with("mech") || other.starts_with("rust") => {
                panic!("{at}: unknown info string `{other}` (mech, mech,fails, rust, rust,ignore)")
            }
            _ => {}
        }
    }
    assert!(compiled >= 20, "only {compiled} compiling examples found");
    assert!(refused >= 40, "only {refused} failing examples found");
}

#[test]
fn every_rust_example_is_a_test_in_this_file() {
    let doc = document();
    let source = include_str!("language_examples.rs");
    let mut count = 0;
    for block in blocks(&doc).iter().filter(|b| b.info == "rust") {
        let indented: String =
            block.text.lines().map(|l| if l.is_empty() { "\n".to_string() } else { format!("    {l}\n") }).collect();
        assert!(
            source.contains(&indented),
            "docs/language.md:{}: this `rust` block is not in tests/language_examples.rs (indented by four spaces, \
             inside a module):\n{}",
            block.line,
            block.text
        );
        count += 1;
    }
    // The marker, assembled so that this line does not count as one.
    let marker = ["// From docs/language", ".md."].concat();
    let modules = source.lines().filter(|l| l.trim() == marker).count();
    assert_eq!(modules, count, "this file has {modules} marked example modules, the document {count} `rust` blocks");
    assert!(count >= 4, "only {count} rust examples found");
}

// The `rust` blocks of the document, in its order, each the body of one module.

// From docs/language.md.
mod quick_start {
    mechgen::mechanism! {
        /// A mass on a spring and damper, driven through the spring by a base input.
        model oscillator;
        coordinates x: "m";
        inputs base: "m";
        /// Mass.
        parameter mass: "kg" = 2.0;
        /// Stiffness.
        parameter k: "N/m" = 800;
        /// Damping.
        parameter c: "N*s/m" = 8;
        let stretch = x - base;
        kinetic = 1/2*mass*x_dot^2;
        potential = 1/2*k*stretch^2;
        dissipation = 1/2*c*stretch_dot^2;
        /// Spring force.
        output force: "N" = k*stretch;
    }

    use mechgen::runtime::{SimOptions, road, simulate};

    fn main() {
        let p = oscillator::Params::<f64>::default();
        // At rest 10 mm above the base: m x'' = -k x, so x'' = -800 * 0.01 / 2 = -4 m/s^2.
        let (qdd, status) = oscillator::rhs(&p, 0.0, &[0.01], &[0.0], &[0.0], &[0.0]);
        assert!(status.is_ok());
        assert!((qdd[0] + 4.0).abs() < 1e-12);
        // 4 s after a 10 mm step of the base at 0.1 s, adaptive Dormand-Prince (the default method).
        let roads = [road::parse("step:t0=0.1,t1=0.11,h=0.01").unwrap()];
        let options = SimOptions { t_end: 4.0, ..SimOptions::default() };
        let run = simulate(&p, &roads, &[0.0, 0.0], &options).unwrap();
        let x = run.column("x", 0).unwrap();
        assert!((x.last().unwrap() - 0.01).abs() < 1e-4); // settled on the raised base
        let force = run.column("force", 0).unwrap();
        assert!(force.last().unwrap().abs() < 0.1);
    }

    #[test]
    fn runs() {
        main();
    }
}

// From docs/language.md.
mod generated_file {
    #[rustfmt::skip]
    #[allow(clippy::all)]
    mod generated {
        include!("data/oscillator.rs");
    }

    use generated::oscillator; // the module the file declares, named by `model`

    fn main() {
        let p = oscillator::Params::<f64>::default();
        let (qdd, status) = oscillator::rhs(&p, 0.0, &[0.01], &[0.0], &[0.0], &[0.0]);
        assert!(status.is_ok() && (qdd[0] + 4.0).abs() < 1e-12);
        assert_eq!(oscillator::OUTPUT_UNITS, ["N"]);
    }

    #[test]
    fn runs() {
        main();
    }
}

// From docs/language.md.
mod parameters_and_the_model_trait {
    mechgen::mechanism! {
        /// A quarter car with a linear suspension.
        model quarter_car "quarter-car-linear";
        coordinates zs: "m", zu: "m";
        inputs zr: "m";
        /// Sprung mass.
        parameter ms: "kg" = 400;
        /// Unsprung mass.
        parameter mu: "kg" = 40;
        parameter ks: "N/m" = 20000;
        parameter bs: "N*s/m" = 1500;
        parameter kt: "N/m" = 200000;
        kinetic = 1/2*ms*zs_dot^2 + 1/2*mu*zu_dot^2;
        potential = 1/2*ks*(zs - zu)^2 + 1/2*kt*(zu - zr)^2;
        dissipation = 1/2*bs*(zs_dot - zu_dot)^2;
        output travel = zu - zs;
        output tyre_force: "N" = -kt*(zu - zr);
    }

    use mechgen::runtime::Model;

    fn main() {
        use quarter_car as qc;
        assert_eq!((qc::NAME, qc::N, qc::INPUTS, qc::PARAMS), ("quarter-car-linear", 2, 1, 5));
        assert_eq!(qc::COORDINATE_UNITS, ["m", "m"]);
        assert_eq!(qc::OUTPUT_NAMES, ["travel", "tyre_force"]);
        assert_eq!(qc::OUTPUT_UNITS, ["m", "N"]); // inferred, declared
        assert_eq!(qc::PARAMETERS[0].doc, "Sprung mass.");
        assert!(qc::PARAMETERS[0].check(-1.0).is_err()); // masses are positive by default

        // Parameters: defaults, getters, setters, and values in declaration order.
        let mut p = qc::Params::<f64>::default().with_ks(25000.0);
        p.set_bs(1800.0);
        assert_eq!(p.values(), [400.0, 40.0, 25000.0, 1800.0, 200000.0]);
        assert_eq!(p.ms(), 400.0);
        assert_eq!(qc::Params::from_values(p.values()), p);

        // The solver functions, at a state with the wheel 1 cm up and the road flat.
        let (q, qd, u, ud) = ([0.0, 0.01], [0.0, 0.0], [0.0], [0.0]);
        let (qdd, status) = qc::rhs(&p, 0.0, &q, &qd, &u, &ud);
        assert!(status.is_ok());
        assert!((qdd[0] - 25000.0 * 0.01 / 400.0).abs() < 1e-12); // the spring lifts the body
        let m = qc::mass_matrix(&p, 0.0, &q, &qd, &u, &ud);
        assert_eq!(m, [[400.0, 0.0], [0.0, 40.0]]);
        let (out, _) = qc::outputs(&p, 0.0, &q, &qd, &u, &ud);
        assert_eq!(out[0], 0.01);

        // The same through the runtime's trait, by parameter index.
        let ks = qc::INFO.param_index("ks").unwrap();
        p.set_param(ks, 30000.0);
        let mut a = [0.0; 2];
        let status = p.accelerations(0.0, &q, &qd, &u, &ud, &mut a);
        assert!(status.is_ok() && (a[0] - 30000.0 * 0.01 / 400.0).abs() < 1e-12);
    }

    #[test]
    fn runs() {
        main();
    }
}

// From docs/language.md.
mod pose_solve {
    mechgen::mechanism! {
        model slider_crank;
        coordinates phi: "rad" in -pi..pi;
        parameter r: "m" = 0.05;
        parameter Lc: "m" = 0.18;
        parameter J: "kg*m^2" = 0.004;
        parameter ms: "kg" = 0.6;
        parameter k: "N/m" = 3000;
        parameter s0: "m" = 0.17;
        parameter c: "N*s/m" = 4;
        dependent s: "m" = r + Lc;
        constraint (s - r*cos(phi))^2 + (r*sin(phi))^2 = Lc^2;
        kinetic = 1/2*J*phi_dot^2 + 1/2*ms*s_dot^2;
        potential = 1/2*k*(s - s0)^2;
        dissipation = 1/2*c*s_dot^2;
        output piston: "m" = s;
    }

    use mechgen::runtime::Status;

    fn main() {
        use slider_crank as sc;
        let p = sc::Params::<f64>::default();
        let (q, qd) = ([0.5], [2.0]);
        assert_eq!(sc::DEPENDENT_NAMES, ["s"]);

        // The pose: here the closed form s = r cos(phi) + sqrt(Lc^2 - r^2 sin^2(phi)).
        let pose = sc::solve_pose(&p, &q);
        let exact = 0.05 * 0.5f64.cos() + (0.18f64.powi(2) - (0.05 * 0.5f64.sin()).powi(2)).sqrt();
        assert!((pose[0] - exact).abs() < 1e-14);

        // Accelerations and outputs sharing one pose, and the same from rhs, which solves it itself.
        let (a1, s1) = sc::rhs_at_pose(&p, 0.0, &q, &qd, &[], &[], &pose);
        let (out, s2) = sc::outputs_at_pose(&p, 0.0, &q, &qd, &[], &[], &pose);
        let (a2, _) = sc::rhs(&p, 0.0, &q, &qd, &[], &[]);
        assert!(s1.union(s2).is_ok());
        assert!((a1[0] - a2[0]).abs() < 1e-9 && (out[0] - pose[0]).abs() < 1e-15);

        // A warm start from the previous pose, for a small step of the crank.
        let mut warm = pose;
        let (_, status) = sc::rhs_warm(&p, 0.0, &[0.501], &qd, &[], &[], &mut warm);
        assert!(status.is_ok());
        assert!((warm[0] - sc::solve_pose(&p, &[0.501])[0]).abs() < 1e-14);

        // Outside the declared domain every function says so.
        let (_, status) = sc::rhs(&p, 0.0, &[4.0], &qd, &[], &[]);
        assert!(status.contains(Status::OUT_OF_DOMAIN));
        let (deps, status) = sc::dependents(&p, 0.0, &[4.0], &qd, &[], &[]);
        assert!(status.contains(Status::OUT_OF_DOMAIN) && deps.len() == 1);
    }

    #[test]
    fn runs() {
        main();
    }
}

// From docs/language.md.
mod fixed_step_loop {
    mechgen::mechanism! {
        model shaker;
        coordinates x: "m";
        inputs base: "m";
        parameter m: "kg" = 1;
        parameter k: "N/m" = 400;
        parameter c: "N*s/m" = 2;
        kinetic = 1/2*m*x_dot^2;
        potential = 1/2*k*(x - base)^2;
        dissipation = 1/2*c*(x_dot - base_dot)^2;
    }

    fn main() {
        let p = shaker::Params::<f64>::default();
        // The base shakes at 1 Hz with 1 mm amplitude: u = A sin(w t), u_dot = A w cos(w t).
        let (amp, w) = (1e-3, 2.0 * std::f64::consts::PI);
        let base = |t: f64| shaker::Input { u: [amp * (w * t).sin()], ud: [amp * w * (w * t).cos()] };
        let mut x = shaker::State::<f64>::default();
        let dt = 1e-3;
        let mut peak: f64 = 0.0;
        for step in 0..10_000 {
            let t = step as f64 * dt;
            let status = shaker::step_rk4(&p, t, dt, &mut x, &base(t), &base(t + dt / 2.0), &base(t + dt));
            assert!(status.is_ok(), "{status} at t = {t}");
            if t > 5.0 {
                peak = peak.max(x.q[0].abs());
            }
        }
        // The steady amplitude of base excitation: natural frequency 20 rad/s, damping ratio 0.05.
        let (r, zeta) = (w / 20.0, 0.05);
        let gain = ((1.0 + (2.0 * zeta * r).powi(2)) / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2))).sqrt();
        assert!((peak / (amp * gain) - 1.0).abs() < 0.01, "{peak}");
    }

    #[test]
    fn runs() {
        main();
    }
}

// From docs/language.md.
mod simd_lanes {
    mechgen::mechanism! {
        model spring_mass;
        coordinates x: "m";
        parameter mass: "kg" = 1.0;
        parameter k: "N/m" = 100;
        kinetic = 1/2*mass*x_dot^2;
        potential = 1/2*k*x^2;
    }

    use mechgen::runtime::Scalar;
    use wide::f64x4;

    fn main() {
        // Four parameter sets in one value: lane i has the mass i + 1.
        let p = spring_mass::Params::<f64x4>::default().with_mass(f64x4::from([1.0, 2.0, 3.0, 4.0]));
        let zero = f64x4::splat(0.0);
        let (qdd, status) = spring_mass::rhs(&p, zero, &[f64x4::splat(0.1)], &[zero], &[], &[]);
        assert!(status.is_ok()); // a bit would be set if any lane failed
        for lane in 0..4 {
            let mass = lane as f64 + 1.0;
            assert!((Scalar::lane(qdd[0], lane) + 100.0 * 0.1 / mass).abs() < 1e-12);
        }
    }

    #[test]
    fn runs() {
        main();
    }
}

// From docs/language.md.
mod compiling_at_run_time {
    fn main() {
        let good = "model m; coordinates x: \"m\"; parameter m: \"kg\" = 1; kinetic = 1/2*m*x_dot^2;";
        let compiled = mechgen::codegen::compile_file(good, "good.mech").unwrap();
        assert!(compiled.summary().starts_with("model m (m)"));

        let bad = "model m;\ncoordinates x;\nkinetic = 1/2*mass*x_dot^2;\n";
        let errors = mechgen::codegen::compile_file(bad, "bad.mech").err().unwrap();
        assert_eq!(errors[0].to_string(), "bad.mech:3:15: undeclared symbol `mass`");
        assert_eq!((errors[0].line, errors[0].column), (3, 15));
    }

    #[test]
    fn runs() {
        main();
    }
}
