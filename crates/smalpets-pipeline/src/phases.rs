//! Where a fit's wall time goes: every step the pipeline announces is timed from its
//! announcement to the next one's, and report.json's `seconds` holds them, the fit
//! step split into its registration, its two stages and the rest (held-out
//! evaluations, drawing the body onto the Gaussians, recolouring the unseen ones).
//! A speed-up is looked for where the time is, not where it is assumed to be.

use std::time::Instant;

use serde_json::{Map, Value, json};

use crate::events::{Event, Events};

/// The steps' wall times, in the order they ran.
pub(crate) struct PhaseClock {
    started: Instant,
    current: Option<(&'static str, Instant)>,
    done: Vec<(&'static str, f64)>,
}

impl PhaseClock {
    pub(crate) fn new() -> Self {
        PhaseClock {
            started: Instant::now(),
            current: None,
            done: Vec::new(),
        }
    }

    /// Ends the running step, starts `name` and tells `on` so.
    pub(crate) fn step(&mut self, name: &'static str, on: Events) {
        self.close();
        self.current = Some((name, Instant::now()));
        on(Event::Step(name));
    }

    fn close(&mut self) {
        if let Some((name, t)) = self.current.take() {
            self.done.push((name, t.elapsed().as_secs_f64()));
        }
    }

    /// Seconds per step, with `fit` replaced by `inside` (its parts, in seconds) and
    /// `fit_other` (what they leave of it), and the `total` since the clock started.
    pub(crate) fn finish(mut self, inside: &[(&str, f64)]) -> Value {
        self.close();
        let mut out = Map::new();
        for (name, s) in self.done {
            if name == "fit" {
                let parts: f64 = inside.iter().map(|p| p.1).sum();
                for &(part, t) in inside {
                    out.insert(part.into(), json!(t));
                }
                out.insert("fit_other".into(), json!((s - parts).max(0.0)));
            } else {
                out.insert(name.into(), json!(s));
            }
        }
        out.insert("total".into(), json!(self.started.elapsed().as_secs_f64()));
        Value::Object(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_step_is_split_into_its_parts_and_the_rest() {
        let mut clock = PhaseClock::new();
        let seen = std::sync::Mutex::new(Vec::new());
        let on = |e: Event| {
            if let Event::Step(s) = e {
                seen.lock().unwrap().push(s);
            }
        };
        clock.step("views", &on);
        clock.step("fit", &on);
        std::thread::sleep(std::time::Duration::from_millis(30));
        clock.step("outputs", &on);
        let s = clock.finish(&[("stage1", 0.01), ("stage2", 0.005)]);
        assert_eq!(*seen.lock().unwrap(), ["views", "fit", "outputs"]);
        let mut keys: Vec<&str> = s.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            ["fit_other", "outputs", "stage1", "stage2", "total", "views"]
        );
        let other = s["fit_other"].as_f64().unwrap();
        assert!(other >= 0.015, "fit_other {other}");
        let sum: f64 = ["views", "stage1", "stage2", "fit_other", "outputs"]
            .iter()
            .map(|k| s[*k].as_f64().unwrap())
            .sum();
        assert!(sum <= s["total"].as_f64().unwrap() + 1e-9);
    }
}
