//! Crash safety end to end: a fit killed with SIGKILL (once in Stage I, once in Stage II)
//! and continued with `--resume` ends with the same avatar, bit for bit, as a fit that was
//! never interrupted; the killed runs leave no output folder, and their hidden staging
//! folders are cleaned up by the next run.

mod fit_fixture;

use std::path::Path;
use std::time::{Duration, Instant};

use fit_fixture::Fixture;

/// Starts the fit into `out`, waits until its checkpoint exists and satisfies `ready`,
/// and kills it (SIGKILL).
fn kill_when(f: &Fixture, out: &str, extra: &[&str], ready: impl Fn(&[u8]) -> bool) {
    let checkpoint = f.path(&format!("{out}.checkpoint"));
    let mut child = f.fit_command(out, extra).spawn().unwrap();
    let start = Instant::now();
    loop {
        if std::fs::read(&checkpoint).is_ok_and(|b| ready(&b)) {
            break;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the fit ended ({status}) before it could be killed");
        }
        assert!(start.elapsed() < Duration::from_secs(300), "no checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the fit was not killed");
    assert!(!f.path(out).exists(), "a killed fit left {out} behind");
}

/// The checkpoint's header line names its stage.
fn in_stage2(checkpoint: &[u8]) -> bool {
    let header = format!("{} stage=2\n", smalpets_fit::fit::CHECKPOINT_FORMAT);
    checkpoint.starts_with(header.as_bytes())
}

#[test]
fn killed_fit_resumes_to_the_same_avatar() {
    let f = Fixture::new();
    let whole = f.fit("whole", &["--checkpoint-every", "0"]);

    let every = ["--checkpoint-every", "10"];
    kill_when(&f, "cut", &every, |_| true);
    assert!(
        !f.leftovers().is_empty(),
        "the killed fit's staging folder is expected"
    );
    let resume = ["--checkpoint-every", "10", "--resume"];
    kill_when(&f, "cut", &resume, in_stage2);
    let resumed = f.fit("cut", &resume);

    assert!(
        whole == resumed,
        "the resumed avatar differs from the uninterrupted one"
    );
    assert_eq!(
        f.report("whole")["stages"]["stage2"]["heldout"],
        f.report("cut")["stages"]["stage2"]["heldout"]
    );
    assert!(
        !Path::new(&f.path("cut.checkpoint")).exists(),
        "the finished fit keeps its checkpoint"
    );
    assert!(
        f.leftovers().is_empty(),
        "staging folders of killed fits remain: {:?}",
        f.leftovers()
    );
}
