//! `smalpets batch MANIFEST -o OUT/ [--shard I/N] [--jobs K]`: many fits, each item of
//! the manifest into `OUT/<id>/`, as a scheduler's array task would run them.
//!
//! An item's folder appears only when its fit is complete (the fit stages it under a
//! temporary name), so a complete folder is never redone: a re-run, after a crash or a
//! kill too, skips what is done, resumes a fit that left a checkpoint, and starts the
//! rest. A failed item leaves `OUT/<id>/error.json` (its error in one sentence) and the
//! batch goes on; the next run tries it again. The exit code is 0 when every item of
//! the shard is done, 1 when some failed, 2 when the manifest or the flags are wrong.

mod manifest;
mod shard;

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, mpsc};
use std::time::Instant;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use smalpets_core::atomic::{StagedDir, write_atomic};

use manifest::{Input, Item};
use smalpets_pipeline::events::{self, Cancel};
use smalpets_pipeline::photo::PhotoInput;
use smalpets_pipeline::{CHECKPOINT_EVERY, FitInput, FitRequest, checkpoint_path, fit_avatar};

use super::body_model::SmalArg;
pub use shard::Shard;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The items: a CSV file with a header row, or JSONL (`.jsonl`), with the columns
    /// `id,input` and optionally `family,preset,seed,mask,rect,options` (as `fit`'s
    /// flags; `options` holds `--option` overrides, `;`-separated in CSV). Relative
    /// paths are read from the manifest's folder.
    pub manifest: PathBuf,
    /// Output folder: each item goes to OUT/ID/.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Take shard I of N (1-based) of the manifest's items, chosen by a fixed hash of
    /// their ids. Default: from SLURM_ARRAY_TASK_ID (of SLURM_ARRAY_TASK_COUNT) or
    /// JOB_COMPLETION_INDEX (of --shard-count), else the whole manifest.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
    /// The number of shards, for an index from the environment (a Kubernetes Indexed
    /// Job's completions; a Slurm array's own count otherwise).
    #[arg(long, value_name = "N", env = "SMALPETS_SHARD_COUNT")]
    pub shard_count: Option<u64>,
    /// Items fitted at once; the threads (--threads, default one per core) are shared
    /// among them.
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub jobs: usize,
    /// List this shard's items and whether each is done, failed or to do; fit nothing.
    #[arg(long)]
    pub list: bool,
    /// Print JSON lines on stdout (one per item as it ends, then the summary) instead
    /// of the progress bar and the table.
    #[arg(long)]
    pub json: bool,
}

/// Some items failed (their `error.json` says why): the batch ends with exit code 1.
#[derive(Debug)]
pub struct ItemsFailed(pub usize);

impl std::fmt::Display for ItemsFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} item(s) failed; their error.json says why, and a re-run tries them again",
            self.0
        )
    }
}

impl std::error::Error for ItemsFailed {}

/// How an item stands, or ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
enum Status {
    /// Complete from an earlier run.
    Skipped,
    Ok,
    Failed,
    /// Not complete; failed in an earlier run.
    FailedBefore,
    ToDo,
}

