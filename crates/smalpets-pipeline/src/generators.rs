//! The generative models users run themselves (TripoSG, TRELLIS, SAM 3D for image-to-3D;
//! Qwen-Image-Edit for image edits; FramePack + ActionMesh for video to meshes), plugged in
//! as commands: a TOML config names a command per generator, its arguments a list with
//! placeholders, and the pipeline runs it, waits for it (with a timeout), shows its last
//! words when it fails and checks what it wrote before using it.
//!
//! ```toml
//! image_to_3d = ["python", "run_triposg.py", "--image", "{input}", "--out", "{output}"]
//! image_edit = ["python", "edit.py", "{input}", "{prompt}", "{output}"]
//!
//! [video_to_meshes]          # the long form: a timeout and the output's extension
//! command = ["python", "actionmesh.py", "{video}", "{mesh}", "{outdir}"]
//! timeout_s = 7200
//! ```
//!
//! The command is run directly, never through a shell: a placeholder is replaced inside
//! its own argument, so a file name or a prompt with spaces, quotes, `;` or `$(...)` reaches
//! the program as one argument and is never interpreted. The config is `--config FILE`,
//! else `SMALPETS_CONFIG`, else `generators.toml` in the user's config folder
//! (`$XDG_CONFIG_HOME/smalpets/`, or `~/.config/smalpets/`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};

use crate::events::{Cancel, Cancelled, Event, Events};

/// The placeholders a command may use.
pub const PLACEHOLDERS: [&str; 6] = ["input", "output", "prompt", "video", "mesh", "outdir"];

/// A generator's timeout unless its config gives one: an hour, as an image-to-3D model on
/// a consumer GPU may take minutes and a video model much longer.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(3600);

/// One configured generator.
#[derive(Debug, Clone, PartialEq)]
pub struct Generator {
    pub name: String,
    /// The program and its arguments, with placeholders.
    pub command: Vec<String>,
    pub timeout: Duration,
    /// The extension of the file `{output}` names (without the dot), when the config sets
    /// one: the format the program writes.
    pub ext: Option<String>,
}

/// The generators of one config file.
#[derive(Debug, Clone, Default)]
pub struct Generators {
    /// The config file they came from (none: no file was found).
    pub source: Option<PathBuf>,
    pub generators: BTreeMap<String, Generator>,
}

#[derive(serde::Deserialize)]
#[serde(untagged)]
enum Entry {
    Short(Vec<String>),
    Long(LongEntry),
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct LongEntry {
    command: Vec<String>,
    #[serde(default)]
    timeout_s: Option<f64>,
    #[serde(default)]
    ext: Option<String>,
}

/// Where the config is looked for without `--config`; `var` reads the environment.
pub fn default_config(var: impl Fn(&str) -> Option<String>) -> Option<PathBuf> {
    if let Some(p) = var("SMALPETS_CONFIG").filter(|p| !p.is_empty()) {
        return Some(PathBuf::from(p));
    }
    let base = var("XDG_CONFIG_HOME")
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .or_else(|| var("HOME").map(|h| Path::new(&h).join(".config")))?;
    Some(base.join("smalpets").join("generators.toml"))
}

impl Generators {
    /// Reads `config`, else the default config when it exists (none: no generators).
    pub fn load(config: Option<&Path>) -> anyhow::Result<Self> {
        let path = match config {
            Some(p) => p.to_path_buf(),
            None => match default_config(|k| std::env::var(k).ok()) {
                Some(p) if p.is_file() => p,
                _ => return Ok(Self::default()),
            },
        };
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("{}: cannot read the generators config", path.display()))?;
        Self::parse(&text, &path)
    }

