//! Writing the report all or nothing: every file goes into a staging directory first; then each
//! top-level entry the report owns (`report.md`, `report.html`, `figures/`, `tables/`,
//! `spectra/`) replaces its old version by a rename. Anything else in the output directory
//! (the runs directory of `scripts/study.py` lives there) is left alone. On a failure before
//! the renames the output directory is untouched; the staging directory is always removed.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use super::StudyError;

/// Writes `files` (path relative to `dir` with `/` separators, contents) into `dir`.
pub fn write_tree(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<(), StudyError> {
    let fail = |what: &str, path: &Path, e: std::io::Error| {
        StudyError::Output(format!("{}: cannot {what}: {e}", path.display()))
    };
    if dir.exists() && !dir.is_dir() {
        return Err(StudyError::Output(format!(
            "{}: exists and is not a directory",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| fail("create", dir, e))?;
    let staging = dir.join(format!(".study-report.partial-{}", std::process::id()));
    if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(|e| fail("remove", &staging, e))?;
    }
    let result = (|| {
        let mut tops = BTreeSet::new();
        for (name, contents) in files {
            let relative = Path::new(name);
            let top = relative
                .components()
                .next()
                .map(|c| PathBuf::from(c.as_os_str()))
                .filter(|_| relative.is_relative() && !name.contains(".."))
                .ok_or_else(|| StudyError::Output(format!("{name}: not a relative path")))?;
            tops.insert(top);
            let path = staging.join(relative);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).map_err(|e| fail("create", parent, e))?;
            }
            std::fs::write(&path, contents).map_err(|e| fail("write", &path, e))?;
        }
        // Move the old entries aside, the new ones in, then drop the old ones.
        let old = staging.join(".old");
        std::fs::create_dir(&old).map_err(|e| fail("create", &old, e))?;
        for top in &tops {
            let target = dir.join(top);
            if target.exists() {
                std::fs::rename(&target, old.join(top)).map_err(|e| fail("replace", &target, e))?;
            }
            std::fs::rename(staging.join(top), &target).map_err(|e| fail("write", &target, e))?;
        }
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&staging);
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_owned_entries_and_keeps_the_rest() {
        let root = std::env::temp_dir().join(format!("qcar-study-out-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dir = root.join("out");
        std::fs::create_dir_all(dir.join("runs")).unwrap();
        std::fs::write(dir.join("runs/manifest.json"), "{}").unwrap();
        std::fs::create_dir_all(dir.join("figures")).unwrap();
        std::fs::write(dir.join("figures/stale.png"), "old").unwrap();
        let files = vec![
            ("report.md".to_string(), b"# r".to_vec()),
            ("figures/a.png".to_string(), b"png".to_vec()),
            ("spectra/run_1/spectra.json".to_string(), b"{}".to_vec()),
        ];
        write_tree(&dir, &files).unwrap();
        assert_eq!(std::fs::read(dir.join("figures/a.png")).unwrap(), b"png");
        assert!(
            !dir.join("figures/stale.png").exists(),
            "figures/ is replaced whole"
        );
        assert!(dir.join("spectra/run_1/spectra.json").exists());
        assert!(dir.join("runs/manifest.json").exists(), "not ours: kept");
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(!names.iter().any(|n| n.starts_with('.')), "{names:?}");
        // A file that cannot be written: the old report stays, no staging left.
        let bad = vec![
            ("report.md".to_string(), b"# new".to_vec()),
            (
                "figures".to_string(),
                b"a file where a directory is".to_vec(),
            ),
            ("figures/b.png".to_string(), b"png".to_vec()),
        ];
        assert!(write_tree(&dir, &bad).is_err());
        assert_eq!(std::fs::read(dir.join("report.md")).unwrap(), b"# r");
        assert!(dir.join("figures/a.png").exists());
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(!names.iter().any(|n| n.starts_with('.')), "{names:?}");
        std::fs::remove_dir_all(&root).unwrap();
    }
}
