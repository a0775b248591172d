//! The frame every message shares: the 32-byte header (magic, version, type, flags, request
//! id, counts, section lengths), the binary section of raw little-endian arrays and the JSON
//! section, and the size limit.
//!
//! The header's type is a byte here: which bytes are message types is declared with the
//! operations built on the frame (their `MsgType` table), handed down as the frame's type
//! parameter ([`TypeByte`]), so that the frame does not depend on the layer above it.

use super::codes::{malformed, ErrorCode, ProtoError};

/// First four bytes of every message.
pub const MAGIC: [u8; 4] = *b"CLZB";
/// Protocol version spoken by this crate.
pub const VERSION: u16 = 3;
/// Header length \[bytes\].
pub const HEADER_LEN: usize = 32;

/// The message types a header's type byte holds (the operations' `MsgType`).
pub trait TypeByte: Copy {
    /// The type of a byte, `None` for a byte that is none.
    fn from_byte(byte: u8) -> Option<Self>;
    /// The byte of a type.
    fn byte(self) -> u8;
}

/// The fixed header, of message type `T`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header<T> {
    /// Protocol version.
    pub version: u16,
    /// Message type.
    pub msg_type: T,
    /// Flags (meaning per type).
    pub flags: u8,
    /// Request id (echoed by the reply).
    pub request_id: u64,
    /// Number of envs of the arrays.
    pub n: u32,
    /// Observation dimension.
    pub d: u32,
    /// Length of the binary section \[bytes\].
    pub bin_len: u32,
    /// Length of the JSON section \[bytes\].
    pub json_len: u32,
}

/// A decoded message: header and the two sections (borrowed from the input).
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a, T> {
    /// The header.
    pub header: Header<T>,
    /// Binary section.
    pub binary: &'a [u8],
    /// JSON section (UTF-8 not yet checked).
    pub json: &'a [u8],
}

impl<'a, T> Frame<'a, T> {
    /// The JSON section as text.
    pub(super) fn json_str(&self) -> Result<&'a str, ProtoError> {
        std::str::from_utf8(self.json)
            .map_err(|e| malformed(format!("JSON section is not UTF-8: {e}")))
    }

    /// Whether the message has no flags, counts or sections.
    pub(super) fn is_empty(&self) -> bool {
        let h = &self.header;
        h.flags == 0 && h.n == 0 && h.d == 0 && h.bin_len == 0 && h.json_len == 0
    }
}

fn array<const N: usize>(b: &[u8], at: usize) -> [u8; N] {
    let mut a = [0; N];
    a.copy_from_slice(&b[at..at + N]);
    a
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(array(b, at))
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(array(b, at))
}

/// The request id of a message whose first 16 bytes are readable with the right magic, else
/// 0 (what an error reply echoes when the header cannot be read).
pub fn peek_request_id(bytes: &[u8]) -> u64 {
    if bytes.len() >= 16 && bytes[..4] == MAGIC {
        u64_at(bytes, 8)
    } else {
        0
    }
}

/// Splits a message into header and sections, checking magic, version, type (a `T`) and
/// lengths (against the message and against `max_len`).
pub fn decode_frame<T: TypeByte>(bytes: &[u8], max_len: usize) -> Result<Frame<'_, T>, ProtoError> {
    use ErrorCode::*;
    let len = bytes.len();
    if len > max_len {
        return Err(ProtoError::new(
            Oversized,
            format!("message of {len} bytes exceeds the limit of {max_len}"),
        ));
    }
    let magic_len = len.min(4);
    if bytes[..magic_len] != MAGIC[..magic_len] {
        return Err(malformed("bad magic (expected \"CLZB\")"));
    }
    if len < HEADER_LEN {
        return Err(ProtoError::new(
            Truncated,
            format!("message of {len} bytes is shorter than the {HEADER_LEN}-byte header"),
        ));
    }
    let version = u16::from_le_bytes(array(bytes, 4));
    if version != VERSION {
        return Err(ProtoError::new(
            UnsupportedVersion,
            format!("protocol version {version} (this side speaks {VERSION})"),
        ));
    }
    let msg_type = T::from_byte(bytes[6]).ok_or_else(|| {
        ProtoError::new(
            UnknownType,
            format!("unknown message type 0x{:02x}", bytes[6]),
        )
    })?;
    let header = Header {
        version,
        msg_type,
        flags: bytes[7],
        request_id: u64_at(bytes, 8),
        n: u32_at(bytes, 16),
        d: u32_at(bytes, 20),
        bin_len: u32_at(bytes, 24),
        json_len: u32_at(bytes, 28),
    };
    let declared = HEADER_LEN as u64 + u64::from(header.bin_len) + u64::from(header.json_len);
    if declared > max_len as u64 {
        return Err(ProtoError::new(
            Oversized,
            format!("header declares {declared} bytes, over the limit of {max_len}"),
        ));
    }
    let actual = len as u64;
    if declared > actual {
        return Err(ProtoError::new(
            Truncated,
            format!("header declares {declared} bytes, the message has {actual}"),
        ));
    }
    if declared < actual {
        return Err(malformed(format!(
            "{} trailing bytes after the {declared} the header declares",
            actual - declared
        )));
    }
    let bin_end = HEADER_LEN + header.bin_len as usize;
    Ok(Frame {
        header,
        binary: &bytes[HEADER_LEN..bin_end],
        json: &bytes[bin_end..],
    })
}

