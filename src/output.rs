//! Writing a command's output files all or nothing (`qcar spectra`, `qcar diagnose`): bad input
//! or a failed write leaves the output directory as it was. The study, which owns only some
//! entries of its directory, has its own tree writer (`study::output`).

use std::path::Path;

/// Writes `files` (name, contents) into `dir` all together: into a staging directory first,
/// which becomes `dir` if `dir` does not exist yet, or whose files are moved into `dir`.
/// On failure the staging directory is removed and `dir` is left as it was.
pub fn write_all(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<(), String> {
    let fail = |what: &str, path: &Path, e: std::io::Error| {
        format!("{}: cannot {what}: {e}", path.display())
    };
    let exists = dir.exists();
    if exists && !dir.is_dir() {
        return Err(format!("{}: exists and is not a directory", dir.display()));
    }
    let tag = format!(".qcar.partial-{}", std::process::id());
    let staging = if exists {
        dir.join(tag)
    } else {
        let name = dir
            .file_name()
            .ok_or_else(|| format!("{}: not a directory name", dir.display()))?;
        let parent = dir.parent().filter(|p| !p.as_os_str().is_empty());
        let parent = parent.unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(|e| fail("create", parent, e))?;
        parent.join(format!(".{}{tag}", name.to_string_lossy()))
    };
    if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(|e| fail("remove", &staging, e))?;
    }
    std::fs::create_dir(&staging).map_err(|e| fail("create", &staging, e))?;
    let result = (|| {
        for (name, contents) in files {
            let path = staging.join(name);
            std::fs::write(&path, contents).map_err(|e| fail("write", &path, e))?;
        }
        if exists {
            for (name, _) in files {
                let target = dir.join(name);
                std::fs::rename(staging.join(name), &target)
                    .map_err(|e| fail("write", &target, e))?;
            }
            std::fs::remove_dir(&staging).map_err(|e| fail("remove", &staging, e))
        } else {
            std::fs::rename(&staging, dir).map_err(|e| fail("create", dir, e))
        }
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&staging);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_all_or_nothing() {
        let root = std::env::temp_dir().join(format!("qcar-output-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dir = root.join("a").join("out");
        let files = vec![
            ("one.txt".to_string(), b"1".to_vec()),
            ("two.txt".to_string(), b"2".to_vec()),
        ];
        write_all(&dir, &files).unwrap();
        assert_eq!(std::fs::read(dir.join("two.txt")).unwrap(), b"2");
        // Into an existing directory: replaced, no staging left.
        let files = vec![("one.txt".to_string(), b"3".to_vec())];
        write_all(&dir, &files).unwrap();
        assert_eq!(std::fs::read(dir.join("one.txt")).unwrap(), b"3");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
        // A file name that cannot be written leaves nothing behind.
        let bad = root.join("b");
        let files = vec![
            ("ok.txt".to_string(), b"1".to_vec()),
            ("no/such/dir.txt".to_string(), b"2".to_vec()),
        ];
        assert!(write_all(&bad, &files).is_err());
        assert!(!bad.exists());
        assert_eq!(std::fs::read_dir(&root).unwrap().count(), 1);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
