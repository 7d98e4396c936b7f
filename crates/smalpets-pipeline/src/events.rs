//! What a running pipeline tells its caller, and how the caller stops it.
//!
//! Every front end reads the same events: the CLI draws progress bars or prints JSON
//! lines from them, a batch runner logs them, a viewer forwards them to the browser.
//! Events may come from worker threads (the views are rendered in parallel), so the
//! sink is `Fn + Sync`; a front end that keeps state puts it behind a lock.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

pub use smalpets_fit::fit::Progress;

/// One thing the pipeline reports.
#[derive(Debug, Clone)]
pub enum Event {
    /// A step begins: `photo`, `views`, `fit`, `bake`, `check`, `outputs`.
    Step(&'static str),
    /// Work counted in units within a step (the views rendered so far).
    Tick {
        step: &'static str,
        done: usize,
        total: usize,
    },
    /// The fit's training progress (registration, Stage I, Stage II).
    Train(Progress),
    /// One line worth reading: what a step found.
    Note(String),
    /// One line the user should act on: a poor fit, a missing model.
    Warning(String),
}

/// Where events go.
pub type Events<'a> = &'a (dyn Fn(Event) + Sync);

/// Ignores every event.
pub fn ignore(_: Event) {}

/// A flag the caller raises to stop the pipeline at its next check (between steps and
/// between training iterations); the pipeline then returns [`Cancelled`] and leaves no
/// output folder. Clones share the flag.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the pipeline to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// `Err(Cancelled)` once the flag is raised.
    pub fn check(&self) -> Result<(), Cancelled> {
        if self.is_cancelled() {
            Err(Cancelled)
        } else {
            Ok(())
        }
    }
}

/// The pipeline stopped because it was asked to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cancelled;

impl std::fmt::Display for Cancelled {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("cancelled")
    }
}

impl std::error::Error for Cancelled {}