/// What one item ended with.
struct Outcome {
    id: String,
    status: Status,
    seconds: f64,
    error: Option<String>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.jobs == 0 {
        anyhow::bail!("--jobs 0: give at least 1");
    }
    let items = manifest::read(&a.manifest)?;
    let shard = Shard::resolve(a.shard, a.shard_count, |k| std::env::var(k).ok())?;
    let total = items.len();
    let mine: Vec<Item> = items.into_iter().filter(|i| shard.owns(&i.id)).collect();
    if a.list {
        for item in &mine {
            let status = status_of(&a.output, &item.id);
            println!("{}\t{}\t{}", item.id, name(status), describe(&item.input));
        }
        return Ok(());
    }
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("{}: cannot create the folder", a.output.display()))?;
    smalpets_core::atomic::check_writable(a.output.join("probe"))?;
    let start = Instant::now();
    let mut outcomes = Vec::with_capacity(mine.len());
    let mut queue = VecDeque::new();
    for item in mine {
        if status_of(&a.output, &item.id) == Status::Skipped {
            outcomes.push(Outcome {
                id: item.id,
                status: Status::Skipped,
                seconds: 0.0,
                error: None,
            });
        } else {
            queue.push_back(item);
        }
    }
    let bar = (!a.json).then(|| {
        let bar = ProgressBar::new(queue.len() as u64).with_style(
            ProgressStyle::with_template("{prefix:>8} [{bar:30}] {pos}/{len} items (ETA {eta})")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix("batch");
        bar
    });
    let jobs = a.jobs.min(queue.len()).max(1);
    let threads = (rayon::current_num_threads() / jobs).max(1);
    let queue = Mutex::new(queue);
    let (tx, rx) = mpsc::channel::<Outcome>();
    std::thread::scope(|s| -> anyhow::Result<()> {
        for _ in 0..jobs {
            let (tx, queue, out) = (tx.clone(), &queue, &a.output);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .context("cannot start the batch's worker threads")?;
            s.spawn(move || {
                loop {
                    let next = queue.lock().unwrap_or_else(|e| e.into_inner()).pop_front();
                    let Some(item) = next else { break };
                    let outcome = pool.install(|| fit_item(&item, out));
                    if tx.send(outcome).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for o in rx {
            report_item(&o, a.json, bar.as_ref());
            outcomes.push(o);
        }
        Ok(())
    })?;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let count = |s: Status| outcomes.iter().filter(|o| o.status == s).count();
    let (ok, failed, skipped) = (
        count(Status::Ok),
        count(Status::Failed),
        count(Status::Skipped),
    );
    let seconds = start.elapsed().as_secs_f64();
    if a.json {
        println!(
            "{}",
            json!({
                "event": "summary", "shard": shard.to_string(), "manifest_items": total,
                "shard_items": outcomes.len(), "ok": ok, "failed": failed, "skipped": skipped,
                "seconds": seconds,
                "items": outcomes.iter().map(|o| json!({
                    "id": o.id, "status": o.status, "seconds": o.seconds, "error": o.error,
                })).collect::<Vec<_>>(),
            })
        );
    } else {
        print_table(&outcomes);
        println!(
            "shard {shard} ({} of the manifest's {total} items): {ok} ok, {failed} failed, {skipped} skipped, {seconds:.1} s",
            outcomes.len()
        );
    }
    if failed > 0 {
        return Err(ItemsFailed(failed).into());
    }
    Ok(())
}

/// Where `id` stands in `out`: complete (its avatar and report written), failed in an
/// earlier run (only `error.json`), or to do.
fn status_of(out: &Path, id: &str) -> Status {
    let dir = out.join(id);
    if dir.join("avatar.safetensors").is_file() && dir.join("report.json").is_file() {
        Status::Skipped
    } else if dir.join("error.json").is_file() {
        Status::FailedBefore
    } else {
        Status::ToDo
    }
}

fn name(s: Status) -> &'static str {
    match s {
        Status::Skipped => "done",
        Status::Ok => "ok",
        Status::Failed => "failed",
        Status::FailedBefore => "failed-before",
        Status::ToDo => "to-do",
    }
}

fn describe(input: &Input) -> String {
    match input {
        Input::Asset(p) => format!("asset {}", p.display()),
        Input::Views(p) => format!("views {}", p.display()),
        Input::Photo(p) => format!("photo {}", p.display()),
    }
}

/// Fits `item` into `out/<id>/`, in the calling thread's rayon pool; a failure (an
/// error, or a panic) is written to `out/<id>/error.json` instead.
fn fit_item(item: &Item, out: &Path) -> Outcome {
    let start = Instant::now();
    let dest = out.join(&item.id);
    let result = (|| -> anyhow::Result<()> {
        // What an earlier failure left: nothing of a fit, only its error.
        if dest.exists() {
            std::fs::remove_dir_all(&dest).with_context(|| {
                format!(
                    "{}: cannot clear the earlier failed attempt",
                    dest.display()
                )
            })?;
        }
        let checkpoint = checkpoint_path(&dest);
        let resume = checkpoint.is_file();
        let first = run_fit(item, &dest, resume);
        match first {
            // A checkpoint that does not fit this item (another version, other options)
            // is dropped and the fit starts over.
            Err(_) if resume => {
                std::fs::remove_file(&checkpoint).with_context(|| {
                    format!(
                        "{}: cannot remove the stale checkpoint",
                        checkpoint.display()
                    )
                })?;
                run_fit(item, &dest, false)
            }
            r => r,
        }
    })();
    let seconds = start.elapsed().as_secs_f64();
    match result {
        Ok(()) => Outcome {
            id: item.id.clone(),
            status: Status::Ok,
            seconds,
            error: None,
        },
        Err(e) => {
            let error = format!("{e:#}");
            let record = json!({
                "id": item.id, "input": describe(&item.input), "error": error, "seconds": seconds,
            });
            let written = StagedDir::new(&dest).and_then(|staged| {
                write_atomic(
                    staged.path().join("error.json"),
                    serde_json::to_string_pretty(&record)
                        .expect("a record serialises")
                        .as_bytes(),
                )?;
                staged.commit().map(|_| ())
            });
            let error = match written {
                Ok(()) => error,
                Err(w) => format!("{error} (and its error.json could not be written: {w})"),
            };
            Outcome {
                id: item.id.clone(),
                status: Status::Failed,
                seconds,
                error: Some(error),
            }
        }
    }
}

/// The pipeline's fit of `item` into `dest`; a panic becomes an error.
fn run_fit(item: &Item, dest: &Path, resume: bool) -> anyhow::Result<()> {
    let input = match &item.input {
        Input::Asset(p) => FitInput::Asset(p.clone()),
        Input::Views(p) => FitInput::Views(p.clone()),
        Input::Photo(p) => FitInput::Photo(PhotoInput {
            image: p.clone(),
            mask: item.mask.clone(),
            rect: item.rect,
            ..Default::default()
        }),
    };
    let preset = item.preset.unwrap_or(super::fit::PresetArg::Default);
    let request = FitRequest {
        input,
        family: item.family.clone().unwrap_or_else(|| "dog".into()),
        options: super::fit::resolve_options(preset.into(), item.seed.unwrap_or(0), &item.options)?,
        output: dest.to_path_buf(),
        checkpoint_every: CHECKPOINT_EVERY,
        resume,
        model_source: SmalArg::default().describe(),
    };
    let model = SmalArg::default().load()?;
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        fit_avatar(&model, &request, &events::ignore, &Cancel::new())
    }))
    .unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| panic.downcast_ref::<&str>().copied())
            .unwrap_or("unknown");
        Err(anyhow::anyhow!(
            "internal error (a bug; please report it): {what}"
        ))
    })
    .map(|_| ())
}