    /// Parses a config's text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> anyhow::Result<Self> {
        let bad = |problem: String| anyhow::anyhow!("{}: {problem}", path.display());
        let table: BTreeMap<String, Entry> =
            toml::from_str(text).map_err(|e| bad(e.message().to_string()))?;
        let mut generators = BTreeMap::new();
        for (name, entry) in table {
            let (command, timeout_s, ext) = match entry {
                Entry::Short(c) => (c, None, None),
                Entry::Long(l) => (l.command, l.timeout_s, l.ext),
            };
            if command.first().is_none_or(|p| p.trim().is_empty()) {
                return Err(bad(format!("generator `{name}` has an empty command")));
            }
            for arg in &command {
                for p in placeholders_in(arg) {
                    if !PLACEHOLDERS.contains(&p) {
                        return Err(bad(format!(
                            "generator `{name}`: unknown placeholder {{{p}}} (known: {})",
                            PLACEHOLDERS.map(|p| format!("{{{p}}}")).join(", ")
                        )));
                    }
                }
            }
            let timeout = match timeout_s {
                None => DEFAULT_TIMEOUT,
                Some(s) if s.is_finite() && s > 0.0 => Duration::from_secs_f64(s),
                Some(s) => {
                    return Err(bad(format!(
                        "generator `{name}`: timeout_s {s} is not a positive number of seconds"
                    )));
                }
            };
            if let Some(e) = &ext
                && (e.is_empty() || !e.chars().all(|c| c.is_ascii_alphanumeric()))
            {
                return Err(bad(format!(
                    "generator `{name}`: ext `{e}` is not a file extension (e.g. glb)"
                )));
            }
            generators.insert(
                name.clone(),
                Generator {
                    name,
                    command,
                    timeout,
                    ext,
                },
            );
        }
        Ok(Self {
            source: Some(path.to_path_buf()),
            generators,
        })
    }

    /// The generator called `name`, or an error saying which ones the config has.
    pub fn get(&self, name: &str) -> anyhow::Result<&Generator> {
        if let Some(g) = self.generators.get(name) {
            return Ok(g);
        }
        match &self.source {
            None => bail!(
                "--generator {name}: no generators config was found; write one (see `smalpets fit --help`) at {} or pass --config FILE",
                default_config(|k| std::env::var(k).ok()).map_or_else(
                    || "~/.config/smalpets/generators.toml".into(),
                    |p| p.display().to_string()
                )
            ),
            Some(src) => {
                let known: Vec<&str> = self.generators.keys().map(String::as_str).collect();
                bail!(
                    "--generator {name}: {} names no such generator (it has {})",
                    src.display(),
                    if known.is_empty() {
                        "none".into()
                    } else {
                        known.join(", ")
                    }
                )
            }
        }
    }
}

/// The placeholder names in `arg` (`{name}` with a name of letters and `_`).
fn placeholders_in(arg: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = arg;
    while let Some(i) = rest.find('{') {
        let after = &rest[i + 1..];
        match after.find('}') {
            Some(j)
                if after[..j]
                    .chars()
                    .all(|c| c.is_ascii_alphabetic() || c == '_')
                    && j > 0 =>
            {
                out.push(&after[..j]);
                rest = &after[j + 1..];
            }
            _ => rest = after,
        }
    }
    out
}

