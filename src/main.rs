//! The `mechgen` command-line tool: lists, simulates and sweeps the registered models and redraws the
//! paper's figures. Every failure is one line on stderr (`error: ...`) and a non-zero exit status:
//! 2 for bad input, 1 when a simulation fails numerically.

use mechgen::cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    quiet_panics();
    cli::interrupt::install();
    let parsed = cli::Cli::try_parse();
    let args = match parsed {
        Ok(args) => args,
        Err(e) => return usage_error(&e),
    };
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", cli::printable(&e.to_string()));
            ExitCode::from(e.exit_code())
        }
    }
}

/// Help and version go to stdout as clap renders them; usage errors become one line, exit status 2.
fn usage_error(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        // Bare `mechgen` is most likely a slip: one line says where the list is, not seventeen.
        ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand | ErrorKind::MissingSubcommand
            if std::env::args_os().len() <= 1 =>
        {
            eprintln!("error: no subcommand given; run `mechgen --help` for the list");
            ExitCode::from(2)
        }
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            ExitCode::from(if e.use_stderr() { 2 } else { 0 })
        }
        _ => {
            // `args_os`: `args` panics on an argument that is not UTF-8.
            let subcommand = std::env::args_os().nth(1).and_then(|a| a.into_string().ok()).filter(|a| {
                ["models", "simulate", "sweep", "figures", "eval", "generate", "montecarlo", "merge", "bench"]
                    .contains(&a.as_str())
            });
            eprintln!("error: {}", cli::printable(&cli::clap_error_line(e, subcommand.as_deref())));
            ExitCode::from(2)
        }
    }
}

/// A panic is a bug: report it as one line, without the backtrace hint, instead of the default text.
fn quiet_panics() {
    std::panic::set_hook(Box::new(|info| {
        let message = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string());
        let place = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        eprintln!("error: internal error (a bug in mechgen): {}{place}", message.replace('\n', "; "));
    }));
}
