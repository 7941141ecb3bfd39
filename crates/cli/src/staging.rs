//! One run per output folder (`run`, and the distributed mode's `world`).
//! A run is written into a hidden staging folder inside `--out` and moved
//! into place only when it is whole; the
//! files of the run that was there before are removed first, so a folder
//! never holds files of two runs side by side. A run that fails leaves no
//! run there at all; one stopped by SIGINT or SIGTERM is moved into place
//! with `metrics.json` saying `"outcome": "interrupted"`. `launch`'s
//! `logs/` folder joins its run's manifest once the run is whole, and a
//! staging folder left by a process that was killed goes with the next
//! run.

use anyhow::Context;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// Lists the files of the run in a folder, one name a line.
pub const MANIFEST: &str = ".swarmform-run";

/// What a run wrote before the manifest existed (and so what a folder
/// without one may hold).
fn known_outputs() -> Vec<String> {
    let mut names: Vec<String> = [
        "scene.json",
        "trajectories.csv",
        "events.jsonl",
        "metrics.json",
        "run.mcap",
        "replay.html",
        "distributed.json",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for p in swarmform_viz::plots::RUN_PLOTS {
        names.push(format!("{p}.svg"));
        names.push(format!("{p}.png"));
    }
    names
}

/// The line of a manifest that names `launch`'s folder of process logs.
pub const LOGS: &str = "logs/";

/// A plain file name: no folder, no `..`, not hidden.
fn plain(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && Path::new(name).file_name().and_then(|n| n.to_str()) == Some(name)
}

/// Refuses an `--out` that is a symbolic link or a file, and creates it.
pub fn prepare(out: &Path) -> anyhow::Result<()> {
    match fs::symlink_metadata(out) {
        Ok(m) if m.file_type().is_symlink() => Err(crate::BadInput(format!(
            "--out {}: a symbolic link; name the folder itself",
            out.display()
        ))
        .into()),
        Ok(m) if !m.is_dir() => {
            Err(crate::BadInput(format!("--out {}: not a folder", out.display())).into())
        }
        _ => fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display())),
    }
}

/// Removes the files of the run in `out`, if there is one (what its
/// manifest lists, or every name a run writes), and staging folders of
/// processes no longer running.
pub fn clear(out: &Path) -> io::Result<()> {
    let manifest = out.join(MANIFEST);
    let (names, logs) = match fs::read_to_string(&manifest) {
        Ok(text) => (
            text.lines()
                .filter(|n| plain(n))
                .map(str::to_string)
                .collect(),
            text.lines().any(|n| n == LOGS),
        ),
        Err(e) if e.kind() == io::ErrorKind::NotFound => (known_outputs(), false),
        Err(e) => return Err(e),
    };
    for n in names.iter().map(String::as_str).chain([MANIFEST]) {
        match fs::remove_file(out.join(n)) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
    }
    if logs {
        remove_folder(&out.join(LOGS.trim_end_matches('/')))?;
    }
    for entry in fs::read_dir(out)? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        let pid = name
            .strip_prefix(".partial-")
            .and_then(|p| p.parse::<i32>().ok());
        if pid.is_some_and(|p| p > 0 && !running(p)) {
            remove_folder(&out.join(&name))?;
        }
    }
    Ok(())
}

/// Removes a folder and what it holds; a symbolic link in its place is
/// removed, never followed.
fn remove_folder(p: &Path) -> io::Result<()> {
    match fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => fs::remove_dir_all(p),
        Ok(_) => fs::remove_file(p),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

/// Whether process `pid` is running (or exists under another user).
fn running(pid: i32) -> bool {
    // SAFETY: signal 0 only checks that the process exists.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// Adds `launch`'s `logs/` to the manifest of the run in `out`, so that
/// the next run removes them with the rest.
pub fn adopt_logs(out: &Path) -> io::Result<()> {
    let manifest = out.join(MANIFEST);
    let mut text = fs::read_to_string(&manifest)?;
    if !text.lines().any(|n| n == LOGS) {
        text.push_str(LOGS);
        text.push('\n');
        fs::write(&manifest, text)?;
    }
    Ok(())
}

/// A run being written: its files go into [`Staging::path`], and
/// [`Staging::commit`] moves them into `out`. Dropped uncommitted, it
/// removes what it holds.
pub struct Staging {
    out: PathBuf,
    dir: PathBuf,
    committed: bool,
}

impl Staging {
    /// A fresh staging folder inside `out` (which [`prepare`] made).
    pub fn new(out: &Path) -> anyhow::Result<Staging> {
        let dir = out.join(format!(".partial-{}", std::process::id()));
        // One left by an earlier process of this id; never a link's target.
        match fs::symlink_metadata(&dir) {
            Ok(m) if m.is_dir() && !m.file_type().is_symlink() => fs::remove_dir_all(&dir)?,
            Ok(_) => fs::remove_file(&dir)?,
            Err(_) => {}
        }
        fs::create_dir(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        Ok(Staging {
            out: out.to_path_buf(),
            dir,
            committed: false,
        })
    }

    /// Where the run writes.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Moves the whole run into `out`, after removing the run that was
    /// there, and writes its manifest.
    pub fn commit(mut self) -> anyhow::Result<()> {
        clear(&self.out)
            .with_context(|| format!("cannot clear the old run in {}", self.out.display()))?;
        let mut names = Vec::new();
        for entry in fs::read_dir(&self.dir)? {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            fs::rename(entry.path(), self.out.join(&name))
                .with_context(|| format!("cannot move {name} into {}", self.out.display()))?;
            names.push(name);
        }
        names.sort();
        fs::write(self.out.join(MANIFEST), names.join("\n") + "\n")?;
        fs::remove_dir(&self.dir)?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.dir);
        }
    }
}
