//! What a command ends with when it does not succeed: a [`CliError`] with
//! its exit code, printed once by [`super::run`] (as ripgrep and cargo do),
//! never where it arose.

/// Exit codes (also listed in `--help` and the README).
pub mod exit {
    /// Bad command-line usage (clap's own code), or a flag out of range.
    pub const USAGE: u8 = 2;
    /// A scene file is unreadable or invalid.
    pub const SCENE: u8 = 3;
    /// Input frames unreadable, truncated, of mixed sizes, or an empty folder.
    pub const INPUT: u8 = 4;
    /// Output could not be written.
    pub const OUTPUT: u8 = 5;
    /// `verify`: the scene's tolerance was exceeded.
    pub const TOLERANCE: u8 = 6;
    /// `measure`: no window of any sphere gave omega (rows written stay written).
    pub const NO_OMEGA: u8 = 7;
    /// A bug in spinbench (an internal panic), reported in one line.
    pub const INTERNAL: i32 = 70;
}

/// The `--help` text of the exit codes.
pub const EXIT_HELP: &str = "Exit codes: 0 success; 2 usage error or flag out of range; 3 bad scene file; \
4 unreadable input frames (missing, truncated, mixed sizes or bit depths, empty folder); 5 output not writable; \
6 verify tolerance exceeded; 7 measure gave no omega in any window (its rows are written); \
70 internal error (a bug: please report it).";

/// A command's failure: the exit code and, unless the command has already
/// said why (a verdict, a summary), the message to print.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CliError {
    /// The process's exit code (see [`exit`]).
    pub code: u8,
    /// What to print after `error: ` (none: the output already says it).
    pub message: Option<String>,
}

impl CliError {
    /// An error with its message.
    pub fn new(code: u8, message: impl std::fmt::Display) -> CliError {
        CliError {
            code,
            message: Some(message.to_string()),
        }
    }

    /// An exit code whose reason the command's own output gave.
    pub fn quiet(code: u8) -> CliError {
        CliError {
            code,
            message: None,
        }
    }

    /// The reader closed standard output (`spinbench measure ... | head`):
    /// the run ends by its choice, with success and nothing to say; every
    /// line it took was complete.
    pub fn closed() -> CliError {
        CliError::quiet(0)
    }
}

/// `Err(CliError::new(code, message))`, for `return fail(...)`.
pub fn fail<T>(code: u8, message: impl std::fmt::Display) -> Result<T, CliError> {
    Err(CliError::new(code, message))
}

/// [`CliError::new`], for `map_err(|e| error(code, e))`.
pub fn error(code: u8, message: impl std::fmt::Display) -> CliError {
    CliError::new(code, message)
}
