//! Small helpers shared by the binaries of the workspace (fit-data, fit-train, fit-eval).

use std::process::ExitCode;

/// Restores the default action of `SIGPIPE` (end the process quietly), as command-line tools
/// do: `fit-complete … | head -1` then stops when `head` has its line instead of panicking in
/// `println!` (Rust ignores `SIGPIPE`, so a write to a closed pipe is an error that `println!`
/// turns into a panic). Call first thing in `main`.
pub fn quiet_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: `signal` with a valid signal number and `SIG_DFL` only changes the disposition;
    // it runs before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// The exit of a binary: success, or the error with its whole context chain on one line.
pub fn exit_code(result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// A progress bar with `template` (indicatif syntax), hidden when `show` is false so quiet
/// runs and tests print nothing.
pub fn progress_bar(len: u64, show: bool, template: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}
