//! Progress bars for loops over files: hidden under `--quiet` or when stderr is not a terminal.

use std::sync::Mutex;
use std::time::Instant;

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

/// A [`isoscope::Control`] passing everything on to another while it clocks each stage, from
/// its start to the next one's (the last one's to [`StageClock::stages`]): the stage timings of
/// an analysis that keeps none of its own.
pub struct StageClock<'a> {
    inner: &'a dyn isoscope::Control,
    starts: Mutex<Vec<(String, Instant)>>,
}

impl<'a> StageClock<'a> {
    /// A clock in front of `inner`.
    pub fn new(inner: &'a dyn isoscope::Control) -> Self {
        StageClock {
            inner,
            starts: Mutex::new(Vec::new()),
        }
    }

    /// The stages so far with their seconds, merged by name in the order they first began,
    /// the last one ending now.
    pub fn stages(&self) -> Vec<(String, f64)> {
        let starts = self.starts.lock().unwrap_or_else(|e| e.into_inner());
        let now = Instant::now();
        let entries = starts
            .iter()
            .enumerate()
            .map(|(i, (name, start))| {
                let end = starts.get(i + 1).map_or(now, |(_, t)| *t);
                (name.clone(), end.duration_since(*start).as_secs_f64())
            })
            .collect();
        isoscope_analysis::Stages { entries }.merged()
    }
}

impl isoscope::Control for StageClock<'_> {
    fn stage(&self, name: &str) {
        self.starts
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push((name.to_string(), Instant::now()));
        self.inner.stage(name);
    }

    fn steps(&self, total: u64) {
        self.inner.steps(total);
    }

    fn advance(&self, done: u64) {
        self.inner.advance(done);
    }

    fn cancelled(&self) -> bool {
        self.inner.cancelled()
    }
}
