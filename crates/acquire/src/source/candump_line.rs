//! One line of a candump log to one frame, sans-io: [`parse_line`] takes the line's bytes
//! (without the line break) and returns a [`Record`] or a [`LineError`] saying what is wrong.
//!
//! Layouts accepted, as can-utils and common loggers write them:
//!
//! - `candump -L` (and python-can, `canplayer` input): `(1700000000.000150) can0 110#0011`,
//!   with or without the interface, with ids right-aligned or padded with spaces, an optional
//!   trailing direction `R` / `T`; `ID#R` and `ID#R0` to `ID#R8` remote frames (the requested
//!   length, 0 to 8, as can-utils' `cansend` documents it), `ID#R8_9` to `ID#R8_F` with a raw DLC
//!   above 8; `ID##F0011..` CAN FD with its flags nibble; `ID#..._D` classic frames with a raw
//!   DLC above 8; `.` between bytes.
//! - `candump -ta` / `-td` / `-tz` (the long layout): `(1700000000.000150)  can0  110   [2]  00 11`,
//!   `[NN]` (two digits) for CAN FD, `[0]` to `[8]` before `remote request`, `ERRORFRAME`, the
//!   `-a` ASCII column and the `-x` columns (`RX - -`) after the interface.
//! - A bare `seconds.fraction` first field instead of `(seconds.fraction)`.
//!
//! What candump never writes is refused, not guessed at: `ID#R9` (a remote length above 8,
//! which can-utils itself reads as `ID#R`), a remote request with a CAN FD length column (CAN FD
//! has no remote frames) or with more than 8 bytes.
//!
//! As in can-utils, an id of more than three hex digits is a 29-bit id (so `00000301` is
//! extended and `     301` is not), and a 29-bit id with the `CAN_ERR_FLAG` bit (0x20000000)
//! is an error frame whose low 29 bits are the error class. A line without a timestamp (plain
//! `candump` without `-t`) or with a calendar time (`-tA`, local time) is rejected: the daemon
//! needs the receive time.

use driveby_wire::can::CanFrame;
use thiserror::Error;

/// SocketCAN's error-frame flag in a logged id.
const CAN_ERR_FLAG: u32 = 0x2000_0000;
/// Bits of a 29-bit id.
const EFF_MASK: u32 = 0x1FFF_FFFF;

/// One frame read from a log line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record<'a> {
    /// The logged time, ns (since the UNIX epoch for `-L` / `-ta`, since the log's start or
    /// the previous frame for `-tz` / `-td`).
    pub t_ns: u64,
    /// The interface name, when the line has one.
    pub iface: Option<&'a str>,
    /// What was on the bus.
    pub frame: LoggedFrame,
}

/// What a log line carried.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoggedFrame {
    /// A classic or CAN FD data frame.
    Data(CanFrame),
    /// A remote transmission request.
    Remote {
        /// Identifier without flag bits.
        id: u32,
        /// 29-bit identifier.
        extended: bool,
        /// Requested data length code: the length, 0 to 8, or a raw DLC of 9 to 15 (`R8_9` to
        /// `R8_F`), which requests 8 bytes too.
        dlc: u8,
    },
    /// An error frame; `class` holds the SocketCAN error class bits.
    Error {
        /// Error class bits (`CAN_ERR_*`).
        class: u32,
    },
}

/// Why a line holds no frame.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum LineError {
    /// Nothing but white space (skipped without counting).
    #[error("empty line")]
    Empty,
    /// Longer than the reader accepts; the rest of the line was skipped.
    #[error("line longer than {max} bytes")]
    TooLong {
        /// The limit, bytes.
        max: usize,
    },
    /// No `(seconds.fraction)` first field.
    #[error("no timestamp: expected `(seconds.fraction)` first (log with candump -L or -ta)")]
    NoTimestamp,
    /// The timestamp is not a non-negative decimal number of seconds.
    #[error("bad timestamp `{0}`: expected seconds with up to 9 decimals")]
    BadTimestamp(String),
    /// No `ID#DATA` field and no `ID [N] DATA` columns.
    #[error("no frame: expected `ID#DATA` or `ID [LEN] DATA` after the timestamp")]
    NoFrame,
    /// The id is not 1 to 8 hex digits or too large for its kind.
    #[error("bad CAN id `{0}`")]
    BadId(String),
    /// The data is not hex bytes, or its length is not a CAN or CAN FD length.
    #[error("bad data: {0}")]
    BadData(String),
    /// The interface name is not printable ASCII.
    #[error("interface name is not printable ASCII")]
    BadInterface,
}

