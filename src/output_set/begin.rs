//! Starting the output set of a `--out DIR` or a file output, as every stage does it: refuse a DIR that is or
//! holds an input, take the lock, clean up what killed writers left, and decide what to do with what DIR holds
//! (an earlier set of the same command is replaced; anything else non-empty is refused unless `replace`). Nothing
//! is printed: what was done is pushed onto `notes`, one line each, for the command to print.

use super::{MARKER, OutputSet, OutputSetError, Prior};
use anyhow::Context;
use std::path::Path;

/// Starts the output set of `--out DIR` written by `command` ([`OutputSet`]): refuses a DIR that is or holds one
/// of `inputs` ([`OutputSetError::HoldsInput`]: publishing replaces DIR as a whole), takes the lock, cleans up what killed writers
/// left (each a `note:` line) and gives the staging folder to write into. A DIR holding an earlier set of
/// `command` is replaced (the note "replaced DIR (previous contents: …)" is returned by
/// [`OutputSet::publish`], after it happened); anything else non-empty is refused unless `replace`
/// ([`refuse_unless_replace`]).
pub fn begin_out(
    out: &Path,
    inputs: &[&Path],
    command: &str,
    replace: bool,
    notes: &mut Vec<String>,
) -> anyhow::Result<OutputSet> {
    let mut set = begin_out_as(out, inputs, command, notes)?;
    match set.prior().clone() {
        Prior::Empty => {}
        Prior::Own(m) => set.replaces(format!("previous contents: {}", m.what)),
        Prior::Other(found) if replace => set.replaces(format!("--replace; it {found}")),
        Prior::Other(found) => refuse_unless_replace(out, &found, replace, notes)?,
    }
    Ok(set)
}

/// [`begin_out`] without deciding about what DIR holds ([`OutputSet::prior`]; `import` decides itself, for
/// `--append`).
pub fn begin_out_as(out: &Path, inputs: &[&Path], command: &str, notes: &mut Vec<String>) -> anyhow::Result<OutputSet> {
    super::check_out_holds_no_input(out, inputs)?;
    let (set, cleaned) =
        OutputSet::begin(out, command).with_context(|| format!("cannot write into {}", out.display()))?;
    notes.extend(cleaned.into_iter().map(|n| format!("note: {n}")));
    Ok(set)
}

/// Refuses `out` with [`OutputSetError::NotOurs`] (naming what it holds, `found`) unless `replace`: then one note
/// says it is replaced.
pub fn refuse_unless_replace(out: &Path, found: &str, replace: bool, notes: &mut Vec<String>) -> anyhow::Result<()> {
    if replace {
        notes.push(format!("replacing {} (--replace): it {found}", out.display()));
        return Ok(());
    }
    Err(OutputSetError::NotOurs { out: out.display().to_string(), found: found.to_string() }.into())
}

/// Hard-links (or copies, where links are not possible) the files of a previous output set `old` (a run's event
/// set) into `new` (inside a staging folder), so the stage that writes it finds it up to date and does not redo it; nothing is linked when `old` is missing, and a
/// file that cannot be linked only means the extraction is redone. Safe: no writer changes a published file in
/// place (each is replaced by a rename), so the old run folder stays as it was.
pub fn link_previous_set(old: &Path, new: &Path) {
    let Ok(entries) = std::fs::read_dir(old) else { return };
    if std::fs::create_dir(new).is_err() {
        return;
    }
    for e in entries.flatten() {
        let name = e.file_name();
        // Hidden files are a writer's locks and temporaries, except the set's marker (the events are extract's).
        let hidden = name.to_string_lossy().starts_with('.') && name != MARKER;
        if hidden || !e.file_type().is_ok_and(|t| t.is_file()) {
            continue;
        }
        let to = new.join(&name);
        if std::fs::hard_link(e.path(), &to).is_err() {
            let _ = std::fs::copy(e.path(), &to);
        }
    }
}

/// Hard-links (or copies, where links are not possible) every file under the output set `from` into `to` (an
/// `import --append` taking over the trips already imported), but the set's own hidden files (marker, locks);
/// returns the number of files named `count` (`ego.csv`: the trip folders). Safe: no writer changes a
/// published file in place.
pub fn link_tree(from: &Path, to: &Path, count: &str) -> std::io::Result<usize> {
    let mut trips = 0;
    let mut stack = vec![(from.to_path_buf(), to.to_path_buf())];
    while let Some((src, dst)) = stack.pop() {
        std::fs::create_dir_all(&dst)?;
        for e in std::fs::read_dir(&src)? {
            let e = e?;
            let name = e.file_name();
            if src == from && name.to_string_lossy().starts_with('.') {
                continue;
            }
            let (s, d) = (e.path(), dst.join(&name));
            if e.file_type()?.is_dir() {
                stack.push((s, d));
            } else {
                trips += usize::from(name == count);
                if std::fs::hard_link(&s, &d).is_err() {
                    std::fs::copy(&s, &d)?;
                }
            }
        }
    }
    Ok(trips)
}
