//! Configure-time checks of what this host must provide to `convoi run`,
//! made before DDS opens so that a failure exits 78 (EX_CONFIG) and systemd
//! does not restart into it: the `ros.interfaces` addresses and the
//! recording directory.

use convoi_core::config::RosSection;
use std::path::Path;

/// Every `ros.interfaces` address that no interface of this host has, one
/// line each (empty: all are here, or none is configured).
pub fn interfaces_not_on_host(ros: &RosSection) -> Vec<String> {
    match ros.interface_addrs() {
        Ok(addrs) => convoi_ros::interfaces::not_on_this_host(&addrs)
            .iter()
            .map(|e| e.to_string())
            .collect(),
        Err(e) => vec![e],
    }
}

/// `dir` exists (created when missing) as a directory this process can
/// create files in. `key` names where it came from (`record.directory` or
/// `--record`).
pub fn record_directory(key: &str, dir: &Path) -> Result<(), String> {
    let shown = dir.display().to_string();
    let fail = |what: String| format!("{key} = {shown:?}: {what}");
    if let Ok(meta) = std::fs::metadata(dir)
        && !meta.is_dir()
    {
        return Err(fail("is not a directory".into()));
    }
    std::fs::create_dir_all(dir).map_err(|e| fail(format!("cannot create it: {e}")))?;
    // Writable: create (and remove) a file, as the recorder will.
    let probe = dir.join(format!(".convoi-write-check-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(fail(format!("cannot create a file in it: {e}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_or_a_path_under_a_file_is_not_a_record_directory() {
        let dir = std::env::temp_dir().join(format!("convoi-preflight-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("a-file");
        std::fs::write(&file, b"x").unwrap();
        let e = record_directory("record.directory", &file).unwrap_err();
        assert!(e.ends_with("a-file\": is not a directory"), "{e}");
        let e = record_directory("--record", &file.join("sub")).unwrap_err();
        assert!(
            e.starts_with("--record = ") && e.contains("cannot create it: "),
            "{e}"
        );
        // A new directory is made, and nothing is left in it.
        let fresh = dir.join("new/recordings");
        record_directory("record.directory", &fresh).unwrap();
        assert_eq!(std::fs::read_dir(&fresh).unwrap().count(), 0);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_address_of_no_interface_is_named() {
        let mut ros = RosSection::default();
        assert!(interfaces_not_on_host(&ros).is_empty());
        // TEST-NET-1 (RFC 5737): no host has it; nothing is sent to it.
        ros.interfaces = vec!["127.0.0.1".into(), "192.0.2.1".into()];
        let lines = interfaces_not_on_host(&ros);
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert!(
            lines[0].starts_with("ros.interfaces[1]: 192.0.2.1 is not an address of this host")
        );
    }
}
