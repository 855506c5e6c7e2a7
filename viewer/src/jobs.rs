//! Background jobs: long computations (distance matrices, spectra, maps) run on a thread of
//! their own, report progress, can be cancelled, and send their results back piece by piece so
//! the UI never waits on them.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use crate::compute::Outcome;

/// Shared between a job and the UI: what it is doing, how far it is, whether to stop.
#[derive(Debug, Default)]
pub struct Progress {
    stage: Mutex<String>,
    done: AtomicU64,
    total: AtomicU64,
    cancel: AtomicBool,
}

/// The job was cancelled.
#[derive(Debug, thiserror::Error)]
#[error("cancelled")]
pub struct Cancelled;

impl Progress {
    /// Starts a stage of `total` steps.
    pub fn stage(&self, name: impl Into<String>, total: u64) {
        *self.stage.lock().unwrap_or_else(|p| p.into_inner()) = name.into();
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    /// Counts `k` steps done.
    pub fn advance(&self, k: u64) {
        self.done.fetch_add(k, Ordering::Relaxed);
    }

    /// Err when the UI asked the job to stop (checked between steps).
    pub fn check(&self) -> Result<(), Cancelled> {
        if self.cancel.load(Ordering::Relaxed) {
            Err(Cancelled)
        } else {
            Ok(())
        }
    }

    /// Asks the job to stop at its next check (what a job's Cancel does).
    pub fn request_cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// The stage name and the fraction done (None when the stage has no step count).
    pub fn snapshot(&self) -> (String, Option<f32>) {
        let total = self.total.load(Ordering::Relaxed);
        let done = self.done.load(Ordering::Relaxed);
        let name = self.stage.lock().unwrap_or_else(|p| p.into_inner()).clone();
        (
            name,
            (total > 0).then(|| (done as f32 / total as f32).min(1.0)),
        )
    }
}

/// The analyses report their stages to the job's progress and stop when it is cancelled.
impl isoscope_analysis::Control for Progress {
    fn stage(&self, name: &str) {
        Progress::stage(self, name, 0);
    }

    fn steps(&self, total: u64) {
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    fn advance(&self, done: u64) {
        Progress::advance(self, done);
    }

    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// A running job.
pub struct Job {
    /// What it computes, for the status bar.
    pub label: String,
    /// Its progress.
    pub progress: Arc<Progress>,
    /// When it started.
    pub started: Instant,
    results: Receiver<Outcome>,
    finished: bool,
}

impl Job {
    /// Runs `work` on a new thread; it sends results through the sender as they are ready and
    /// returns an error message on failure. `repaint` is called after each result.
    pub fn spawn(
        label: impl Into<String>,
        repaint: impl Fn() + Send + 'static,
        work: impl FnOnce(&Progress, &Sender<Outcome>) -> anyhow::Result<()> + Send + 'static,
    ) -> Job {
        let progress = Arc::new(Progress::default());
        let (tx, rx) = channel();
        let p = progress.clone();
        std::thread::spawn(move || {
            let out = work(&p, &tx);
            let last = match out {
                Ok(()) => None,
                Err(e) if e.is::<Cancelled>() => Some(Outcome::Cancelled),
                Err(e) => Some(Outcome::Failed(format!("{e:#}"))),
            };
            if let Some(o) = last {
                let _ = tx.send(o);
            }
            drop(tx);
            repaint();
        });
        Job {
            label: label.into(),
            progress,
            started: Instant::now(),
            results: rx,
            finished: false,
        }
    }

    /// Results sent since the last call; `finished()` turns true once the thread is done.
    pub fn poll(&mut self) -> Vec<Outcome> {
        let mut out = Vec::new();
        loop {
            match self.results.try_recv() {
                Ok(o) => out.push(o),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.finished = true;
                    break;
                }
            }
        }
        out
    }

    /// Whether the job's thread has ended (all results received).
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Asks the job to stop at its next check.
    pub fn cancel(&self) {
        self.progress.cancel.store(true, Ordering::Relaxed);
    }

    /// Waits until the job ends and returns everything it sent (for tests and batch use).
    pub fn wait(&mut self) -> Vec<Outcome> {
        let mut out = Vec::new();
        while let Ok(o) = self.results.recv() {
            out.push(o);
        }
        self.finished = true;
        out
    }
}
