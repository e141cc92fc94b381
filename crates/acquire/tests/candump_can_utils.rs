//! Remote and CAN FD candump lines read as can-utils reads them: its `log2long` (the same
//! `parse_canframe` as `cansend` and `canplayer`) turns each compact line into the long layout,
//! and the parser must find the same id, kind, length and bytes in both, or refuse a line
//! candump never writes. can-utils is an independent implementation: tests/setup.sh installs
//! it (Debian's can-utils) for the vcan stage.

use std::io::Write;
use std::process::{Command, Stdio};

use driveby_acquire::source::candump::{LineError, LoggedFrame, parse_line};

/// can-utils' long layout of each line, in order (`log2long` stops at the first line it
/// cannot read, so only lines it reads are handed in).
fn log2long(lines: &[String]) -> Vec<String> {
    let (long, stderr) = run_log2long(lines);
    assert_eq!(
        long.len(),
        lines.len(),
        "log2long read {} of {} lines (stderr: {stderr})",
        long.len(),
        lines.len(),
    );
    long
}

/// What `log2long` prints for the lines, and its standard error.
fn run_log2long(lines: &[String]) -> (Vec<String>, String) {
    let mut child = Command::new("log2long")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run can-utils' log2long ({e}): run tests/setup.sh"));
    let mut stdin = child.stdin.take().expect("log2long stdin");
    stdin
        .write_all((lines.join("\n") + "\n").as_bytes())
        .expect("write to log2long");
    drop(stdin);
    let out = child.wait_with_output().expect("log2long runs");
    let text = String::from_utf8(out.stdout).expect("log2long writes ASCII");
    let long = text.lines().map(str::to_owned).collect();
    (long, String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The id, whether it is 29-bit, the length and the bytes of a long line, read from its
/// columns directly: `(t)  iface  ID  [N]  B0 B1 ...` or `... [N]  remote request`.
fn columns(long: &str) -> (u32, bool, usize, Option<Vec<u8>>) {
    let t: Vec<&str> = long.split_whitespace().collect();
    let id = u32::from_str_radix(t[2], 16).expect("hex id");
    let n: usize = t[3]
        .trim_matches(|c| c == '[' || c == ']')
        .parse()
        .expect("length");
    if t.get(4) == Some(&"remote") {
        return (id, t[2].len() == 8, n, None);
    }
    let bytes = t[4..4 + n]
        .iter()
        .map(|b| u8::from_str_radix(b, 16).expect("hex byte"))
        .collect();
    (id, t[2].len() == 8, n, Some(bytes))
}

#[test]
fn remote_requests_have_the_length_can_utils_reads() {
    let mut lines = Vec::new();
    for id in ["123", "7FF", "00000123", "1FFFFFFF"] {
        lines.push(format!("(1.000000) can0 {id}#R"));
        lines.push(format!("(1.000000) can0 {id}#r"));
        for len in 0..=8 {
            lines.push(format!("(1.000000) can0 {id}#R{len}"));
        }
        // A raw DLC above 8 (can-utils from 2021 on writes it so; older ones read the length).
        for raw in ["9", "C", "F"] {
            lines.push(format!("(1.000000) can0 {id}#R8_{raw}"));
        }
    }
    let long = log2long(&lines);
    for (line, long) in lines.iter().zip(&long) {
        let (id, extended, n, bytes) = columns(long);
        assert_eq!(
            bytes, None,
            "{line}: can-utils reads a remote request: {long}"
        );
        let expected = |dlc: u8| LoggedFrame::Remote { id, extended, dlc };
        let ours = parse_line(line.as_bytes()).map(|r| r.frame);
        let requested = match ours {
            Ok(LoggedFrame::Remote { dlc, .. }) => usize::from(dlc.min(8)),
            ref other => panic!("{line}: {other:?}"),
        };
        assert_eq!(requested, n, "{line}: can-utils reads [{n}]: {long}");
        let raw = line.split("_").nth(1).map(|d| u8::from_str_radix(d, 16));
        let dlc = raw.map_or(n as u8, |d| d.expect("hex"));
        assert_eq!(ours, Ok(expected(dlc)), "{line}");
        // And can-utils' own long layout of it reads the same.
        let back = parse_line(long.as_bytes()).map(|r| r.frame);
        assert_eq!(back, Ok(expected(n as u8)), "{long}");
    }
}

#[test]
fn a_remote_length_above_8_is_refused_not_read_as_its_digit() {
    // can-utils documents `R{len}` with len 0 to 8 and never writes more; it reads `R9` to `RF`
    // as a request for nothing, so taking the digit as the length (9 to 15) was wrong, and
    // guessing 0 would hide a log that is not candump's.
    let lines: Vec<String> = ["9", "A", "F"]
        .iter()
        .map(|d| format!("(1.000000) can0 123#R{d}"))
        .collect();
    for (line, long) in lines.iter().zip(log2long(&lines)) {
        assert_eq!(columns(&long), (0x123, false, 0, None), "{line}: {long}");
        match parse_line(line.as_bytes()) {
            Err(LineError::BadData(why)) => {
                assert!(why.contains("above 8"), "{line}: {why}");
            }
            other => panic!("{line}: {other:?}"),
        }
    }
    // The raw form only after a length of 8, and only 9 to F.
    for bad in [
        "(1.0) can0 123#R5_9",
        "(1.0) can0 123#R8_8",
        "(1.0) can0 123#R8_",
        "(1.0) can0 123#R8_G",
        "(1.0) can0 123#R88",
    ] {
        assert!(
            matches!(parse_line(bad.as_bytes()), Err(LineError::BadData(_))),
            "{bad}: {:?}",
            parse_line(bad.as_bytes())
        );
    }
    // Nor in the long layout: at most [8], and CAN FD (a two-digit column) has no remote frames.
    for bad in [
        "(1.0)  can0  123   [9]  remote request",
        "(1.0)  can0  123  [08]  remote request",
        "(1.0)  can0  123  [64]  remote request",
    ] {
        match parse_line(bad.as_bytes()) {
            Err(LineError::BadData(why)) => assert!(why.contains("remote"), "{bad}: {why}"),
            other => panic!("{bad}: {other:?}"),
        }
    }
}

#[test]
fn fd_frames_have_the_bytes_can_utils_reads() {
    let mut lines = Vec::new();
    for (i, len) in [0usize, 1, 7, 8, 12, 16, 20, 24, 32, 48, 64]
        .into_iter()
        .enumerate()
    {
        let data: String = (0..len)
            .map(|b| format!("{:02X}", (b * 7 + i) % 256))
            .collect();
        let flags = ["0", "1", "2", "3", "F"][i % 5];
        let id = if i % 2 == 0 { "1A2" } else { "18FEF100" };
        lines.push(format!("(2.000000) can0 {id}##{flags}{data}"));
    }
    // With `.` between bytes too, as `candump -L` never writes but cansend takes.
    lines.push("(2.000000) can0 123##1AA.BB.CC.DD.EE.FF.00.11.22.33.44.55".to_owned());
    let long = log2long(&lines);
    for (line, long) in lines.iter().zip(&long) {
        let (id, extended, n, bytes) = columns(long);
        let bytes = bytes.expect("a data frame");
        assert_eq!(bytes.len(), n, "{long}");
        match parse_line(line.as_bytes()).map(|r| r.frame) {
            Ok(LoggedFrame::Data(f)) => {
                assert_eq!((f.id, f.extended, f.fd), (id, extended, true), "{line}");
                assert_eq!(f.data(), &bytes[..], "{line}");
            }
            other => panic!("{line}: {other:?}"),
        }
        // can-utils' long layout of an FD frame has a two-digit length column: FD again.
        match parse_line(long.as_bytes()).map(|r| r.frame) {
            Ok(LoggedFrame::Data(f)) => {
                assert_eq!((f.id, f.fd, f.data()), (id, true, &bytes[..]), "{long}");
            }
            other => panic!("{long}: {other:?}"),
        }
    }
    // Lengths can-utils' parser takes but no CAN FD frame has (the kernel carries only
    // 0-8, 12, 16, 20, 24, 32, 48, 64; cansend pads them): refused as bad data.
    for len in [9usize, 13, 63] {
        let line = format!("(2.0) can0 123##1{}", "00".repeat(len));
        assert_eq!(
            log2long(std::slice::from_ref(&line)).len(),
            1,
            "can-utils reads {line}"
        );
        assert!(
            matches!(parse_line(line.as_bytes()), Err(LineError::BadData(_))),
            "{line}: {:?}",
            parse_line(line.as_bytes())
        );
    }
    // No flags nibble, or a remote FD frame: can-utils refuses them and so does the parser.
    for bad in [
        "(2.0) can0 123##",
        "(2.0) can0 123##R",
        "(2.0) can0 123##1R",
    ] {
        let (long, _) = run_log2long(&[bad.to_owned()]);
        assert!(long.is_empty(), "can-utils reads {bad}: {long:?}");
        assert!(parse_line(bad.as_bytes()).is_err(), "{bad}");
    }
}
