//! A DBC that loads but lacks what the daemon needs (a 0-byte file, another project's DBC, one
//! with a message deleted) is a load error naming the file and the missing message, not a
//! codec that counts every frame unknown. Also the `[speed]` keys of acquire.toml.

use driveby_wire::DRIVEBY_DBC;
use driveby_wire::can::{DbcLoadError, TypedCodec};
use driveby_wire::config::AcquireConfig;
use driveby_wire::config::ConfigFile;

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("driveby-dbc-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// The shipped DBC without message `id`'s `BO_` block.
fn without_message(id: u32) -> String {
    let start = DRIVEBY_DBC
        .find(&format!("\nBO_ {id} "))
        .expect("message in the DBC");
    let end = DRIVEBY_DBC[start..]
        .find("\n\n")
        .map_or(DRIVEBY_DBC.len(), |e| start + e + 2);
    format!("{}{}", &DRIVEBY_DBC[..start], &DRIVEBY_DBC[end..])
}

#[test]
fn an_empty_dbc_file_names_the_file_and_the_missing_message() {
    let dir = scratch("empty");
    let path = dir.join("driveby.dbc");
    std::fs::write(&path, b"").expect("write empty DBC");
    let err = TypedCodec::from_file(&path).expect_err("an empty DBC is refused");
    let text = err.to_string();
    assert!(text.contains(&path.display().to_string()), "{text}");
    assert!(text.contains("DrivebyRole accel"), "{text}");
    match err {
        DbcLoadError::InFile { source, .. } => {
            assert!(matches!(*source, DbcLoadError::MissingMessage { .. }))
        }
        other => panic!("expected InFile, got {other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_dbc_missing_one_needed_message_names_it() {
    // STATUS_NODE2 (0x311) removed: node 2 still has accel messages.
    let text = without_message(785);
    assert!(!text.contains("\nBO_ 785 "));
    let err = TypedCodec::from_dbc_str(&text).expect_err("refused");
    assert!(err.to_string().contains("node_status for node 2"), "{err}");
    // No speed at all: neither CCVS1 nor GNSS_VELOCITY.
    let no_speed = without_message(2_566_844_672);
    let no_speed = no_speed.replace(
        &DRIVEBY_DBC[DRIVEBY_DBC.find("BO_ 513 ").expect("GNSS_VELOCITY")..]
            .split("\n\n")
            .next()
            .expect("block")
            .to_owned(),
        "",
    );
    let err = TypedCodec::from_dbc_str(&no_speed).expect_err("refused");
    assert!(
        err.to_string().contains("wheel_speed or gnss_velocity"),
        "{err}"
    );
    // Another project's DBC parses but carries none of our roles.
    let foreign = "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: ECU\n\nBO_ 256 ENGINE: 8 ECU\n SG_ Rpm : 0|16@1+ (0.125,0) [0|8031.875] \"rpm\" ECU\n";
    let err = TypedCodec::from_dbc_str(foreign).expect_err("refused");
    assert!(err.to_string().contains("DrivebyRole accel"), "{err}");
    // The shipped DBC has everything.
    assert!(TypedCodec::from_dbc_str(DRIVEBY_DBC).is_ok());
}

#[test]
fn speed_keys_of_acquire_toml_are_checked() {
    let base = AcquireConfig::default();
    assert_eq!(base.speed.ccvs_source_addresses, vec![0x00, 0x0B, 0xEE]);
    let text = |speed: &str| {
        format!(
            "dbc = \"d.dbc\"\ntrailer = \"t.toml\"\niceoryx2 = \"i.toml\"\n[source]\nkind = \"can\"\n\
             interface = \"can0\"\n[record]\nenabled = false\ndir = \"r\"\nrotate_size_mib = 64\n\
             rotate_interval_s = 0\nchunk_size_kib = 1024\nflush_interval_s = 1.0\n\
             compression = \"zstd\"\n[health]\ninterval_s = 10.0\nnode_silent_after_s = 2.0\n{speed}"
        )
    };
    let ok = AcquireConfig::from_toml_str(
        &text("[speed]\nccvs_source_addresses = [0xEE, 0x17]\nsource_silent_after_s = 0.5\n"),
        "test",
    )
    .expect("valid [speed]");
    assert_eq!(ok.speed.ccvs_source_addresses, vec![0xEE, 0x17]);
    let absent = AcquireConfig::from_toml_str(&text(""), "test").expect("[speed] is optional");
    assert_eq!(absent.speed, base.speed);
    for bad in [
        "[speed]\nccvs_source_addresses = []\nsource_silent_after_s = 1.0\n",
        "[speed]\nccvs_source_addresses = [0, 0]\nsource_silent_after_s = 1.0\n",
        "[speed]\nccvs_source_addresses = [0]\nsource_silent_after_s = 0.0\n",
    ] {
        let err = AcquireConfig::from_toml_str(&text(bad), "test").expect_err(bad);
        assert!(err.to_string().contains("speed."), "{err}");
    }
    let err = AcquireConfig::from_toml_str(
        &text("[speed]\nccvs_source_addresses = [256]\nsource_silent_after_s = 1.0\n"),
        "test",
    )
    .expect_err("256 is not a source address");
    assert!(err.to_string().contains("ccvs_source_addresses"), "{err}");
}