impl Generator {
    /// The command with `values` in its placeholders; a placeholder without a value is an
    /// error naming it (this generator is used where that value is not given).
    pub fn argv(&self, values: &[(&str, &str)]) -> anyhow::Result<Vec<String>> {
        self.command
            .iter()
            .map(|arg| {
                let mut out = arg.clone();
                for p in placeholders_in(arg) {
                    let Some((_, v)) = values.iter().find(|(k, _)| *k == p) else {
                        bail!(
                            "generator `{}` uses {{{p}}}, which this step does not give (it gives {})",
                            self.name,
                            values
                                .iter()
                                .map(|(k, _)| format!("{{{k}}}"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        );
                    };
                    out = out.replace(&format!("{{{p}}}"), v);
                }
                Ok(out)
            })
            .collect()
    }

    /// Runs the command with `values` in its placeholders, in `dir`, until it exits, its
    /// timeout passes (it is killed) or `cancel` is raised. Its output goes to a log; a
    /// failure quotes the log's last lines.
    pub fn run(
        &self,
        values: &[(&str, &str)],
        dir: &Path,
        on: Events,
        cancel: &Cancel,
    ) -> anyhow::Result<()> {
        let argv = self.argv(values)?;
        let shown = argv.join(" ");
        on(Event::Note(format!("generator {}: {shown}", self.name)));
        let log = tempfile::tempfile().context("cannot make a log file for the generator")?;
        let mut child = Command::new(&argv[0])
            .args(&argv[1..])
            .current_dir(dir)
            .stdin(Stdio::null())
            .stdout(
                log.try_clone()
                    .context("cannot share the generator's log")?,
            )
            .stderr(
                log.try_clone()
                    .context("cannot share the generator's log")?,
            )
            .spawn()
            .with_context(|| {
                format!(
                    "generator `{}`: cannot start `{}` (is it installed and on PATH?)",
                    self.name, argv[0]
                )
            })?;
        let start = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().context("cannot wait for the generator")? {
                break s;
            }
            if cancel.is_cancelled() {
                let _ = child.kill();
                let _ = child.wait();
                return Err(Cancelled.into());
            }
            if start.elapsed() > self.timeout {
                let _ = child.kill();
                let _ = child.wait();
                bail!(
                    "generator `{}` ran past its timeout of {:.0} s and was stopped (set timeout_s in the config)",
                    self.name,
                    self.timeout.as_secs_f64()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        if !status.success() {
            let said = last_lines(log, 3);
            bail!(
                "generator `{}` failed ({status}){}",
                self.name,
                if said.is_empty() {
                    " and printed nothing".to_string()
                } else {
                    format!(": {said}")
                }
            );
        }
        on(Event::Note(format!(
            "generator {} finished in {:.1} s",
            self.name,
            start.elapsed().as_secs_f64()
        )));
        Ok(())
    }
}

/// The last `n` non-empty lines of `log`, joined by ` / `.
fn last_lines(mut log: std::fs::File, n: usize) -> String {
    use std::io::{Read, Seek};
    let mut text = String::new();
    if log.rewind().is_err() || log.read_to_string(&mut text).is_err() {
        return String::new();
    }
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    lines[lines.len().saturating_sub(n)..].join(" / ")
}

/// Checks that `path` exists and is not empty: what every generator's output must be
/// before its reader says more.
pub fn expect_output(g: &Generator, path: &Path) -> anyhow::Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() && m.len() > 0 => Ok(()),
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => bail!(
            "generator `{}` exited successfully but wrote an empty {}",
            g.name,
            path.display()
        ),
        Err(_) => bail!(
            "generator `{}` exited successfully but did not write {}",
            g.name,
            path.display()
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configs_read_short_and_long_forms_and_refuse_what_they_cannot_run() {
        let path = Path::new("gen.toml");
        let g = Generators::parse(
            "image_to_3d = [\"python\", \"tri.py\", \"--image\", \"{input}\", \"--out\", \"{output}\"]\n\n[image_edit]\ncommand = [\"edit\", \"{input}\", \"{prompt}\", \"{output}\"]\ntimeout_s = 5\next = \"png\"\n",
            path,
        )
        .unwrap();
        let t = g.get("image_to_3d").unwrap();
        assert_eq!(t.timeout, DEFAULT_TIMEOUT);
        assert_eq!(
            t.argv(&[("input", "my dog;$(x).jpg"), ("output", "/o/g.glb")])
                .unwrap(),
            [
                "python",
                "tri.py",
                "--image",
                "my dog;$(x).jpg",
                "--out",
                "/o/g.glb"
            ]
        );
        let e = g.get("image_edit").unwrap();
        assert_eq!(
            (e.timeout, e.ext.as_deref()),
            (Duration::from_secs(5), Some("png"))
        );
        let missing = format!("{:#}", e.argv(&[("input", "a")]).unwrap_err());
        assert!(missing.contains("{prompt}"), "{missing}");
        let none = format!("{:#}", g.get("video_to_meshes").unwrap_err());
        assert!(
            none.contains("gen.toml") && none.contains("image_edit, image_to_3d"),
            "{none}"
        );
        for (text, want) in [
            ("a = []\n", "empty command"),
            ("a = [\"x\", \"{inptu}\"]\n", "unknown placeholder {inptu}"),
            ("[a]\ncommand = [\"x\"]\ntimeout_s = -1\n", "timeout_s -1"),
            (
                "[a]\ncommand = [\"x\"]\next = \".glb\"\n",
                "not a file extension",
            ),
            ("a = \"python x.py\"\n", "gen.toml"),
        ] {
            let e = format!("{:#}", Generators::parse(text, path).unwrap_err());
            assert!(e.contains(want), "{text:?}: {e}");
        }
    }

    #[test]
    fn the_config_is_found_by_flag_environment_or_user_folder() {
        let env = smalpets_core::testdata::fake_env;
        assert_eq!(
            default_config(env(&[("SMALPETS_CONFIG", "/c/g.toml"), ("HOME", "/h")])),
            Some(PathBuf::from("/c/g.toml"))
        );
        assert_eq!(
            default_config(env(&[("XDG_CONFIG_HOME", "/x"), ("HOME", "/h")])),
            Some(PathBuf::from("/x/smalpets/generators.toml"))
        );
        assert_eq!(
            default_config(env(&[("HOME", "/h")])),
            Some(PathBuf::from("/h/.config/smalpets/generators.toml"))
        );
    }

    fn sh(name: &str, script: &str, timeout: Duration) -> Generator {
        Generator {
            name: name.into(),
            command: vec![
                "sh".into(),
                "-c".into(),
                script.into(),
                "sh".into(),
                "{input}".into(),
                "{output}".into(),
            ],
            timeout,
            ext: None,
        }
    }

    #[test]
    fn a_run_passes_arguments_untouched_and_reports_failures_and_hangs() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out.txt");
        let tricky = "a b;$(touch pwned)'\".png";
        let g = sh(
            "copy",
            "printf '%s' \"$1\" > \"$2\"",
            Duration::from_secs(20),
        );
        g.run(
            &[("input", tricky), ("output", out.to_str().unwrap())],
            dir.path(),
            &crate::events::ignore,
            &Cancel::new(),
        )
        .unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), tricky);
        assert!(!dir.path().join("pwned").exists(), "an argument was run");
        expect_output(&g, &out).unwrap();
        assert!(expect_output(&g, &dir.path().join("none")).is_err());

        let values = [("input", "x"), ("output", "y")];
        let fail = sh(
            "oom",
            "echo loading >&2; echo 'CUDA out of memory' >&2; exit 3",
            Duration::from_secs(20),
        );
        let e = format!(
            "{:#}",
            fail.run(&values, dir.path(), &crate::events::ignore, &Cancel::new())
                .unwrap_err()
        );
        assert!(
            e.contains("`oom` failed") && e.contains("CUDA out of memory"),
            "{e}"
        );
        let hang = sh("hang", "sleep 30", Duration::from_millis(300));
        let start = Instant::now();
        let e = format!(
            "{:#}",
            hang.run(&values, dir.path(), &crate::events::ignore, &Cancel::new())
                .unwrap_err()
        );
        assert!(e.contains("timeout"), "{e}");
        assert!(start.elapsed() < Duration::from_secs(10));
        let absent = Generator {
            command: vec!["no-such-program-smalpets".into()],
            ..hang.clone()
        };
        let e = format!(
            "{:#}",
            absent
                .run(&values, dir.path(), &crate::events::ignore, &Cancel::new())
                .unwrap_err()
        );
        assert!(e.contains("cannot start `no-such-program-smalpets`"), "{e}");
    }
}