/// One line per finished item: JSON, or above the progress bar.
fn report_item(o: &Outcome, json: bool, bar: Option<&ProgressBar>) {
    if json {
        println!(
            "{}",
            json!({"event": "item", "id": o.id, "status": o.status, "seconds": o.seconds, "error": o.error})
        );
        return;
    }
    let line = match &o.error {
        None => format!("{}: ok, {:.1} s", o.id, o.seconds),
        Some(e) => format!("{}: FAILED after {:.1} s: {e}", o.id, o.seconds),
    };
    match bar {
        // A hidden bar (stderr is a log file, not a terminal) prints nothing.
        Some(b) if !b.is_hidden() => {
            b.println(line);
            b.inc(1);
        }
        _ => eprintln!("{line}"),
    }
}

/// The summary table: id, status, seconds, error.
fn print_table(outcomes: &[Outcome]) {
    let width = outcomes
        .iter()
        .map(|o| o.id.len())
        .max()
        .unwrap_or(2)
        .max(2);
    println!("{:<width$}  {:<8}  {:>8}  note", "id", "status", "seconds");
    for o in outcomes {
        let seconds = match o.status {
            Status::Skipped => "-".to_string(),
            _ => format!("{:.1}", o.seconds),
        };
        let note = match (&o.error, o.status) {
            (Some(e), _) => e.clone(),
            (None, Status::Skipped) => "complete from an earlier run".into(),
            _ => String::new(),
        };
        println!(
            "{:<width$}  {:<8}  {seconds:>8}  {note}",
            o.id,
            name(o.status)
        );
    }
}
