//! Small helpers shared by the binaries of the workspace (fit-data, fit-train, fit-eval).

use std::process::ExitCode;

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
