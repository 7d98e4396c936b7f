//! End to end: the same inputs, options and seed give a bit-identical avatar file; another
//! seed gives another avatar. The first fit's report also bounds the memory a small fit
//! takes (its peak RSS, read by the fit itself from /proc/self/status).

mod fit_fixture;

use std::sync::OnceLock;

use fit_fixture::Fixture;

/// The fixture and its first fit (seed 0), shared by the tests below.
fn first() -> &'static (Fixture, Vec<u8>) {
    static FIRST: OnceLock<(Fixture, Vec<u8>)> = OnceLock::new();
    FIRST.get_or_init(|| {
        let f = Fixture::new();
        let avatar = f.fit("a", &["--seed", "0"]);
        (f, avatar)
    })
}

#[test]
fn same_seed_same_avatar_other_seed_other_avatar() {
    let (f, a) = first();
    let again = f.fit("again", &["--seed", "0"]);
    assert!(a == &again, "two fits with seed 0 differ");
    let other = f.fit("other", &["--seed", "1"]);
    assert!(a != &other, "seeds 0 and 1 gave the same avatar");
    assert!(f.leftovers().is_empty(), "finished fits left temporaries");
    assert_eq!(
        f.report("a")["stages"]["stage2"]["heldout"],
        f.report("again")["stages"]["stage2"]["heldout"]
    );
}

/// The bound: this fit peaked at 38 MB (test profile, 2 threads, load ~15; `/usr/bin/time`
/// agrees). Four times that leaves room for allocators and machines with many threads
/// (per-thread rasterizer buffers) while catching a leak or a cache that grows with the
/// iterations.
const PEAK_RSS_BOUND_MB: f64 = 150.0;

#[test]
fn small_fit_peak_rss_is_bounded() {
    let (f, _) = first();
    let rss = f.report("a")["peak_rss_mb"].as_f64().unwrap();
    if !std::path::Path::new("/proc/self/status").exists() {
        // The fit reads its peak from /proc: Linux has it, so there its absence fails.
        if cfg!(target_os = "linux") {
            panic!("/proc/self/status is missing on Linux");
        }
        eprintln!("skipped the memory bound: no /proc/self/status to read the peak from");
        return;
    }
    assert!(rss > 0.0, "no peak RSS recorded");
    assert!(
        rss < PEAK_RSS_BOUND_MB,
        "the fit peaked at {rss:.0} MB (bound {PEAK_RSS_BOUND_MB} MB)"
    );
}
