//! candump logs as real loggers write them: every layout in `data/candump_variants.log` parses
//! or is skipped with its line number, invalid UTF-8 and a line over 64 KiB cost only their own
//! line, and python-can's reader (an independent implementation) sees the same frames in the
//! lines both understand.

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use driveby_acquire::source::candump::{
    CandumpSource, LineError, LoggedFrame, MAX_LINE_BYTES, parse_line,
};
use driveby_acquire::source::{FrameSource, RxKind, SourceEvent};
use serde_json::Value;

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/candump_variants.log")
}

/// Every event of a candump source: frames and "line N" of each malformed report.
fn replay(path: &Path) -> (Vec<RxKind>, Vec<(u64, String)>) {
    let mut src = CandumpSource::open(path).expect("opens");
    let (mut frames, mut bad) = (Vec::new(), Vec::new());
    while let Some(ev) = src.next_event().expect("a bad line is never fatal") {
        match ev {
            SourceEvent::Frame(rx) => frames.push(rx.kind),
            SourceEvent::Malformed { reason } => {
                let n = reason
                    .split(" line ")
                    .nth(1)
                    .and_then(|r| r.split(':').next())
                    .and_then(|n| n.parse().ok())
                    .expect("the reason names the line");
                bad.push((n, reason));
            }
            other => panic!("unexpected {other:?}"),
        }
    }
    (frames, bad)
}

#[test]
fn every_layout_parses_and_bad_lines_are_numbered() {
    let (frames, bad) = replay(&fixture());
    assert_eq!(frames.len(), 20, "{frames:?}");
    let lines: Vec<u64> = bad.iter().map(|b| b.0).collect();
    assert_eq!(lines, vec![20, 21, 22, 23, 24, 26, 27], "{bad:?}");
    let data = |k: &RxKind| match k {
        RxKind::Data(f) => Some((f.id, f.extended, f.fd, f.data().len())),
        _ => None,
    };
    // Right-aligned 11-bit id, zero-padded 29-bit id, FD with flags, long-layout FD.
    assert_eq!(data(&frames[1]), Some((0x301, false, false, 2)));
    assert_eq!(data(&frames[3]), Some((0x301, true, false, 1)));
    assert_eq!(data(&frames[6]), Some((0x118, false, true, 16)));
    assert_eq!(data(&frames[16]), Some((0x118, false, true, 12)));
    let remotes = frames
        .iter()
        .filter(|k| matches!(k, RxKind::Remote { id: 0x123, .. }))
        .count();
    let errors: Vec<u32> = frames
        .iter()
        .filter_map(|k| match k {
            RxKind::Error { class } => Some(*class),
            _ => None,
        })
        .collect();
    assert_eq!((remotes, errors), (3, vec![0x04, 0x40]));
    assert!(
        bad[0]
            .1
            .contains("candump_variants.log line 20: no timestamp")
    );
    assert!(bad[2].1.contains("bad timestamp"), "{}", bad[2].1);
}

#[test]
fn invalid_utf8_and_an_overlong_line_cost_one_line_each() {
    let dir = common::scratch("candump-overlong");
    let path = dir.join("bus.log");
    let mut f = std::fs::File::create(&path).expect("create");
    writeln!(f, "(1.000000) can0 110#0000E803D007B80B").expect("write");
    f.write_all(b"(1.001000) can0 110#\xff\xfe\n")
        .expect("write");
    let long = "A".repeat(MAX_LINE_BYTES + 10);
    writeln!(f, "(1.002000) can0 110#{long}").expect("write");
    writeln!(f, "(1.003000) can0 110#0300E803D007B80B").expect("write");
    writeln!(f, "garbage").expect("write");
    drop(f);
    let (frames, bad) = replay(&path);
    assert_eq!(frames.len(), 2);
    let lines: Vec<u64> = bad.iter().map(|b| b.0).collect();
    assert_eq!(lines, vec![2, 3, 5], "{bad:?}");
    assert!(bad[1].1.contains("longer than 65536 bytes"), "{}", bad[1].1);
    let _ = std::fs::remove_dir_all(&dir);
}

