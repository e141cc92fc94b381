//! The iceoryx2 payload types: layout facts the processor relies on, and a round trip through
//! a process-local iceoryx2 publish-subscribe service (no shared memory between processes).
#![cfg(feature = "ipc")]

use driveby_wire::axle::Axle;
use driveby_wire::ipc::{ACCEL_BATCH_CAPACITY, AccelBatch, GnssFix, NodeHealth, SpeedSample};
use iceoryx2::prelude::*;

#[test]
fn accel_batch_fills_and_times_samples() {
    let mut b = AccelBatch::new(Some(Axle::Rear), 2, 1_000, 5_000_000, 1000.0);
    assert_eq!(b.axle(), Some(Axle::Rear));
    for i in 0..ACCEL_BATCH_CAPACITY {
        assert!(b.push(i as f64));
    }
    assert!(!b.push(1.0), "a full batch refuses more samples");
    assert_eq!(b.samples().len(), ACCEL_BATCH_CAPACITY);
    assert_eq!(b.sample_t_ns(3), 8_000_000);
    // Fixed size, so it can live in shared memory: header plus samples, no pointers.
    assert_eq!(
        std::mem::size_of::<AccelBatch>(),
        32 + 8 * ACCEL_BATCH_CAPACITY
    );
}

#[test]
fn payloads_cross_an_iceoryx2_service() -> Result<(), Box<dyn std::error::Error>> {
    let node = NodeBuilder::new().create::<local::Service>()?;
    let name = format!("driveby-wire-test/accel/{}", std::process::id());
    let service = node
        .service_builder(&name.as_str().try_into()?)
        .publish_subscribe::<AccelBatch>()
        .subscriber_max_buffer_size(8)
        .open_or_create()?;
    let publisher = service.publisher_builder().create()?;
    let subscriber = service.subscriber_builder().create()?;
    let mut batch = AccelBatch::new(Some(Axle::Front), 1, 42, 123, 1000.0);
    batch.push(0.25);
    batch.push(-0.5);
    publisher.loan_uninit()?.write_payload(batch).send()?;
    let got = subscriber.receive()?.ok_or("no sample arrived")?;
    assert_eq!(*got.payload(), batch);

    // The other payloads are accepted as service types too.
    for kind in ["gnss", "speed", "health"] {
        let n = format!("driveby-wire-test/{kind}/{}", std::process::id());
        let b = node.service_builder(&n.as_str().try_into()?);
        match kind {
            "gnss" => drop(b.publish_subscribe::<GnssFix>().open_or_create()?),
            "speed" => drop(b.publish_subscribe::<SpeedSample>().open_or_create()?),
            _ => drop(b.publish_subscribe::<NodeHealth>().open_or_create()?),
        }
    }
    Ok(())
}
