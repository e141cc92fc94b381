//! The acquisition daemon's recording of a simulated crossing, for a simulated trailer whose
//! uplink cuts raw windows (`driveby fleet simulate --recordings`). It holds what the shipped
//! analysis read of the crossing ([`crate::shipped::analyze_at`]) at the same stream times: both
//! sensor axles in 64-sample batches on `/trailer/accel`, the speed at 10 Hz on
//! `/vehicle/speed`, and 10 Hz GNSS fixes on `/gnss/fix` along the bridge's line, placed off by
//! the crossing's GNSS error as the detector saw them. Written with the recorder's own writer
//! (`driveby_wire::mcap_write`), so an excerpt of it is what a real trailer would send.

use std::io::BufWriter;
use std::path::Path;

use anyhow::{Context as _, Result, bail};
use driveby_vbi::Crossing;
use driveby_wire::axle::Axle;
use driveby_wire::gnss::{FixType, GnssFix};
use driveby_wire::mcap_write::{RecordingWriter, WriterOptions};
use driveby_wire::topics::{
    GNSS_FIX, SpeedSource, TRAILER_ACCEL, TrailerAccelMsg, VEHICLE_SPEED, VehicleSpeedMsg,
};

use crate::shipped::{BATCH_SAMPLES, SPEED_EVERY, ShippedDesign, sample_t_ns};

/// GNSS fixes every this many samples (10 Hz at the simulator's 1 kHz).
const GNSS_EVERY: usize = 100;

/// Writes crossing `c` as the daemon records it to `path`, its first sample at `t0_ns` and its
/// GNSS fixes `gnss_error_m` along the road from the antenna's true place. Returns the file's
/// size in bytes.
pub fn write_recording(
    path: &Path,
    c: &Crossing,
    design: &ShippedDesign,
    gnss_error_m: f64,
    t0_ns: u64,
) -> Result<u64> {
    let [f, r] = design.sensor_indices()?;
    let (Some(front), Some(rear)) = (c.axles.get(f), c.axles.get(r)) else {
        bail!(
            "the crossing lacks the sensor axles {} and {}",
            f + 1,
            r + 1
        );
    };
    let node = |axle: Axle| {
        design
            .trailer
            .node_on(axle)
            .map(|n| n.id)
            .with_context(|| format!("the trailer has no {axle} node"))
    };
    let channels = [
        (Axle::Front, node(Axle::Front)?, &front.accel_mps2),
        (Axle::Rear, node(Axle::Rear)?, &rear.accel_mps2),
    ];
    let sensor_offset_m = c
        .axle_offsets_m
        .get(f)
        .copied()
        .with_context(|| format!("the crossing has no offset for axle {}", f + 1))?;
    let antenna_m = design.trailer.gnss_antenna.forward_m;
    let heading_deg = design.bridge.heading_deg();

    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = RecordingWriter::new(BufWriter::new(file), WriterOptions::default())
        .with_context(|| format!("starting {}", path.display()))?;
    let written = || format!("writing {}", path.display());
    let n = c.len();
    for k in 0..n {
        let t_ns = sample_t_ns(c, t0_ns, k);
        if k % BATCH_SAMPLES == 0 {
            let end = (k + BATCH_SAMPLES).min(n);
            for (axle, node, accel) in &channels {
                let msg = TrailerAccelMsg {
                    t_ns,
                    axle: *axle,
                    node: *node,
                    seq: k as u64,
                    rate_hz: c.fs_hz(),
                    samples_mps2: accel[k..end].to_vec(),
                };
                w.write(TRAILER_ACCEL, t_ns, &msg).with_context(written)?;
            }
        }
        if k % GNSS_EVERY == 0 {
            let along_m = c.x_front_m[k] - sensor_offset_m + antenna_m + gnss_error_m;
            let p = design.bridge.point_along(along_m);
            let fix = GnssFix {
                t_ns,
                lat_deg: p.lat_deg,
                lon_deg: p.lon_deg,
                speed_mps: c.speed_mps[k],
                heading_deg,
                fix: FixType::Fix3D.code(),
                satellites: 12,
            };
            w.write(GNSS_FIX, t_ns, &fix).with_context(written)?;
        }
        if k % SPEED_EVERY == SPEED_EVERY / 2 {
            let msg = VehicleSpeedMsg {
                t_ns,
                speed_mps: c.speed_mps[k],
                source: SpeedSource::Sim,
            };
            w.write(VEHICLE_SPEED, t_ns, &msg).with_context(written)?;
        }
    }
    w.finish().with_context(written)?;
    w.into_inner()
        .into_inner()
        .map_err(|e| e.into_error())
        .with_context(written)?;
    let len = std::fs::metadata(path).with_context(written)?.len();
    Ok(len)
}