/// Parses one candump log line (without its line break; a trailing `\r` is ignored).
pub fn parse_line(line: &[u8]) -> Result<Record<'_>, LineError> {
    let line = line.trim_ascii();
    if line.is_empty() {
        return Err(LineError::Empty);
    }
    let (t_ns, rest) = timestamp(line)?;
    let tokens: Vec<&[u8]> = rest
        .split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
        .collect();
    // The first field that is `ID#...` or a `[LEN]` column decides the layout (a `-a` ASCII
    // column after the data may hold a `#` of its own).
    let pos = tokens
        .iter()
        .position(|t| t.contains(&b'#') || is_length_column(t))
        .ok_or(LineError::NoFrame)?;
    if tokens[pos].contains(&b'#') {
        let iface = if pos > 0 {
            Some(iface(tokens[0])?)
        } else {
            None
        };
        let frame = compact_frame(tokens[pos])?;
        return Ok(Record { t_ns, iface, frame });
    }
    if pos == 0 {
        return Err(LineError::NoFrame);
    }
    let iface = if pos > 1 {
        Some(iface(tokens[0])?)
    } else {
        None
    };
    let frame = long_frame(tokens[pos - 1], tokens[pos], &tokens[pos + 1..])?;
    Ok(Record { t_ns, iface, frame })
}

/// The leading timestamp in ns and the rest of the line.
fn timestamp(line: &[u8]) -> Result<(u64, &[u8]), LineError> {
    let (text, rest) = if line[0] == b'(' {
        let close = line
            .iter()
            .position(|&b| b == b')')
            .ok_or(LineError::NoTimestamp)?;
        (&line[1..close], &line[close + 1..])
    } else {
        let end = line
            .iter()
            .position(|b| b.is_ascii_whitespace())
            .unwrap_or(line.len());
        let first = &line[..end];
        if !first.contains(&b'.') || !first.iter().all(|b| b.is_ascii_digit() || *b == b'.') {
            return Err(LineError::NoTimestamp);
        }
        (first, &line[end..])
    };
    let bad = || LineError::BadTimestamp(String::from_utf8_lossy(text).into_owned());
    let (secs, frac) = match text.iter().position(|&b| b == b'.') {
        Some(dot) => (&text[..dot], &text[dot + 1..]),
        None => (text, &text[text.len()..]),
    };
    let digits = |s: &[u8]| !s.is_empty() && s.iter().all(u8::is_ascii_digit);
    if !digits(secs) || !(frac.is_empty() || digits(frac)) || frac.len() > 9 {
        return Err(bad());
    }
    let mut s: u64 = 0;
    for &d in secs {
        s = s
            .checked_mul(10)
            .and_then(|s| s.checked_add(u64::from(d - b'0')))
            .ok_or_else(bad)?;
    }
    let mut f: u64 = 0;
    for i in 0..9 {
        f = f * 10 + frac.get(i).map_or(0, |&d| u64::from(d - b'0'));
    }
    let t_ns = s
        .checked_mul(1_000_000_000)
        .and_then(|ns| ns.checked_add(f))
        .ok_or_else(bad)?;
    Ok((t_ns, rest))
}

fn iface(token: &[u8]) -> Result<&str, LineError> {
    if !token.iter().all(|b| b.is_ascii_graphic()) {
        return Err(LineError::BadInterface);
    }
    std::str::from_utf8(token).map_err(|_| LineError::BadInterface)
}

fn hex_digit(b: u8) -> Option<u8> {
    char::from(b).to_digit(16).map(|d| d as u8)
}

/// The id field: standard for up to 3 digits, extended (or an error frame) for more.
enum Id {
    Frame { id: u32, extended: bool },
    Error { class: u32 },
}

