//! Wall-clock time of each stage of an analysis, reported by the CLI at `-v` and in `--json`.

use std::time::Instant;

use crate::control::{Cancelled, Control};

/// Stage names and their seconds, in the order they ran (a stage run twice appears twice).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Stages {
    /// (stage, seconds).
    pub entries: Vec<(String, f64)>,
}

impl Stages {
    /// Runs `f` as stage `name`, recording (and logging at debug level) its wall time.
    pub fn time<T>(&mut self, name: &str, f: impl FnOnce() -> T) -> T {
        let start = Instant::now();
        let out = f();
        let seconds = start.elapsed().as_secs_f64();
        tracing::debug!(stage = name, seconds, "stage");
        self.entries.push((name.to_string(), seconds));
        out
    }

    /// [`Stages::time`] under a [`Control`]: Err without running `f` when the caller has asked to
    /// stop, else `f` reported to it as stage `name` and timed.
    pub fn step<T>(
        &mut self,
        control: &dyn Control,
        name: &str,
        f: impl FnOnce() -> T,
    ) -> Result<T, Cancelled> {
        control.check()?;
        control.stage(name);
        Ok(self.time(name, f))
    }

    /// The seconds of every stage called `name`, added up.
    pub fn total(&self, name: &str) -> f64 {
        self.entries
            .iter()
            .filter(|(n, _)| n == name)
            .map(|(_, s)| s)
            .sum()
    }

    /// The stages merged by name (first appearance order), seconds added up.
    pub fn merged(&self) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64)> = Vec::new();
        for (name, s) in &self.entries {
            match out.iter_mut().find(|(n, _)| n == name) {
                Some(e) => e.1 += s,
                None => out.push((name.clone(), *s)),
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_add_up_by_name_in_order() {
        let mut s = Stages::default();
        assert_eq!(s.time("a", || 1 + 1), 2);
        s.time("b", || ());
        s.time("a", || ());
        let merged = s.merged();
        assert_eq!(
            merged.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
            ["a", "b"]
        );
        assert!((s.total("a") - merged[0].1).abs() < 1e-12);
        assert_eq!(s.total("c"), 0.0);
    }

    #[test]
    fn a_step_reports_its_stage_and_a_cancelled_one_does_not_run() {
        use std::sync::Mutex;
        use std::sync::atomic::{AtomicBool, Ordering};
        struct Log(Mutex<Vec<String>>, AtomicBool);
        impl Control for Log {
            fn stage(&self, name: &str) {
                self.0.lock().unwrap().push(name.into());
            }
            fn cancelled(&self) -> bool {
                self.1.load(Ordering::Relaxed)
            }
        }
        let log = Log(Mutex::new(Vec::new()), AtomicBool::new(false));
        let mut s = Stages::default();
        assert_eq!(s.step(&log, "a", || 3), Ok(3));
        log.1.store(true, Ordering::Relaxed);
        let mut ran = false;
        assert_eq!(s.step(&log, "b", || ran = true), Err(Cancelled));
        assert!(!ran);
        assert_eq!(*log.0.lock().unwrap(), ["a"]);
        assert_eq!(s.entries.len(), 1);
    }
}
