//! Long calls from Python: the work runs on a worker thread with the GIL released while the
//! calling thread watches for Ctrl-C (a pending signal) and reports progress to an optional
//! callback `(stage, done, total)`; a signal or an exception from the callback cancels the work
//! at its next check (the pipeline checks between blocks of distance rows and between stages).

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use isoscope::Control;
use pyo3::prelude::*;

/// How often the calling thread looks at signals and reports progress.
const PERIOD: Duration = Duration::from_millis(50);

/// Progress and cancellation shared between the worker and the calling thread.
#[derive(Default)]
pub struct PyControl {
    stage: Mutex<String>,
    done: AtomicU64,
    total: AtomicU64,
    cancel: AtomicBool,
}

impl Control for PyControl {
    fn stage(&self, name: &str) {
        *self.stage.lock().unwrap_or_else(|p| p.into_inner()) = name.to_string();
        self.done.store(0, Ordering::Relaxed);
        self.total.store(0, Ordering::Relaxed);
    }

    fn steps(&self, total: u64) {
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    fn advance(&self, done: u64) {
        self.done.fetch_add(done, Ordering::Relaxed);
    }

    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// Runs `work` with the GIL released, on `threads` worker threads (None: all cores), watching
/// for signals and reporting to `progress`. Returns the work's result, or the exception that
/// stopped it (then the work's own result, a cancellation, is dropped) (KeyboardInterrupt on Ctrl-C); a panic in the work is re-raised here, where PyO3
/// turns it into an exception.
pub fn run<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    progress: Option<&Py<PyAny>>,
    work: impl FnOnce(&PyControl) -> T + Send,
) -> PyResult<T> {
    let pool = match threads {
        Some(0) => {
            return Err(pyo3::exceptions::PyValueError::new_err(
                "threads=0: at least one thread",
            ));
        }
        Some(t) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?,
        ),
        None => None,
    };
    let control = PyControl::default();
    let progress = progress.map(|p| p.clone_ref(py));
    let mut stopped: Option<PyErr> = None;
    let out = py.detach(|| {
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| match &pool {
                Some(pool) => pool.install(|| work(&control)),
                None => work(&control),
            });
            let mut reported = (String::new(), u64::MAX, u64::MAX);
            while !worker.is_finished() {
                std::thread::sleep(PERIOD);
                if stopped.is_some() {
                    continue;
                }
                let now = (
                    control
                        .stage
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .clone(),
                    control.done.load(Ordering::Relaxed),
                    control.total.load(Ordering::Relaxed),
                );
                let polled = Python::attach(|py| -> PyResult<()> {
                    py.check_signals()?;
                    if let Some(cb) = &progress
                        && now != reported
                    {
                        cb.call1(py, now.clone())?;
                    }
                    Ok(())
                });
                reported = now;
                if let Err(e) = polled {
                    stopped = Some(e);
                    control.cancel.store(true, Ordering::Relaxed);
                }
            }
            match worker.join() {
                Ok(v) => v,
                Err(panic) => std::panic::resume_unwind(panic),
            }
        })
    });
    match stopped {
        Some(e) => Err(e),
        None => Ok(out),
    }
}
