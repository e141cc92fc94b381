//! Codec behaviour on the shipped DBC: typed round trips, J1939 matching, and the typed errors
//! for unknown ids, wrong lengths and out-of-range values.

use driveby_wire::DRIVEBY_DBC;
use driveby_wire::can::{
    AccelFrame, CodecError, DbcLoadError, GnssPosition, Record, TypedCodec, WheelSpeed,
};

fn codec() -> TypedCodec {
    TypedCodec::from_dbc_str(DRIVEBY_DBC).expect("shipped DBC loads")
}

#[test]
fn accel_frames_round_trip_classic_and_fd() {
    let c = codec();
    assert_eq!(c.accel_sample_counts(1), vec![3, 31]);
    let classic = AccelFrame::new(1, 7, &[0.5, -0.25, 9.806]).expect("3 samples");
    let f = c.encode(&Record::Accel(classic)).expect("encodes");
    assert_eq!(
        (f.id, f.extended, f.fd, f.data().len()),
        (0x110, false, false, 8)
    );
    match c.decode(f.id, false, f.data()) {
        Ok(Some(Record::Accel(a))) => {
            assert_eq!((a.node, a.counter, a.samples_mps2().len()), (1, 7, 3));
            for (x, y) in a.samples_mps2().iter().zip(classic.samples_mps2()) {
                assert!((x - y).abs() < 1e-12, "{x} vs {y}");
            }
        }
        other => panic!("expected accel, got {other:?}"),
    }

    let samples: Vec<f64> = (0..31).map(|i| f64::from(i) * 0.001).collect();
    let fd = AccelFrame::new(2, 65535, &samples).expect("31 samples");
    let f = c.encode(&Record::Accel(fd)).expect("encodes");
    assert_eq!((f.id, f.fd, f.data().len()), (0x119, true, 64));
    match c.decode(f.id, false, f.data()) {
        Ok(Some(Record::Accel(a))) => {
            assert_eq!((a.node, a.counter), (2, 65535));
            for (x, y) in a.samples_mps2().iter().zip(&samples) {
                assert!((x - y).abs() < 1e-12);
            }
        }
        other => panic!("expected accel, got {other:?}"),
    }
}

#[test]
fn wheel_speed_matches_pgn_from_any_source_and_priority() {
    let c = codec();
    let w = WheelSpeed {
        source_address: 0x17,
        speed_mps: Some(25.0),
    };
    let f = c.encode(&Record::WheelSpeed(w)).expect("encodes");
    assert_eq!((f.id, f.extended), (0x18FE_F117, true));
    // Unused bits are ones (J1939 "not available").
    assert_eq!(f.data()[0] & 0xF0, 0xF0);
    // Priority 3 instead of 6: still CCVS1.
    let id = (f.id & !(0x7 << 26)) | (3 << 26);
    match c.decode(id, true, f.data()) {
        Ok(Some(Record::WheelSpeed(got))) => {
            assert_eq!(got.source_address, 0x17);
            let v = got.speed_mps.expect("available");
            assert!((v - 25.0).abs() < 1.0 / 256.0 / 3.6);
        }
        other => panic!("expected wheel speed, got {other:?}"),
    }
    // The same id as a standard frame, or another PGN, is unknown.
    assert!(matches!(
        c.decode(0x18FE_F200, true, f.data()),
        Err(CodecError::UnknownId { .. })
    ));
    // "Not available" comes back as None.
    let na = c
        .encode(&Record::WheelSpeed(WheelSpeed {
            source_address: 0,
            speed_mps: None,
        }))
        .expect("encodes");
    assert_eq!(&na.data()[1..3], &[0xFF, 0xFF]);
    match c.decode(na.id, true, na.data()) {
        Ok(Some(Record::WheelSpeed(got))) => assert_eq!(got.speed_mps, None),
        other => panic!("expected wheel speed, got {other:?}"),
    }
}