fn id(text: &[u8]) -> Result<Id, LineError> {
    let bad = || LineError::BadId(String::from_utf8_lossy(text).into_owned());
    if text.is_empty() || text.len() > 8 {
        return Err(bad());
    }
    let mut v: u32 = 0;
    for &b in text {
        v = (v << 4) | u32::from(hex_digit(b).ok_or_else(bad)?);
    }
    if text.len() <= 3 {
        return if v <= 0x7FF {
            Ok(Id::Frame {
                id: v,
                extended: false,
            })
        } else {
            Err(bad())
        };
    }
    if v & CAN_ERR_FLAG != 0 && v & !(CAN_ERR_FLAG | EFF_MASK) == 0 {
        return Ok(Id::Error {
            class: v & EFF_MASK,
        });
    }
    if v > EFF_MASK {
        return Err(bad());
    }
    Ok(Id::Frame {
        id: v,
        extended: true,
    })
}

/// Hex bytes, `.` allowed between them; at most 64.
fn hex_bytes(text: &[u8], out: &mut [u8; 64]) -> Result<usize, LineError> {
    let mut n = 0;
    let mut it = text.iter().copied().filter(|&b| b != b'.');
    while let Some(hi) = it.next() {
        let lo = it
            .next()
            .ok_or_else(|| LineError::BadData("odd number of hex digits".to_owned()))?;
        let (Some(h), Some(l)) = (hex_digit(hi), hex_digit(lo)) else {
            return Err(LineError::BadData(format!(
                "`{}` is not a hex byte",
                String::from_utf8_lossy(&[hi, lo])
            )));
        };
        if n == out.len() {
            return Err(LineError::BadData("more than 64 bytes".to_owned()));
        }
        out[n] = (h << 4) | l;
        n += 1;
    }
    Ok(n)
}

fn data_frame(id: Id, fd: bool, bytes: &[u8]) -> Result<LoggedFrame, LineError> {
    match id {
        Id::Error { class } => Ok(LoggedFrame::Error { class }),
        Id::Frame { id, extended } => CanFrame::new(id, extended, fd, bytes)
            .map(LoggedFrame::Data)
            .map_err(|e| LineError::BadData(e.to_string())),
    }
}

/// `ID#DATA`, `ID#R[DLC]`, `ID##FDATA`, `ID#DATA_D`.
fn compact_frame(token: &[u8]) -> Result<LoggedFrame, LineError> {
    let hash = token
        .iter()
        .position(|&b| b == b'#')
        .ok_or(LineError::NoFrame)?;
    let id = id(&token[..hash])?;
    let mut data = &token[hash + 1..];
    let mut buf = [0u8; 64];
    if let Some(rest) = data.strip_prefix(b"#") {
        // CAN FD: one flags nibble (BRS, ESI), then the data.
        let (&flags, rest) = rest
            .split_first()
            .ok_or_else(|| LineError::BadData("CAN FD frame without its flags nibble".into()))?;
        if hex_digit(flags).is_none() {
            return Err(LineError::BadData(
                "CAN FD flags are not a hex digit".into(),
            ));
        }
        let n = hex_bytes(rest, &mut buf)?;
        return data_frame(id, true, &buf[..n]);
    }
    if let Some(rest) = data.strip_prefix(b"R").or_else(|| data.strip_prefix(b"r")) {
        let dlc = match rest {
            [] => 0,
            [d] => match hex_digit(*d) {
                Some(n) if n <= 8 => n,
                Some(n) => {
                    return Err(LineError::BadData(format!(
                        "remote frame length {n:X} is above 8 (a raw DLC of 9 to F is written \
                         `R8_9` to `R8_F`)"
                    )));
                }
                None => {
                    return Err(LineError::BadData(
                        "remote frame length is not a digit 0 to 8".into(),
                    ));
                }
            },
            [b'8', b'_', d] => match hex_digit(*d) {
                Some(n) if n > 8 => n,
                _ => {
                    return Err(LineError::BadData(
                        "`R8_` must be followed by a raw DLC of 9 to F".into(),
                    ));
                }
            },
            _ => return Err(LineError::BadData("remote frame carries data".into())),
        };
        return match id {
            Id::Error { class } => Ok(LoggedFrame::Error { class }),
            Id::Frame { id, extended } => Ok(LoggedFrame::Remote { id, extended, dlc }),
        };
    }
    if let Some(us) = data.iter().position(|&b| b == b'_') {
        // A raw DLC of 9..15 on an 8-byte classic frame (len8_dlc): the data is what counts.
        let code = &data[us + 1..];
        if code.len() != 1 || hex_digit(code[0]).is_none_or(|c| c < 9) {
            return Err(LineError::BadData(
                "`_` must be followed by a DLC of 9 to F".into(),
            ));
        }
        data = &data[..us];
    }
    let n = hex_bytes(data, &mut buf)?;
    data_frame(id, false, &buf[..n])
}

