//! Which items of a manifest one process takes, so that the schedulers people already run
//! (a Slurm job array, a Kubernetes Indexed Job, a loop over `--shard i/n`) split a batch
//! without a coordinator: shard `i` of `n` (1-based, as `cargo nextest --partition`
//! counts) takes the items whose id hashes to it. The hash is FNV-1a of the id's bytes,
//! fixed here and not the standard library's (which may change between releases), so
//! every process and every version agrees, and adding items to a manifest never moves an
//! item that was already there.

use anyhow::{Context, bail};

/// Shard `index` of `count` (1 ≤ index ≤ count).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// `I/N`, e.g. `2/3`.
    fn from_str(s: &str) -> Result<Self, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}` is not I/N (e.g. 2/3)"))?;
        let num = |t: &str| {
            t.trim()
                .parse::<u64>()
                .map_err(|_| format!("`{s}` is not I/N (e.g. 2/3)"))
        };
        Shard::new(num(i)?, num(n)?).map_err(|e| e.to_string())
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The whole batch.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    pub fn new(index: u64, count: u64) -> anyhow::Result<Self> {
        if count == 0 || index == 0 || index > count {
            bail!("shard {index}/{count} does not exist (want 1 ≤ I ≤ N)");
        }
        Ok(Self { index, count })
    }

    /// Whether this shard takes the item `id`.
    pub fn owns(&self, id: &str) -> bool {
        fnv1a(id.as_bytes()) % self.count + 1 == self.index
    }

    /// The shard given by `--shard`, else by the scheduler's environment (`var` reads
    /// it): a Slurm array task (`SLURM_ARRAY_TASK_ID` from `SLURM_ARRAY_TASK_MIN`, of
    /// `SLURM_ARRAY_TASK_COUNT`), or a Kubernetes Indexed Job's `JOB_COMPLETION_INDEX`
    /// (0-based) of `--shard-count` (or `SMALPETS_SHARD_COUNT`) shards; else the whole
    /// batch.
    pub fn resolve(
        given: Option<Shard>,
        count: Option<u64>,
        var: impl Fn(&str) -> Option<String>,
    ) -> anyhow::Result<Shard> {
        if let Some(s) = given {
            return Ok(s);
        }
        let number = |name: &str| -> anyhow::Result<Option<u64>> {
            match var(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .with_context(|| format!("{name}={v:?} is not a whole number")),
            }
        };
        if let Some(task) = number("SLURM_ARRAY_TASK_ID")? {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let Some(n) = count.or(number("SLURM_ARRAY_TASK_COUNT")?) else {
                bail!(
                    "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not; give --shard-count N"
                );
            };
            if task < min {
                bail!("SLURM_ARRAY_TASK_ID {task} is below SLURM_ARRAY_TASK_MIN {min}");
            }
            return Shard::new(task - min + 1, n)
                .context("the Slurm array's task does not name a shard (use a contiguous array, e.g. --array=0-N)");
        }
        if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            let Some(n) = count.or(number("SMALPETS_SHARD_COUNT")?) else {
                bail!(
                    "JOB_COMPLETION_INDEX is set but not the number of shards; give --shard-count N (the Job's completions) or SMALPETS_SHARD_COUNT"
                );
            };
            return Shard::new(index + 1, n);
        }
        match count {
            Some(n) if n != 1 => bail!(
                "--shard-count {n} needs a shard index: --shard I/{n}, or a Slurm or Kubernetes index in the environment"
            ),
            _ => Ok(Shard::ALL),
        }
    }
}

/// 64-bit FNV-1a.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_has_exactly_one_shard_and_keeps_it_as_items_are_added() {
        let ids: Vec<String> = (0..300).map(|i| format!("pet-{i}")).collect();
        for n in [1, 2, 3, 7] {
            let mut sizes = vec![0usize; n as usize];
            for id in &ids {
                let owners: Vec<u64> = (1..=n)
                    .filter(|&i| Shard::new(i, n).unwrap().owns(id))
                    .collect();
                assert_eq!(owners.len(), 1, "{id} of {n} shards: {owners:?}");
                sizes[owners[0] as usize - 1] += 1;
            }
            // Balanced within a few items' noise.
            let mean = ids.len() / n as usize;
            assert!(
                sizes.iter().all(|&s| s.abs_diff(mean) < mean / 3 + 3),
                "{sizes:?}"
            );
        }
        // The hash is fixed: these values are part of the format (a manifest split by
        // one version is split the same by the next).
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn shards_come_from_flags_or_the_schedulers_environment() {
        let env = smalpets_core::testdata::fake_env;
        let s = |i, n| Shard::new(i, n).unwrap();
        assert_eq!("2/3".parse::<Shard>().unwrap(), s(2, 3));
        assert!("0/3".parse::<Shard>().is_err());
        assert!("4/3".parse::<Shard>().is_err());
        assert!("two".parse::<Shard>().is_err());
        assert_eq!(Shard::resolve(None, None, env(&[])).unwrap(), Shard::ALL);
        assert_eq!(
            Shard::resolve(Some(s(1, 2)), None, env(&[("JOB_COMPLETION_INDEX", "3")])).unwrap(),
            s(1, 2)
        );
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]);
        assert_eq!(Shard::resolve(None, None, slurm).unwrap(), s(2, 3));
        let slurm0 = env(&[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(Shard::resolve(None, None, slurm0).unwrap(), s(1, 4));
        let k8s = env(&[("JOB_COMPLETION_INDEX", "2")]);
        assert_eq!(Shard::resolve(None, Some(3), k8s).unwrap(), s(3, 3));
        let k8s_env = env(&[("JOB_COMPLETION_INDEX", "0"), ("SMALPETS_SHARD_COUNT", "2")]);
        assert_eq!(Shard::resolve(None, None, k8s_env).unwrap(), s(1, 2));
        for bad in [
            Shard::resolve(None, None, env(&[("JOB_COMPLETION_INDEX", "2")])),
            Shard::resolve(None, Some(2), env(&[("JOB_COMPLETION_INDEX", "2")])),
            Shard::resolve(None, None, env(&[("SLURM_ARRAY_TASK_ID", "x")])),
            Shard::resolve(None, Some(3), env(&[])),
        ] {
            assert!(bad.is_err());
        }
    }
}
