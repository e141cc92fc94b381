//! The committed firmware-config/*.toml files parse and validate, and bad values give errors
//! that name the key and what is allowed.

use std::path::PathBuf;

use driveby_wire::axle::Axle;
use driveby_wire::config::ConfigFile;
use driveby_wire::config::{
    AcquireConfig, ConfigError, Iceoryx2Config, SourceConfig, TrailerConfig,
};

fn config_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../firmware-config")
}

#[test]
fn committed_files_parse_and_validate() {
    let dir = config_dir();
    let trailer = TrailerConfig::from_file(dir.join("trailer.toml")).expect("trailer.toml");
    assert_eq!(trailer.axle_spacing_m, 2.0);
    assert_eq!(trailer.node_on(Axle::Front).map(|n| n.id), Some(1));
    assert_eq!(trailer.node_on(Axle::Rear).map(|n| n.id), Some(2));
    assert_eq!(
        trailer,
        TrailerConfig::default(),
        "defaults mirror the committed file"
    );

    let acquire = AcquireConfig::from_file(dir.join("acquire.toml")).expect("acquire.toml");
    assert_eq!(
        acquire.source,
        SourceConfig::Can {
            interface: "can0".into()
        }
    );
    // Relative paths are resolved against the config folder, and they exist there.
    for p in [&acquire.dbc, &acquire.trailer, &acquire.iceoryx2] {
        assert!(p.is_file(), "{} does not exist", p.display());
    }

    let ipc = Iceoryx2Config::from_file(dir.join("iceoryx2.toml")).expect("iceoryx2.toml");
    assert_eq!(ipc.accel.service, "driveby/trailer/accel");
    assert!(
        ipc.accel.subscriber_max_buffer_size >= 256,
        "sized for the stream"
    );
}

fn invalid_key(err: ConfigError) -> (String, String) {
    match err {
        ConfigError::Invalid { key, allowed, .. } => (key, allowed),
        other => panic!("expected a validation error, got {other}"),
    }
}

#[test]
fn bad_values_name_key_and_allowed_values() {
    let text = std::fs::read_to_string(config_dir().join("trailer.toml")).expect("read");

    let e = TrailerConfig::from_toml_str(&text.replace("= \"rear\"", "= \"middle\""), "t")
        .expect_err("unknown axle");
    let msg = e.to_string();
    assert!(
        msg.contains("middle") && msg.contains("front") && msg.contains("rear"),
        "{msg}"
    );

    let e = TrailerConfig::from_toml_str(&text.replace("= \"rear\"", "= \"front\""), "t")
        .expect_err("two front nodes");
    assert_eq!(invalid_key(e).0, "node[1].axle");

    let e = TrailerConfig::from_toml_str(
        &text.replace("axle_spacing_m = 2.0", "axle_spacing_m = -1.0"),
        "t",
    )
    .expect_err("negative spacing");
    let (key, allowed) = invalid_key(e);
    assert_eq!(key, "axle_spacing_m");
    assert!(allowed.contains("0.1"), "{allowed}");

    let e = TrailerConfig::from_toml_str(&text.replace("axle_spacing_m", "axle_spacing"), "t")
        .expect_err("misspelt key");
    assert!(e.to_string().contains("axle_spacing"), "{e}");

    // The vehicle section: loads per axle, ascending offsets, sensor axles axle_spacing_m apart.
    let vehicle = |from: &str, to: &str| {
        TrailerConfig::from_toml_str(&text.replace(from, to), "t").map_err(invalid_key)
    };
    let e = vehicle("31.392, 31.392]", "31.392]").expect_err("a load missing");
    assert_eq!(e.0, "vehicle.axle_loads_kn");
    let e = vehicle("5.3, 8.3", "5.3, 5.0").expect_err("offsets not ascending");
    assert_eq!(e.0, "vehicle.axle_offsets_m[3]");
    let e = vehicle("sensor_axles = [4, 5]", "sensor_axles = [3, 4]").expect_err("3 m apart");
    assert_eq!(e.0, "vehicle.sensor_axles");
    assert!(e.1.contains("axle_spacing_m = 2"), "{}", e.1);
    let e = vehicle("sensor_axles = [4, 5]", "sensor_axles = [4, 6]").expect_err("no axle 6");
    assert_eq!(
        e,
        (
            "vehicle.sensor_axles[1]".into(),
            "an axle number from 1 to 5".into()
        )
    );
    let e = vehicle("[91.139", "[-91.139").expect_err("negative load");
    assert_eq!(e.0, "vehicle.axle_loads_kn[0]");
    let start = text.find("[vehicle]").expect("a vehicle section");
    let without = TrailerConfig::from_toml_str(&text[..start], "t").expect("optional");
    assert_eq!(without.vehicle, None);

    let acq = std::fs::read_to_string(config_dir().join("acquire.toml")).expect("read");
    let e = AcquireConfig::from_toml_str(&acq.replace("kind = \"can\"", "kind = \"usb\""), "a")
        .expect_err("unknown source");
    let msg = e.to_string();
    assert!(
        msg.contains("usb") && msg.contains("candump") && msg.contains("mcap"),
        "{msg}"
    );
    let e = AcquireConfig::from_toml_str(&acq.replace("\"zstd\"", "\"gzip\""), "a")
        .expect_err("unknown compression");
    assert!(e.to_string().contains("lz4"), "{e}");
    let e =
        AcquireConfig::from_toml_str(&acq.replace("interval_s = 10.0", "interval_s = 0.0"), "a")
            .expect_err("zero health interval");
    assert_eq!(invalid_key(e).0, "health.interval_s");

    let ipc = std::fs::read_to_string(config_dir().join("iceoryx2.toml")).expect("read");
    let e = Iceoryx2Config::from_toml_str(
        &ipc.replace("\"driveby/gnss/fix\"", "\"driveby/trailer/accel\""),
        "i",
    )
    .expect_err("duplicate service");
    assert_eq!(invalid_key(e).0, "gnss.service");
    let e = Iceoryx2Config::from_toml_str(
        &ipc.replacen(
            "subscriber_max_buffer_size = 512",
            "subscriber_max_buffer_size = 0",
            1,
        ),
        "i",
    )
    .expect_err("zero buffer");
    assert_eq!(invalid_key(e).0, "accel.subscriber_max_buffer_size");
}

#[test]
fn command_line_source_forms() {
    assert_eq!(
        "can:vcan0".parse::<SourceConfig>().ok(),
        Some(SourceConfig::Can {
            interface: "vcan0".into()
        })
    );
    assert!(matches!(
        "mcap:run.mcap".parse::<SourceConfig>(),
        Ok(SourceConfig::Mcap { .. })
    ));
    assert!(matches!(
        "sim:demo".parse::<SourceConfig>(),
        Ok(SourceConfig::Sim { .. })
    ));
    let e = "serial:/dev/ttyS0"
        .parse::<SourceConfig>()
        .expect_err("unknown kind");
    let (key, allowed) = invalid_key(e);
    assert_eq!(key, "--source");
    assert!(allowed.contains("candump:FILE"), "{allowed}");
    assert!("can:".parse::<SourceConfig>().is_err());
    assert!("can:this-name-is-too-long".parse::<SourceConfig>().is_err());
}