/// `[N]` (classic) or `[NN]` (CAN FD).
fn is_length_column(t: &[u8]) -> bool {
    t.len() >= 3
        && t.len() <= 4
        && t[0] == b'['
        && t[t.len() - 1] == b']'
        && t[1..t.len() - 1].iter().all(u8::is_ascii_digit)
}

/// `ID [LEN] B0 B1 ...` with `remote request`, `ERRORFRAME` or an ASCII column after the data.
fn long_frame(id_text: &[u8], len: &[u8], rest: &[&[u8]]) -> Result<LoggedFrame, LineError> {
    let id = id(id_text)?;
    let digits = &len[1..len.len() - 1];
    let fd = digits.len() == 2;
    let n = digits
        .iter()
        .fold(0usize, |acc, &d| acc * 10 + usize::from(d - b'0'));
    if rest.first() == Some(&b"remote".as_slice()) {
        if fd || n > 8 {
            return Err(LineError::BadData(format!(
                "remote request with the length column {}: classic CAN requests 0 to 8 bytes and \
                 CAN FD has no remote frames",
                String::from_utf8_lossy(len)
            )));
        }
        return match id {
            Id::Error { class } => Ok(LoggedFrame::Error { class }),
            Id::Frame { id, extended } => Ok(LoggedFrame::Remote {
                id,
                extended,
                dlc: u8::try_from(n).unwrap_or(8),
            }),
        };
    }
    if rest.len() < n {
        return Err(LineError::BadData(format!(
            "length column says {n} bytes, {} follow",
            rest.len()
        )));
    }
    let mut buf = [0u8; 64];
    if n > buf.len() {
        return Err(LineError::BadData("more than 64 bytes".to_owned()));
    }
    for (dst, tok) in buf.iter_mut().zip(&rest[..n]) {
        let mut one = [0u8; 64];
        if tok.len() != 2 || hex_bytes(tok, &mut one)? != 1 {
            return Err(LineError::BadData(format!(
                "`{}` is not a hex byte",
                String::from_utf8_lossy(tok)
            )));
        }
        *dst = one[0];
    }
    data_frame(id, fd, &buf[..n])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(line: &str) -> (u64, Option<&str>, CanFrame) {
        match parse_line(line.as_bytes()) {
            Ok(Record {
                t_ns,
                iface,
                frame: LoggedFrame::Data(f),
            }) => (t_ns, iface, f),
            other => panic!("{line}: {other:?}"),
        }
    }

    #[test]
    fn compact_layouts() {
        let (t, i, f) = data("(1700000000.000150) can0 110#0011");
        assert_eq!((t, i), (1_700_000_000_000_150_000, Some("can0")));
        assert_eq!(
            (f.id, f.extended, f.fd, f.data()),
            (0x110, false, false, &[0, 0x11][..])
        );
        let (t, i, f) = data("(143.783033) can1      301#AB");
        assert_eq!(
            (t, i, f.id, f.extended),
            (143_783_033_000, Some("can1"), 0x301, false)
        );
        let (_, i, f) = data("(1.5) 00000301#");
        assert_eq!(
            (i, f.id, f.extended, f.data().len()),
            (None, 0x301, true, 0)
        );
        let (_, _, f) = data("(1.0) can0 123##3112233\r");
        assert_eq!((f.fd, f.data()), (true, &[0x11, 0x22, 0x33][..]));
        let (_, _, f) = data("(1.0) can0 123#11.22.33 R");
        assert_eq!(f.data(), &[0x11, 0x22, 0x33]);
        let (_, _, f) = data("(1.0) can0 123#1122334455667788_E");
        assert_eq!(f.data().len(), 8);
        let (t, _, _) = data("1.25 can0 123#");
        assert_eq!(t, 1_250_000_000);
    }

    #[test]
    fn long_layouts() {
        let (_, i, f) = data("(1700000000.000150)  can0  110   [2]  00 11   '..'");
        assert_eq!((i, f.id, f.data()), (Some("can0"), 0x110, &[0, 0x11][..]));
        let (_, i, f) = data("(0.1)  can0  RX - -  18FEF100   [08]  FF 00 14 FF FF FF FF FF");
        assert_eq!(
            (i, f.extended, f.fd, f.data().len()),
            (Some("can0"), true, true, 8)
        );
        let remote = parse_line(b"(0.1)  can0  123   [4]  remote request").map(|r| r.frame);
        assert_eq!(
            remote,
            Ok(LoggedFrame::Remote {
                id: 0x123,
                extended: false,
                dlc: 4
            })
        );
        let err = parse_line(b"(0.1)  can0  20000040   [8]  00 00 00 00 00 00 00 00   ERRORFRAME");
        assert_eq!(err.map(|r| r.frame), Ok(LoggedFrame::Error { class: 0x40 }));
    }

    #[test]
    fn mutated_lines_never_panic() {
        // A deterministic stand-in for the fuzz target: every byte of valid lines replaced,
        // deleted or duplicated, plus truncations.
        let seeds: [&[u8]; 4] = [
            b"(1700000000.000150) can0 118##1000102030405060708090A0B0C0D0E0F",
            b"(0.1)  can0  RX - -  18FEF100   [08]  FF 00 14 FF FF FF FF FF",
            b"(1.0) can0 123#R5 T",
            b"(0.1)  can0  20000040   [8]  00 00 00 00 00 00 00 00   ERRORFRAME",
        ];
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        const TABLE: &[u8] = b" ()#[].R_0123456789ABCDEFxz\xff";
        let mut parsed = 0;
        for seed in seeds {
            for cut in 0..=seed.len() {
                let _ = parse_line(&seed[..cut]);
            }
            for _ in 0..2000 {
                let mut line = seed.to_vec();
                for _ in 0..1 + next() % 3 {
                    let at = (next() % line.len() as u64) as usize;
                    let byte = TABLE[(next() % TABLE.len() as u64) as usize];
                    match next() % 3 {
                        0 => line[at] = byte,
                        1 => {
                            line.remove(at);
                        }
                        _ => line.insert(at, byte),
                    }
                    if line.is_empty() {
                        line.push(b'(');
                    }
                }
                parsed += usize::from(parse_line(&line).is_ok());
            }
        }
        assert!(parsed > 0, "some mutations still parse");
    }

    #[test]
    fn special_frames_and_errors() {
        assert_eq!(
            parse_line(b"(1.0) can0 123#R5").map(|r| r.frame),
            Ok(LoggedFrame::Remote {
                id: 0x123,
                extended: false,
                dlc: 5
            })
        );
        assert_eq!(
            parse_line(b"(1.0) can0 20000004#0004000000000000").map(|r| r.frame),
            Ok(LoggedFrame::Error { class: 4 })
        );
        assert_eq!(parse_line(b"   \t"), Err(LineError::Empty));
        assert_eq!(parse_line(b"can0 123#00"), Err(LineError::NoTimestamp));
        assert!(matches!(
            parse_line(b"(2024-01-01 10:00:00.000000) can0 123#00"),
            Err(LineError::BadTimestamp(_))
        ));
        assert!(matches!(
            parse_line(b"(1.0) can0 800#00"),
            Err(LineError::BadId(_))
        ));
        assert!(matches!(
            parse_line(b"(1.0) can0 40000000#00"),
            Err(LineError::BadId(_))
        ));
        assert!(matches!(
            parse_line(b"(1.0) can0 123#0"),
            Err(LineError::BadData(_))
        ));
        assert!(matches!(
            parse_line(b"(1.0) can0 123#zz"),
            Err(LineError::BadData(_))
        ));
        assert!(matches!(
            parse_line(b"(1.0) can0 123#001122334455667788"),
            Err(LineError::BadData(_))
        ));
        assert_eq!(parse_line(b"(1.0) can0 nothing"), Err(LineError::NoFrame));
        assert_eq!(
            parse_line(b"(1.0) c\xffn0 123#00"),
            Err(LineError::BadInterface)
        );
        assert!(matches!(
            parse_line(b"(99999999999999999999.0) can0 123#00"),
            Err(LineError::BadTimestamp(_))
        ));
    }
}
