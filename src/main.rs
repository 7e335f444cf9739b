//! The `spinbench` command line (see [`cli`]).

use std::process::ExitCode;

mod cli;

fn main() -> ExitCode {
    // A panic is a bug, never the input's fault: one line naming it as such
    // (rows already written are complete, each is flushed as it is made).
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        // (A reader that closed our standard output, `spinbench ... | head`,
        // ended the run by choice: every line it took was complete.)
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!("spinbench: internal error (a bug, please report it): {msg}{at}");
        std::process::exit(cli::exit::INTERNAL);
    }));
    cli::run()
}
