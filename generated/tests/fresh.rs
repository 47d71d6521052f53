//! The checked-in solvers are exactly what `mechgen generate` emits from their declarations (compared
//! byte for byte, so the files themselves are the record of the emitted code), and their derivation
//! summaries are snapshotted. Run with `UPDATE_GENERATED=1` to rewrite stale files.

use std::path::{Path, PathBuf};

/// `(declaration, emitted file)` relative to the workspace root.
const MODELS: &[(&str, &str)] = &[
    ("generated/models/mcpherson_paper.mech", "generated/src/mcpherson_paper.rs"),
    ("generated/models/mcpherson_exact.mech", "generated/src/mcpherson_exact.rs"),
    ("generated/models/mcpherson_variant.mech", "generated/src/mcpherson_variant.rs"),
    ("generated/models/double_wishbone.mech", "generated/src/double_wishbone.rs"),
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}

/// The command that regenerates one file, as the banner names it.
pub fn command(mech: &str, out: &str) -> String {
    format!("mechgen generate {mech} -o {out} --runtime-path mechgen_runtime")
}

#[test]
fn generated_is_fresh() {
    let update = std::env::var_os("UPDATE_GENERATED").is_some();
    for &(mech, out) in MODELS {
        let text = std::fs::read_to_string(root().join(mech)).expect("declaration");
        let code = match mechgen_codegen::generate_file(&text, mech, &command(mech, out), "mechgen_runtime") {
            Ok(code) => code,
            Err(errors) => panic!("{mech} does not compile: {errors:?}"),
        };
        let path = root().join(out);
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        if update {
            std::fs::write(&path, &code).expect("write");
        } else {
            assert!(
                committed == code,
                "{out} is stale: run `cargo run -- generate {mech} -o {out} --runtime-path mechgen_runtime` (or UPDATE_GENERATED=1 cargo test -p mechgen-generated)"
            );
        }
    }
}

#[test]
fn derivation_summaries() {
    for &(mech, _) in MODELS {
        let text = std::fs::read_to_string(root().join(mech)).expect("declaration");
        let compiled = mechgen_codegen::compile_file(&text, mech).expect("compiles");
        let name = Path::new(mech).file_stem().unwrap().to_string_lossy().to_string();
        insta::assert_snapshot!(format!("{name}_summary"), compiled.summary());
    }
}
