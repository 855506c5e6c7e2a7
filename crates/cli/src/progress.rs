//! Progress bars for loops over files: hidden under `--quiet` or when stderr is not a terminal.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `len` items, or a hidden one.
pub fn bar(len: usize, what: &str, quiet: bool) -> ProgressBar {
    if quiet || len < 2 {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len as u64);
    pb.set_style(
        ProgressStyle::with_template("{msg:>10} [{bar:30}] {pos}/{len} {per_sec} eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// A bar over distance rows with rows/s and ETA, or a hidden one.
pub fn rows_bar(rows: u64, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(rows);
    pb.set_style(
        ProgressStyle::with_template("distances [{bar:30}] {pos}/{len} rows {per_sec} eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb
}

/// The pipeline's progress on one terminal line: the stage's name, and a bar over its steps
/// where it has some (distance rows); hidden under `--quiet`.
pub struct BarControl {
    pb: ProgressBar,
}

impl BarControl {
    /// A line on stderr, or none when `quiet`.
    pub fn new(quiet: bool) -> Self {
        BarControl {
            pb: if quiet {
                ProgressBar::hidden()
            } else {
                ProgressBar::new(0)
            },
        }
    }
}

impl isoscope::Control for BarControl {
    fn stage(&self, name: &str) {
        self.pb
            .set_style(ProgressStyle::with_template("{spinner} {msg}").expect("valid template"));
        self.pb.set_message(name.to_string());
        self.pb.tick();
    }

    fn steps(&self, total: u64) {
        self.pb.set_style(
            ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {per_sec} eta {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        self.pb.set_length(total);
        self.pb.set_position(0);
        self.pb.reset_eta();
    }

    fn advance(&self, done: u64) {
        self.pb.inc(done);
    }
}

impl Drop for BarControl {
    fn drop(&mut self) {
        self.pb.finish_and_clear();
    }
}