#[test]
fn errors_name_the_problem() {
    let c = codec();
    assert_eq!(
        c.decode(0x123, false, &[0; 8]),
        Err(CodecError::UnknownId {
            id: 0x123,
            extended: false
        })
    );
    // 0x110 as an extended id is a different frame.
    assert!(matches!(
        c.decode(0x110, true, &[0; 8]),
        Err(CodecError::UnknownId { .. })
    ));
    let err = c.decode(0x110, false, &[0; 6]).expect_err("short frame");
    assert_eq!(
        err,
        CodecError::WrongLength {
            message: "ACCEL_NODE1".into(),
            id: 0x110,
            expected: 8,
            got: 6
        }
    );
    assert!(err.to_string().contains("expected 8 bytes, got 6"), "{err}");

    let too_big = AccelFrame::new(1, 0, &[40.0, 0.0, 0.0]).expect("3 samples");
    match c.encode(&Record::Accel(too_big)) {
        Err(CodecError::OutOfRange {
            signal, value, max, ..
        }) => {
            assert_eq!(signal, "Accel0");
            assert_eq!(value, 40.0);
            assert!((max - 32.767).abs() < 1e-12);
        }
        other => panic!("expected out of range, got {other:?}"),
    }
    let nan = GnssPosition {
        lat_deg: f64::NAN,
        lon_deg: 0.0,
    };
    assert!(matches!(
        c.encode(&Record::GnssPosition(nan)),
        Err(CodecError::OutOfRange { .. })
    ));
    let no_node = AccelFrame::new(9, 0, &[0.0; 3]).expect("3 samples");
    assert!(matches!(
        c.encode(&Record::Accel(no_node)),
        Err(CodecError::NoMessageForRecord(_))
    ));

    let db = c.database();
    assert!(matches!(
        db.encode("ACCEL_NODE1", &[("SampleCounter", 1.0)]),
        Err(CodecError::MissingSignal { .. })
    ));
    assert!(matches!(
        db.encode("ACCEL_NODE1", &[("Bogus", 1.0)]),
        Err(CodecError::UnknownSignal { .. })
    ));
    assert!(matches!(
        db.encode("NOPE", &[]),
        Err(CodecError::UnknownMessage(_))
    ));
}

#[test]
fn dbc_problems_are_load_errors() {
    assert!(matches!(
        TypedCodec::from_dbc_str("BO_ oops"),
        Err(DbcLoadError::Parse(_))
    ));
    // A role whose signal has a unit that is not a speed.
    let bad_unit = DRIVEBY_DBC.replace(
        "WheelBasedVehicleSpeed : 8|16@1+ (0.00390625,0) [0|250.996] \"km/h\"",
        "WheelBasedVehicleSpeed : 8|16@1+ (0.00390625,0) [0|250.996] \"rpm\"",
    );
    assert_ne!(bad_unit, DRIVEBY_DBC, "the replaced line exists");
    match TypedCodec::from_dbc_str(&bad_unit) {
        Err(e @ DbcLoadError::RoleSignal { .. }) => assert!(e.to_string().contains("km/h"), "{e}"),
        other => panic!("expected a role signal error, got {other:?}"),
    }
    // Overlapping signals.
    let overlap = DRIVEBY_DBC.replace(" SG_ Accel1 : 32|16@1-", " SG_ Accel1 : 30|16@1-");
    assert!(matches!(
        TypedCodec::from_dbc_str(&overlap),
        Err(DbcLoadError::BadSignal { .. })
    ));
}

#[test]
fn comments_and_attributes_are_read() {
    let c = codec();
    let m = c.database().message("ACCEL_FD_NODE1").expect("FD message");
    assert!(m.fd && m.comment.is_some());
    assert_eq!((m.node, m.role.as_deref()), (Some(1), Some("accel")));
    for msg in c.database().messages() {
        for s in &msg.signals {
            assert!(s.comment.is_some(), "{}.{} has no CM_", msg.name, s.name);
        }
    }
}
