//! `smalpets batch` end to end, with the real binary: a manifest of six fits of the
//! built-in dog split over three shards run as parallel processes covers every item
//! exactly once; a shard killed while fitting and run again skips what it finished and
//! completes the rest; a failing item records its error and the batch goes on.

mod fit_fixture;

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant, SystemTime};

use fit_fixture::{FIT, Fixture};

/// The fixture's schedule, with a registration short enough for six fits in a test.
fn options() -> String {
    let mut o: Vec<&str> = FIT
        .chunks(2)
        .filter(|p| p[0] == "--option")
        .map(|p| p[1])
        .collect();
    o.extend([
        "registration.finalists=1",
        "registration.orientations_per_start=1",
        "registration.refine_iters=20",
        "registration.body_fit.pose_iters=10",
        "registration.body_fit.shape_iters=10",
        "registration.body_fit.screen_iters=2",
        "registration.body_fit.fine_size=64",
    ]);
    o.join(";")
}

/// A manifest of `ids` fitting the fixture's views, plus `extra` rows.
fn manifest(f: &Fixture, name: &str, ids: &[&str], extra: &str) {
    let mut text = String::from("id,input,preset,options\n");
    for id in ids {
        text.push_str(&format!("{id},views,fast,{}\n", options()));
    }
    text.push_str(extra);
    std::fs::write(f.path(name), text).unwrap();
}

fn batch(f: &Fixture, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_smalpets"));
    c.arg("batch").args(args).current_dir(f.path(""));
    c
}

/// The JSON lines of a `--json` run: its items' (id, status) and the summary.
fn parsed(o: &Output) -> (Vec<(String, String)>, serde_json::Value) {
    let text = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l:?}: {e}")))
        .collect();
    let summary = lines.last().expect("a summary line").clone();
    assert_eq!(summary["event"], "summary", "{text}");
    let items = summary["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| {
            (
                i["id"].as_str().unwrap().to_string(),
                i["status"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    (items, summary)
}

/// The ids shard `shard` takes, from `--list`.
fn listed(f: &Fixture, m: &str, shard: &str) -> Vec<String> {
    let o = batch(f, &[m, "-o", "unused", "--shard", shard, "--list"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| l.split('\t').next().unwrap().to_string())
        .collect()
}

fn modified(p: &Path) -> SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

const IDS: [&str; 6] = ["dog-1", "dog-2", "dog-3", "dog-4", "dog-5", "dog-6"];

#[test]
fn three_shards_cover_every_item_once_and_a_killed_shard_finishes_what_it_left() {
    let f = Fixture::new();
    manifest(&f, "m.csv", &IDS, "");
    // Three shards at once, as an array job would start them.
    let shards: Vec<_> = (1..=3)
        .map(|k| {
            batch(
                &f,
                &["m.csv", "-o", "out", "--shard", &format!("{k}/3"), "--json"],
            )
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
        })
        .collect();
    let mut done = Vec::new();
    for child in shards {
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (items, summary) = parsed(&o);
        assert_eq!(summary["manifest_items"], 6);
        for (id, status) in items {
            assert_eq!(status, "ok", "{id}");
            done.push(id);
        }
    }
    done.sort();
    assert_eq!(done, IDS, "every item exactly once");
    for id in IDS {
        assert!(f.path("out").join(id).join("avatar.safetensors").is_file());
    }
    let again = batch(&f, &["m.csv", "-o", "out", "--json"])
        .output()
        .unwrap();
    let (items, _) = parsed(&again);
    assert!(items.iter().all(|(_, s)| s == "skipped"), "{items:?}");

    // A shard killed while it fits its second item, then run again.
    let shard = (1..=3)
        .map(|k| format!("{k}/3"))
        .max_by_key(|s| listed(&f, "m.csv", s).len())
        .unwrap();
    let mine = listed(&f, "m.csv", &shard);
    assert!(mine.len() >= 2, "{shard}: {mine:?}");
    let first = f.path("cut").join(&mine[0]).join("avatar.safetensors");
    let mut child = batch(&f, &["m.csv", "-o", "cut", "--shard", &shard, "--json"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !first.is_file() {
        assert!(child.try_wait().unwrap().is_none(), "the shard ended early");
        assert!(
            start.elapsed() < Duration::from_secs(600),
            "no item finished"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !f.path("cut").join(&mine[1]).exists(),
        "the killed item left a folder"
    );
    let finished = modified(&first);
    let o = batch(&f, &["m.csv", "-o", "cut", "--shard", &shard, "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (items, _) = parsed(&o);
    assert_eq!(items[0], (mine[0].clone(), "skipped".to_string()));
    assert!(items[1..].iter().all(|(_, s)| s == "ok"), "{items:?}");
    assert_eq!(modified(&first), finished, "a finished item was redone");
    // Nothing but the items' folders is left: no staging folder, no checkpoint.
    let left: BTreeSet<String> = std::fs::read_dir(f.path("cut"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, mine.iter().cloned().collect::<BTreeSet<_>>());
}

#[test]
fn a_failing_item_records_its_error_and_the_batch_goes_on() {
    let f = Fixture::new();
    manifest(&f, "m.csv", &["good"], "broken,missing.glb,fast,\n");
    for run in 0..2 {
        let o = batch(&f, &["m.csv", "-o", "out"]).output().unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert_eq!(o.status.code(), Some(1), "{stdout}");
        // The table names both; the second run skips the good one and retries the other.
        let good = if run == 0 { "ok" } else { "done" };
        assert!(
            stdout
                .lines()
                .any(|l| l.starts_with("good") && l.contains(good)),
            "{stdout}"
        );
        assert!(
            stdout
                .lines()
                .any(|l| l.starts_with("broken") && l.contains("failed")),
            "{stdout}"
        );
        let error: serde_json::Value =
            serde_json::from_slice(&std::fs::read(f.path("out/broken/error.json")).unwrap())
                .unwrap();
        assert!(
            error["error"].as_str().unwrap().contains("missing.glb"),
            "{error}"
        );
        assert!(f.path("out/good/avatar.safetensors").is_file());
    }
}
