//! iceoryx2.toml's `root_path` and `prefix` put a node's files where the config says: the
//! systemd units move iceoryx2 out of /tmp (so both services get a private /tmp), and tests use
//! a private root and prefix so that no other run's files can help or hurt them.

use std::path::{Path, PathBuf};

use driveby_wire::config::ConfigFile;
use driveby_wire::config::Iceoryx2Config;
use driveby_wire::ipc_services::create_node;
use iceoryx2::prelude::SignalHandlingMode;

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out
}

fn shm_files_with(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(prefix))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn a_node_lives_under_the_configured_root_and_prefix() {
    let root = std::env::temp_dir().join(format!("driveby-iox-root-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let prefix = format!("dbt{}_", std::process::id());
    let text = format!(
        "node_name = \"driveby-acquire\"\nroot_path = \"{}\"\nprefix = \"{prefix}\"\n{}",
        root.display(),
        ["accel", "gnss", "speed", "health"]
            .iter()
            .map(|t| format!(
                "[{t}]\nservice = \"t/{t}\"\nevent = \"t/{t}/e\"\nsubscriber_max_buffer_size = 4\n\
                 history_size = 0\nmax_subscribers = 2\nmax_publishers = 1\n"
            ))
            .collect::<String>()
    );
    let ice = Iceoryx2Config::from_toml_str(&text, "test").expect("config with root and prefix");
    assert_eq!(ice.root_path.as_deref(), Some(root.as_path()));

    let node = create_node("root-test", &ice, SignalHandlingMode::Disabled).expect("node");
    let under_root = files_under(&root);
    assert!(
        !under_root.is_empty(),
        "no iceoryx2 node files under the configured root {}",
        root.display()
    );
    assert!(
        under_root.iter().all(|p| p
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with(&prefix))),
        "files under the root without the configured prefix: {under_root:?}"
    );
    assert!(
        !shm_files_with(&prefix).is_empty(),
        "no shared memory with the configured prefix"
    );
    drop(node);
    // Only iceoryx2's global counter segment may outlive every node of a prefix.
    let left: Vec<String> = shm_files_with(&prefix)
        .into_iter()
        .filter(|n| !n.ends_with(".global_mgmt"))
        .collect();
    assert!(
        left.is_empty(),
        "shared memory left after the node went: {left:?}"
    );
    assert!(
        files_under(&root).is_empty(),
        "node files left under the root: {:?}",
        files_under(&root)
    );
    for n in shm_files_with(&prefix) {
        let _ = std::fs::remove_file(Path::new("/dev/shm").join(n));
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_relative_root_or_a_bad_prefix_is_refused_by_name() {
    let base = Iceoryx2Config::default();
    let mut bad = base.clone();
    bad.root_path = Some(PathBuf::from("relative/iox"));
    let e = bad
        .validate("iceoryx2.toml")
        .expect_err("relative root accepted");
    assert!(e.to_string().contains("root_path"), "{e}");
    let mut bad = base;
    bad.prefix = Some("has space".into());
    let e = bad
        .validate("iceoryx2.toml")
        .expect_err("bad prefix accepted");
    assert!(e.to_string().contains("prefix"), "{e}");
}