/// A message being written: the header first, from the declared section lengths, then the
/// sections in order, into one buffer of the final size.
pub(super) struct Writer {
    out: Vec<u8>,
    len: usize,
}

impl Writer {
    /// A message of `(n, d)` whose sections will be `bin_len` and `json_len` bytes.
    pub(super) fn new(
        msg_type: impl TypeByte,
        flags: u8,
        request_id: u64,
        (n, d): (usize, usize),
        bin_len: usize,
        json_len: usize,
    ) -> Self {
        let len = HEADER_LEN + bin_len + json_len;
        let mut out = Vec::with_capacity(len);
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.push(msg_type.byte());
        out.push(flags);
        out.extend_from_slice(&request_id.to_le_bytes());
        for v in [n, d, bin_len, json_len] {
            out.extend_from_slice(&(v as u32).to_le_bytes());
        }
        Self { out, len }
    }

    /// Appends raw bytes.
    pub(super) fn bytes(&mut self, b: &[u8]) {
        self.out.extend_from_slice(b);
    }

    /// Appends `len` zero bytes.
    pub(super) fn zeros(&mut self, len: usize) {
        self.out.resize(self.out.len() + len, 0);
    }

    /// Appends `f32`s.
    pub(super) fn f32s(&mut self, v: &[f32]) {
        self.out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }

    /// Appends `f64`s.
    pub(super) fn f64s(&mut self, v: &[f64]) {
        self.out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }

    /// Appends flags as `u8` 0 or 1.
    pub(super) fn flags(&mut self, v: &[bool]) {
        self.out.extend(v.iter().map(|&b| u8::from(b)));
    }

    /// The message; what was written must be what the header declares.
    pub(super) fn finish(self) -> Vec<u8> {
        debug_assert_eq!(
            self.out.len(),
            self.len,
            "sections disagree with the header"
        );
        self.out
    }
}

/// A message from its parts.
pub fn encode(
    msg_type: impl TypeByte,
    flags: u8,
    request_id: u64,
    n: usize,
    d: usize,
    binary: &[u8],
    json: &[u8],
) -> Vec<u8> {
    let mut w = Writer::new(
        msg_type,
        flags,
        request_id,
        (n, d),
        binary.len(),
        json.len(),
    );
    w.bytes(binary);
    w.bytes(json);
    w.finish()
}

/// A message without flags, counts or body (the spec, snapshot, close and info requests, the
/// close reply).
pub fn encode_empty(msg_type: impl TypeByte, request_id: u64) -> Vec<u8> {
    encode(msg_type, 0, request_id, 0, 0, &[], &[])
}

/// Reads consecutive arrays off a binary section whose length the caller has checked.
pub(super) struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    /// A reader at the start of `section`.
    pub(super) fn new(section: &'a [u8]) -> Self {
        Self(section)
    }

    fn take(&mut self, len: usize) -> &'a [u8] {
        let (head, rest) = self.0.split_at(len);
        self.0 = rest;
        head
    }

    /// `count` `f32`s.
    pub(super) fn f32s(&mut self, count: usize) -> Vec<f32> {
        let b = self.take(4 * count);
        b.chunks_exact(4)
            .map(|c| f32::from_le_bytes(array(c, 0)))
            .collect()
    }

    /// `count` `f64`s.
    pub(super) fn f64s(&mut self, count: usize) -> Vec<f64> {
        let b = self.take(8 * count);
        b.chunks_exact(8)
            .map(|c| f64::from_le_bytes(array(c, 0)))
            .collect()
    }

    /// `count` `u8` flags (nonzero = set).
    pub(super) fn flags(&mut self, count: usize) -> Vec<bool> {
        self.take(count).iter().map(|&b| b != 0).collect()
    }
}

/// All `f32`s of a section whose length is a multiple of 4.
pub(super) fn f32s(section: &[u8]) -> Vec<f32> {
    Reader::new(section).f32s(section.len() / 4)
}
