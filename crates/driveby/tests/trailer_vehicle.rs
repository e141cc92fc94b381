//! The vehicle section shipped in firmware-config/trailer.toml (and `VehicleConfig`'s default)
//! is the simulator's truck-trailer preset: axle positions, sensor axles and static axle loads
//! as the preset's own static solution gives them, so the demo's excitation prediction uses the
//! vehicle the simulator drives.

use driveby_vbi::VehiclePreset;
use driveby_wire::config::ConfigFile;
use driveby_wire::config::{TrailerConfig, VehicleConfig};

#[test]
fn shipped_vehicle_is_the_simulators_truck_trailer() {
    let preset = VehiclePreset::TruckTrailer.model().expect("preset");
    let loads_n = preset.matrices().expect("matrices").static_loads_n;
    let v = VehicleConfig::truck_trailer();
    let offsets: Vec<f64> = preset.axles.iter().map(|a| a.x_m).collect();
    assert_eq!(v.axle_offsets_m, offsets);
    assert_eq!(Some(v.sensor_axles), preset.sensor_axles);
    for (kn, n) in v.axle_loads_kn.iter().zip(&loads_n) {
        // The file gives kN to three decimals: 1 N.
        assert!((kn * 1e3 - n).abs() <= 0.5, "{kn} kN against {n} N");
    }
    let shipped = TrailerConfig::from_file(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware-config/trailer.toml"),
    )
    .expect("trailer.toml");
    assert_eq!(shipped.vehicle, Some(v));
}
