//! A raw CAN or CAN FD frame as it crosses the bus: identifier, id kind and up to 64 data bytes.
//!
//! Fixed-size storage keeps the codec free of heap allocations per frame.

use super::error::CodecError;

/// Largest payload of any frame (CAN FD).
pub const MAX_FRAME_LEN: usize = 64;
/// Largest payload of a classic CAN frame.
pub const CLASSIC_MAX_LEN: usize = 8;
/// CAN FD payload lengths above 8 bytes come in these sizes only.
const FD_LENGTHS: [usize; 7] = [12, 16, 20, 24, 32, 48, 64];

/// One frame: `id` is the 11-bit or 29-bit identifier without flag bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CanFrame {
    /// Identifier without flag bits (11 bits when `extended` is false, 29 bits otherwise).
    pub id: u32,
    /// 29-bit identifier.
    pub extended: bool,
    /// Sent as a CAN FD frame.
    pub fd: bool,
    len: u8,
    data: [u8; MAX_FRAME_LEN],
}

impl CanFrame {
    /// Builds a frame, checking the id range and that `data` is a valid classic or FD length.
    pub fn new(id: u32, extended: bool, fd: bool, data: &[u8]) -> Result<Self, CodecError> {
        let id_max = if extended { 0x1FFF_FFFF } else { 0x7FF };
        if id > id_max {
            return Err(CodecError::IdOutOfRange { id, extended });
        }
        let len = data.len();
        let len_ok = if fd {
            len <= CLASSIC_MAX_LEN || FD_LENGTHS.contains(&len)
        } else {
            len <= CLASSIC_MAX_LEN
        };
        if !len_ok {
            return Err(CodecError::InvalidFrameLength { id, fd, len });
        }
        let mut buf = [0u8; MAX_FRAME_LEN];
        buf[..len].copy_from_slice(data);
        Ok(Self {
            id,
            extended,
            fd,
            // `len` is at most 64 here.
            len: len as u8,
            data: buf,
        })
    }

    /// The payload bytes.
    pub fn data(&self) -> &[u8] {
        &self.data[..usize::from(self.len)]
    }

    /// Payload as lowercase hex without separators (the `/can/frames` `data_hex` field).
    pub fn data_hex(&self) -> String {
        hex_encode(self.data())
    }
}

/// Lowercase hex of `bytes`, two digits per byte.
pub fn hex_encode(bytes: &[u8]) -> String {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        s.push(char::from(DIGITS[usize::from(b >> 4)]));
        s.push(char::from(DIGITS[usize::from(b & 0x0F)]));
    }
    s
}

/// Parses hex written by [`hex_encode`] (either case); `None` on odd length or a non-hex digit.
pub fn hex_decode(text: &str) -> Option<Vec<u8>> {
    let bytes = text.as_bytes();
    if !bytes.len().is_multiple_of(2) {
        return None;
    }
    let digit = |c: u8| char::from(c).to_digit(16).map(|d| d as u8);
    bytes
        .chunks_exact(2)
        .map(|pair| Some((digit(pair[0])? << 4) | digit(pair[1])?))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_lengths_and_ids() {
        assert!(CanFrame::new(0x7FF, false, false, &[0; 8]).is_ok());
        assert!(CanFrame::new(0x800, false, false, &[]).is_err());
        assert!(CanFrame::new(0x1FFF_FFFF, true, false, &[]).is_ok());
        assert!(CanFrame::new(0x110, false, false, &[0; 9]).is_err());
        assert!(CanFrame::new(0x110, false, true, &[0; 13]).is_err());
        assert!(CanFrame::new(0x110, false, true, &[0; 64]).is_ok());
    }

    #[test]
    fn hex_round_trip() {
        let f = CanFrame::new(1, false, false, &[0x00, 0xAB, 0x7f]).expect("valid frame");
        assert_eq!(f.data_hex(), "00ab7f");
        assert_eq!(hex_decode("00AB7f"), Some(vec![0x00, 0xAB, 0x7F]));
        assert_eq!(hex_decode("0"), None);
        assert_eq!(hex_decode("zz"), None);
    }
}
