//! What every generated table carries: the machine (cores, CPU model, load), the git commit and
//! the date; plus a small Markdown table writer.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Where and when a set of numbers was measured.
#[derive(Clone, Debug)]
pub struct Provenance {
    /// CPU model from `/proc/cpuinfo` (`model name`).
    pub cpu: String,
    /// Logical cores available to this process.
    pub cores: usize,
    /// Rayon worker threads used for the solver (`RAYON_NUM_THREADS`, or all cores).
    pub threads: usize,
    /// `git rev-parse --short HEAD`, with `-dirty` when the tree has uncommitted changes.
    pub commit: String,
    /// UTC date and time at the start of the run.
    pub date: String,
    /// The 1-minute load average at the start (from `/proc/loadavg`).
    pub load_start: f64,
}

fn command_output(program: &str, args: &[&str], dir: &Path) -> Option<String> {
    let out = Command::new(program)
        .args(args)
        .current_dir(dir)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The 1-minute load average, or NaN where `/proc/loadavg` is unreadable.
#[must_use]
pub fn load_average() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(f64::NAN)
}

impl Provenance {
    /// Collects the provenance of a run in the workspace at `root`.
    #[must_use]
    pub fn collect(root: &Path) -> Provenance {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|text| {
                text.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, v)| v.trim().to_string())
            })
            .unwrap_or_else(|| "unknown CPU".to_string());
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let commit = command_output("git", &["rev-parse", "--short", "HEAD"], root)
            .unwrap_or_else(|| "unknown".to_string());
        let dirty = command_output(
            "git",
            &["status", "--porcelain", "--untracked-files=no"],
            root,
        )
        .is_some_and(|s| !s.is_empty());
        let date = command_output("date", &["-u", "+%Y-%m-%d %H:%M UTC"], root)
            .unwrap_or_else(|| "unknown date".to_string());
        Provenance {
            cpu,
            cores,
            threads: rayon::current_num_threads(),
            commit: if dirty {
                format!("{commit}-dirty")
            } else {
                commit
            },
            date,
            load_start: load_average(),
        }
    }

    /// One Markdown line: machine, threads, commit, date and the load average before and after.
    #[must_use]
    pub fn line(&self, load_end: f64) -> String {
        let busy = self.load_start.max(load_end) > self.cores as f64 * 0.75;
        format!(
            "Machine: {} logical cores, {}; solver threads: {}; commit `{}`; {}; load average \
             {:.1} at start, {:.1} at end{}.",
            self.cores,
            self.cpu,
            self.threads,
            self.commit,
            self.date,
            self.load_start,
            load_end,
            if busy {
                " — **measured under load** (other jobs shared the cores), so wall-clock times are \
                 pessimistic and noisy"
            } else {
                ""
            }
        )
    }
}

/// The workspace root (the parent of `xtask/`).
#[must_use]
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// A Markdown table from a header and rows of cells.
#[must_use]
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "| {} |", header.join(" | "));
    let _ = writeln!(
        out,
        "|{}|",
        header.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    for row in rows {
        let _ = writeln!(out, "| {} |", row.join(" | "));
    }
    out
}