/// python-can's view of the lines of the fixture it understands (`-L` with an interface, no
/// error frames: python-can reads only bus errors as error frames).
fn python_can(lines: &[&str]) -> Vec<Value> {
    let dir = common::scratch("candump-python");
    let path = dir.join("subset.log");
    std::fs::write(&path, lines.join("\n") + "\n").expect("write subset");
    let python = std::env::var("DRIVEBY_PYTHON").unwrap_or_else(|_| "python3".to_owned());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/candump_crosscheck.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg(&path)
        .output()
        .unwrap_or_else(|e| panic!("cannot run `{python}` ({e}): needs python 3 with python-can"));
    assert!(
        out.status.success(),
        "python-can cross-check failed (pip install -r tests/requirements.txt):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
    match serde_json::from_slice(&out.stdout).expect("JSON") {
        Value::Array(v) => v,
        other => panic!("expected a list, got {other}"),
    }
}

#[test]
fn python_can_reads_the_same_frames() {
    let text = std::fs::read(fixture()).expect("read fixture");
    let lines: Vec<&str> = text
        .split(|&b| b == b'\n')
        .filter_map(|l| std::str::from_utf8(l).ok())
        .map(|l| l.trim_end_matches('\r'))
        .filter(|l| {
            let tokens = l.split_whitespace().count();
            let compact = l.split_whitespace().nth(2).is_some_and(|t| t.contains('#'));
            matches!(
                parse_line(l.as_bytes()).map(|r| r.frame),
                Ok(LoggedFrame::Data(_) | LoggedFrame::Remote { .. })
            ) && compact
                && (3..=4).contains(&tokens)
        })
        .collect();
    assert_eq!(lines.len(), 13, "{lines:#?}");
    let theirs = python_can(&lines);
    assert_eq!(theirs.len(), lines.len());
    for (line, t) in lines.iter().zip(&theirs) {
        let r = parse_line(line.as_bytes()).expect("parses");
        assert_eq!(Some(r.t_ns.div_ceil(1000)), t["t_us"].as_u64(), "{line}");
        assert_eq!(r.iface, t["channel"].as_str(), "{line}");
        let (id, extended, fd, remote, dlc, data) = match r.frame {
            LoggedFrame::Data(f) => (
                f.id,
                f.extended,
                f.fd,
                false,
                f.data().len() as u64,
                driveby_wire::can::hex_encode(f.data()),
            ),
            LoggedFrame::Remote { id, extended, dlc } => {
                (id, extended, false, true, u64::from(dlc), String::new())
            }
            LoggedFrame::Error { .. } => unreachable!("filtered out"),
        };
        assert_eq!(Some(u64::from(id)), t["id"].as_u64(), "{line}");
        assert_eq!(Some(extended), t["extended"].as_bool(), "{line}");
        assert_eq!(Some(fd), t["fd"].as_bool(), "{line}");
        assert_eq!(Some(remote), t["remote"].as_bool(), "{line}");
        assert_eq!(Some(dlc), t["dlc"].as_u64(), "{line}");
        assert_eq!(Some(data.as_str()), t["data"].as_str(), "{line}");
    }
    // And what neither accepts stays refused here.
    assert!(matches!(
        parse_line(b"(1.0) can0 800#00"),
        Err(LineError::BadId(_))
    ));
}

/// CAN FD, remote and out-of-order lines, value by value: an FD frame keeps its id, its bytes
/// and its FD flag whatever the flags nibble; a length that is no CAN FD length, a remote
/// frame with data and classic data over 8 bytes are bad data; a remote
/// request keeps its DLC; and lines whose times go backwards are delivered in file order with
/// their own times (the log is what the bus gave; ordering is not the reader's to invent).
#[test]
fn fd_remote_and_out_of_order_lines_value_by_value() {
    let data = |line: &str| match parse_line(line.as_bytes()) {
        Ok(r) => match r.frame {
            LoggedFrame::Data(f) => Ok((r.t_ns, f.id, f.extended, f.fd, f.data().to_vec())),
            other => panic!("{line}: {other:?}"),
        },
        Err(e) => Err(e),
    };
    let twelve: Vec<u8> = (0..12).collect();
    for flags in ["0", "1", "3", "F"] {
        let line = format!("(1.500000001) can0 1A2##{flags}000102030405060708090A0B");
        assert_eq!(
            data(&line),
            Ok((1_500_000_001, 0x1A2, false, true, twelve.clone())),
            "{line}"
        );
    }
    assert_eq!(
        data("(2.000000) can1 18FEF100##1").map(|d| (d.1, d.2, d.3, d.4.len())),
        Ok((0x18FE_F100, true, true, 0))
    );
    for bad in [
        // 9 bytes: CAN FD has 0-8, 12, 16, 20, 24, 32, 48, 64.
        "(1.0) can0 118##1000102030405060708",
        // 65 bytes.
        &format!("(1.0) can0 118##1{}", "00".repeat(65)),
        // Classic frames carry at most 8 bytes.
        "(1.0) can0 118#000102030405060708",
        // Half a byte.
        "(1.0) can0 118#001",
    ] {
        assert!(
            matches!(parse_line(bad.as_bytes()), Err(LineError::BadData(_))),
            "{bad}: {:?}",
            parse_line(bad.as_bytes())
        );
    }
    let remote = |line: &str| parse_line(line.as_bytes()).map(|r| r.frame);
    assert_eq!(
        remote("(1.0) can0 123#R"),
        Ok(LoggedFrame::Remote {
            id: 0x123,
            extended: false,
            dlc: 0
        })
    );
    assert_eq!(
        remote("(1.0) can0 00000123#R8"),
        Ok(LoggedFrame::Remote {
            id: 0x123,
            extended: true,
            dlc: 8
        })
    );
    for bad in ["(1.0) can0 123#R00", "(1.0) can0 123#RG"] {
        assert!(
            matches!(remote(bad), Err(LineError::BadData(_))),
            "{bad}: {:?}",
            remote(bad)
        );
    }

    let dir = common::scratch("candump-order");
    let path = dir.join("bus.log");
    let lines = [
        "(1700000000.300000) can0 110#01",
        "(1700000000.100000) can0 110#02",
        "(1700000000.200000) can0 110#03",
        "(1700000000.200000) can0 110#04",
    ];
    std::fs::write(&path, lines.join("\n") + "\n").expect("write");
    let mut src = CandumpSource::open(&path).expect("opens");
    let mut got = Vec::new();
    while let Some(ev) = src.next_event().expect("readable") {
        match ev {
            SourceEvent::Frame(rx) => match rx.kind {
                RxKind::Data(f) => got.push((rx.t_ns, f.data()[0])),
                other => panic!("{other:?}"),
            },
            other => panic!("{other:?}"),
        }
    }
    let t = |ms: u64| 1_700_000_000_000_000_000 + ms * 1_000_000;
    assert_eq!(
        got,
        vec![(t(300), 1), (t(100), 2), (t(200), 3), (t(200), 4)]
    );
    let _ = std::fs::remove_dir_all(&dir);
}
