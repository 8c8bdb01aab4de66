//! `craneplan` — command line of the timber-crane motion-planning workbench.

#[cfg(not(target_arch = "wasm32"))]
mod cli;
#[cfg(not(target_arch = "wasm32"))]
mod plots;

#[cfg(not(target_arch = "wasm32"))]
use clap::Parser;
#[cfg(not(target_arch = "wasm32"))]
use std::process::ExitCode;

/// In the browser the binary is the workbench alone (`web/index.html`).
#[cfg(target_arch = "wasm32")]
fn main() {
    craneplan_app::web::start();
}

#[cfg(not(target_arch = "wasm32"))]
fn main() -> ExitCode {
    // A panic is a bug, but the user still gets one line, not a backtrace.
    std::panic::set_hook(Box::new(|info| {
        // `craneplan … | head` closes stdout early; `print!` then panics. That is the
        // reader's choice, not a bug: end quietly as a SIGPIPE-killed tool would (141).
        if info.to_string().contains("failed printing to stdout: Broken pipe") {
            std::process::exit(141);
        }
        eprintln!("error: internal error (please report): {info}");
    }));
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(err) if !err.use_stderr() => {
            // --help, --version (a closed pipe is fine)
            let _ = err.print();
            return ExitCode::SUCCESS;
        }
        Err(err) => {
            eprintln!("{} (see --help)", one_line(&err.render().to_string()));
            return ExitCode::from(2);
        }
    };
    match cli::run(args) {
        Ok(code) => code,
        Err(err) => {
            let chain: Vec<String> = err.chain().map(|e| e.to_string()).collect();
            eprintln!("error: {}", chain.join(": "));
            ExitCode::FAILURE
        }
    }
}

/// clap's message without its usage block, folded into one line.
#[cfg(not(target_arch = "wasm32"))]
fn one_line(rendered: &str) -> String {
    rendered
        .lines()
        .take_while(|l| !l.starts_with("Usage:"))
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}
