//! The pipeline's events on a terminal: progress bars and lines on stderr, JSON lines on
//! stdout (`--json`), or nothing (`--quiet`). One display for every command that runs
//! the pipeline (`fit`, `views`, `demo`).

use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use smalpets_pipeline::events::Event;

/// Progress bars, JSON lines, or silence.
pub struct Display {
    quiet: bool,
    json: bool,
    /// The bar being drawn and the step or stage it counts.
    bar: Mutex<Option<(&'static str, ProgressBar)>>,
}

impl Display {
    pub fn new(quiet: bool, json: bool) -> Self {
        Self {
            quiet,
            json,
            bar: Mutex::new(None),
        }
    }

    pub fn event(&self, e: Event) {
        if self.quiet {
            return;
        }
        if self.json {
            println!("{}", event_json(&e));
            return;
        }
        let mut bar = self.bar.lock().unwrap_or_else(|p| p.into_inner());
        match e {
            Event::Step(_) => {}
            Event::Tick { step, done, total } => {
                let b = current(
                    &mut bar,
                    step,
                    total,
                    "{prefix:>8} [{bar:30}] {pos}/{len} (ETA {eta})",
                );
                b.set_position(done as u64);
                if done >= total {
                    b.finish_and_clear();
                }
            }
            Event::Train(p) => {
                let b = current(
                    &mut bar,
                    p.stage,
                    p.total,
                    "{prefix:>8} [{bar:30}] {pos}/{len} {msg} (ETA {eta})",
                );
                b.set_position(p.iter as u64);
                let mut msg = format!("loss {:.4}, {} Gaussians", p.loss, p.gaussians);
                if let Some(psnr) = p.heldout_psnr {
                    msg.push_str(&format!(", held-out PSNR {psnr:.2} dB"));
                    b.set_message(msg);
                    b.finish();
                    return;
                }
                b.set_message(msg);
            }
            Event::Note(text) => print_line(bar.as_ref(), &text),
            Event::Warning(text) => print_line(bar.as_ref(), &format!("warning: {text}")),
        }
    }

    /// Ends the bar in progress.
    pub fn finish(&self) {
        let mut bar = self.bar.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, b)) = bar.take()
            && !b.is_finished()
        {
            b.finish();
        }
    }
}

/// The bar for `key`, a new one (the old one ended) when the key changed.
fn current<'a>(
    bar: &'a mut Option<(&'static str, ProgressBar)>,
    key: &'static str,
    total: usize,
    template: &str,
) -> &'a ProgressBar {
    if bar.as_ref().is_none_or(|(k, _)| *k != key) {
        if let Some((_, old)) = bar.take()
            && !old.is_finished()
        {
            old.finish();
        }
        let b = ProgressBar::new(total as u64).with_style(
            ProgressStyle::with_template(template)
                .expect("valid template")
                .progress_chars("=> "),
        );
        b.set_prefix(key);
        *bar = Some((key, b));
    }
    &bar.as_ref().expect("just set").1
}

/// A line above the bar, or on stderr when no bar is drawn.
fn print_line(bar: Option<&(&'static str, ProgressBar)>, text: &str) {
    match bar {
        Some((_, b)) if !b.is_hidden() && !b.is_finished() => b.println(text),
        _ => eprintln!("{text}"),
    }
}

/// One event as a JSON line: `event` names its kind.
pub fn event_json(e: &Event) -> serde_json::Value {
    match e {
        Event::Step(step) => json!({"event": "step", "step": step}),
        Event::Tick { step, done, total } => {
            json!({"event": "tick", "step": step, "done": done, "total": total})
        }
        Event::Train(p) => json!({
            "event": "train", "stage": p.stage, "iter": p.iter, "total": p.total,
            "loss": p.loss, "gaussians": p.gaussians, "heldout_psnr": p.heldout_psnr,
        }),
        Event::Note(text) => json!({"event": "note", "text": text}),
        Event::Warning(text) => json!({"event": "warning", "text": text}),
    }
}
