//! The wire protocol (version 1), specified in `PROTOCOL.md`: a 32-byte little-endian header,
//! a binary section of raw little-endian arrays, then a UTF-8 JSON section.
//!
//! ```text
//! offset size  field
//!      0    4  magic "CLZB"
//!      4    2  version (u16) = 1
//!      6    1  message type (u8)
//!      7    1  flags (u8, per type)
//!      8    8  request id (u64)
//!     16    4  n: number of envs of the arrays (u32)
//!     20    4  d: observation dimension (u32)
//!     24    4  binary length (u32)
//!     28    4  JSON length (u32)
//!     32    …  binary section, then JSON section; nothing after
//! ```
//!
//! Everything here is pure (no I/O) and total: decoders return a [`ProtoError`] with an
//! [`ErrorCode`] for every input, never panic.

use serde::{Deserialize, Serialize};
use std::fmt;

/// First four bytes of every message.
pub const MAGIC: [u8; 4] = *b"CLZB";
/// Protocol version spoken by this crate.
pub const VERSION: u16 = 1;
/// Header length [bytes].
pub const HEADER_LEN: usize = 32;

/// Reset request flag: the binary section holds a `u8[n]` mask.
pub const RESET_HAS_MASK: u8 = 0x01;
/// Step reply flag: the binary section holds final observations `f32[n·d]`.
pub const STEP_HAS_FINAL_OBS: u8 = 0x01;
/// Step reply flag (residual mode): the binary section holds the baseline currents and the
/// clamp-load references, `f64[n]` each.
pub const STEP_HAS_RESIDUAL: u8 = 0x02;

/// Message types. A reply has the type of its request with the high bit set, or `Error`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum MsgType {
    /// Open a session (server key `…/open`).
    Open = 0x01,
    /// Reset envs of a session.
    Reset = 0x02,
    /// Step all envs of a session.
    Step = 0x03,
    /// Spaces, options, protocol version of a session.
    Spec = 0x04,
    /// Complete state of a session.
    Snapshot = 0x05,
    /// Put a session back to a snapshot.
    Restore = 0x06,
    /// Close a session.
    Close = 0x07,
    /// Server information (server key `…/info`).
    Info = 0x08,
    /// Reply to `Open`.
    OpenOk = 0x81,
    /// Reply to `Reset`.
    ResetOk = 0x82,
    /// Reply to `Step`.
    StepOk = 0x83,
    /// Reply to `Spec`.
    SpecOk = 0x84,
    /// Reply to `Snapshot`.
    SnapshotOk = 0x85,
    /// Reply to `Restore`.
    RestoreOk = 0x86,
    /// Reply to `Close`.
    CloseOk = 0x87,
    /// Reply to `Info`.
    InfoOk = 0x88,
    /// Error reply to any request.
    Error = 0xFF,
}

impl MsgType {
    /// The type of a byte, if any.
    pub fn from_u8(b: u8) -> Option<Self> {
        use MsgType::*;
        Some(match b {
            0x01 => Open,
            0x02 => Reset,
            0x03 => Step,
            0x04 => Spec,
            0x05 => Snapshot,
            0x06 => Restore,
            0x07 => Close,
            0x08 => Info,
            0x81 => OpenOk,
            0x82 => ResetOk,
            0x83 => StepOk,
            0x84 => SpecOk,
            0x85 => SnapshotOk,
            0x86 => RestoreOk,
            0x87 => CloseOk,
            0x88 => InfoOk,
            0xFF => Error,
            _ => return None,
        })
    }

    /// Whether a client sends this type.
    pub fn is_request(self) -> bool {
        (self as u8) < 0x80
    }

    /// The success reply of a request type (itself for a reply type).
    pub fn reply(self) -> Self {
        Self::from_u8(self as u8 | 0x80).unwrap_or(MsgType::Error)
    }

    /// The last key chunk of a request type (`open`, `step`, …).
    pub fn op(self) -> &'static str {
        use MsgType::*;
        match self {
            Open | OpenOk => "open",
            Reset | ResetOk => "reset",
            Step | StepOk => "step",
            Spec | SpecOk => "spec",
            Snapshot | SnapshotOk => "snapshot",
            Restore | RestoreOk => "restore",
            Close | CloseOk => "close",
            Info | InfoOk => "info",
            Error => "error",
        }
    }

    /// The request type of a key chunk.
    pub fn from_op(op: &str) -> Option<Self> {
        use MsgType::*;
        Some(match op {
            "open" => Open,
            "reset" => Reset,
            "step" => Step,
            "spec" => Spec,
            "snapshot" => Snapshot,
            "restore" => Restore,
            "close" => Close,
            "info" => Info,
            _ => return None,
        })
    }

    /// Whether the request is addressed to the server (`…/<server>/<op>`) rather than to a
    /// session (`…/<server>/<session>/<op>`).
    pub fn is_server_op(self) -> bool {
        matches!(self, MsgType::Open | MsgType::Info)
    }
}

/// Error codes of an error reply (PROTOCOL.md § Errors).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u16)]
pub enum ErrorCode {
    /// The message does not follow the layout (bad magic, trailing bytes, bad JSON, bad
    /// flags, type and key disagree, …).
    Malformed = 1,
    /// The message is shorter than its header says.
    Truncated = 2,
    /// The message (or what its header declares) exceeds the server's size limit.
    Oversized = 3,
    /// Unknown message type or key operation, or a reply type sent as a request.
    UnknownType = 4,
    /// Protocol version not spoken by the server.
    UnsupportedVersion = 5,
    /// No session with this id on this server.
    UnknownSession = 6,
    /// Request id not the next one of the session, or step before the first reset.
    OutOfOrder = 7,
    /// The environment rejected an argument (bad config field, wrong number of actions,
    /// NaN action, bad snapshot, …).
    InvalidArgument = 8,
    /// A server limit (sessions, envs per session) would be exceeded.
    LimitExceeded = 9,
    /// The session's request queue is full.
    Busy = 10,
    /// A server fault (a bug): the request was not executed.
    Internal = 11,
}

impl ErrorCode {
    /// The code of a number.
    pub fn from_u16(c: u16) -> Option<Self> {
        use ErrorCode::*;
        Some(match c {
            1 => Malformed,
            2 => Truncated,
            3 => Oversized,
            4 => UnknownType,
            5 => UnsupportedVersion,
            6 => UnknownSession,
            7 => OutOfOrder,
            8 => InvalidArgument,
            9 => LimitExceeded,
            10 => Busy,
            11 => Internal,
            _ => return None,
        })
    }

    /// Snake-case name, as in the error reply's JSON.
    pub fn name(self) -> &'static str {
        use ErrorCode::*;
        match self {
            Malformed => "malformed",
            Truncated => "truncated",
            Oversized => "oversized",
            UnknownType => "unknown_type",
            UnsupportedVersion => "unsupported_version",
            UnknownSession => "unknown_session",
            OutOfOrder => "out_of_order",
            InvalidArgument => "invalid_argument",
            LimitExceeded => "limit_exceeded",
            Busy => "busy",
            Internal => "internal",
        }
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.name(), *self as u16)
    }
}

/// A protocol-level error: what an error reply carries.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProtoError {
    /// The code.
    pub code: ErrorCode,
    /// Human-readable message.
    pub message: String,
}

impl ProtoError {
    /// An error of `code`.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
}

impl fmt::Display for ProtoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.code, self.message)
    }
}

impl std::error::Error for ProtoError {}

fn err(code: ErrorCode, message: impl Into<String>) -> ProtoError {
    ProtoError::new(code, message)
}

/// The fixed header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// Protocol version.
    pub version: u16,
    /// Message type.
    pub msg_type: MsgType,
    /// Flags (meaning per type).
    pub flags: u8,
    /// Request id (echoed by the reply).
    pub request_id: u64,
    /// Number of envs of the arrays.
    pub n: u32,
    /// Observation dimension.
    pub d: u32,
    /// Length of the binary section [bytes].
    pub bin_len: u32,
    /// Length of the JSON section [bytes].
    pub json_len: u32,
}

/// A decoded message: header and the two sections (borrowed from the input).
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// The header.
    pub header: Header,
    /// Binary section.
    pub binary: &'a [u8],
    /// JSON section (UTF-8 not yet checked).
    pub json: &'a [u8],
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut a = [0; 4];
    a.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(a)
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut a = [0; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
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

/// Splits a message into header and sections, checking magic, version, type and lengths
/// (against the message and against `max_len`).
pub fn decode_frame(bytes: &[u8], max_len: usize) -> Result<Frame<'_>, ProtoError> {
    use ErrorCode::*;
    if bytes.len() > max_len {
        return Err(err(
            Oversized,
            format!(
                "message of {} bytes exceeds the limit of {max_len}",
                bytes.len()
            ),
        ));
    }
    let magic_len = bytes.len().min(4);
    if bytes[..magic_len] != MAGIC[..magic_len] {
        return Err(err(Malformed, "bad magic (expected \"CLZB\")"));
    }
    if bytes.len() < HEADER_LEN {
        return Err(err(
            Truncated,
            format!(
                "message of {} bytes is shorter than the {HEADER_LEN}-byte header",
                bytes.len()
            ),
        ));
    }
    let version = u16_at(bytes, 4);
    if version != VERSION {
        return Err(err(
            UnsupportedVersion,
            format!("protocol version {version} (this side speaks {VERSION})"),
        ));
    }
    let msg_type = MsgType::from_u8(bytes[6]).ok_or_else(|| {
        err(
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
        return Err(err(
            Oversized,
            format!("header declares {declared} bytes, over the limit of {max_len}"),
        ));
    }
    let actual = bytes.len() as u64;
    if declared > actual {
        return Err(err(
            Truncated,
            format!("header declares {declared} bytes, the message has {actual}"),
        ));
    }
    if declared < actual {
        return Err(err(
            Malformed,
            format!(
                "{} trailing bytes after the {declared} the header declares",
                actual - declared
            ),
        ));
    }
    let bin_end = HEADER_LEN + header.bin_len as usize;
    Ok(Frame {
        header,
        binary: &bytes[HEADER_LEN..bin_end],
        json: &bytes[bin_end..],
    })
}

/// A header for sections of the given lengths.
fn header(
    msg_type: MsgType,
    flags: u8,
    request_id: u64,
    (n, d): (usize, usize),
    bin_len: usize,
    json_len: usize,
) -> Header {
    Header {
        version: VERSION,
        msg_type,
        flags,
        request_id,
        n: n as u32,
        d: d as u32,
        bin_len: bin_len as u32,
        json_len: json_len as u32,
    }
}

/// Writes a header.
fn write_header(out: &mut Vec<u8>, h: Header) {
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&h.version.to_le_bytes());
    out.push(h.msg_type as u8);
    out.push(h.flags);
    out.extend_from_slice(&h.request_id.to_le_bytes());
    for v in [h.n, h.d, h.bin_len, h.json_len] {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// A message from its parts.
pub fn encode(
    msg_type: MsgType,
    flags: u8,
    request_id: u64,
    n: usize,
    d: usize,
    binary: &[u8],
    json: &[u8],
) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + binary.len() + json.len());
    write_header(
        &mut out,
        header(
            msg_type,
            flags,
            request_id,
            (n, d),
            binary.len(),
            json.len(),
        ),
    );
    out.extend_from_slice(binary);
    out.extend_from_slice(json);
    out
}

fn put_f32s(out: &mut Vec<u8>, v: &[f32]) {
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

fn put_f64s(out: &mut Vec<u8>, v: &[f64]) {
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

fn f32s(b: &[u8]) -> Vec<f32> {
    b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn f64s(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8)
        .map(|c| {
            let mut a = [0; 8];
            a.copy_from_slice(c);
            f64::from_le_bytes(a)
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Requests

/// The JSON of an open request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenRequest {
    /// Number of envs of the session.
    pub num_envs: u64,
    /// Seed of the session's generators.
    #[serde(default)]
    pub seed: u64,
    /// Env `i` of the session draws from the random stream `(seed, stream_offset + i)`: a
    /// shard holding envs `a..a + m` of a vector passes `a` (PROTOCOL.md § Sharding).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub stream_offset: u64,
    /// Environment options (`EnvConfig` fields; missing ones keep their defaults).
    #[serde(default = "empty_object")]
    pub config: serde_json::Value,
}

fn empty_object() -> serde_json::Value {
    serde_json::Value::Object(Default::default())
}

fn is_zero(x: &u64) -> bool {
    *x == 0
}

/// The seeding of a reset request (its JSON section).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResetSeeds {
    /// One seed for every selected env: env `i` restarts from the stream
    /// `(seed, stream_offset + i)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// One seed (or `null`: keep its stream) per env instead, `n` entries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<Option<u64>>>,
    /// Offset of the stream index (see [`OpenRequest::stream_offset`]).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub stream_offset: u64,
}

impl ResetSeeds {
    /// One seed for all envs.
    pub fn all(seed: Option<u64>) -> Self {
        Self {
            seed,
            ..Self::default()
        }
    }
}

/// A decoded request.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// Open a session.
    Open(OpenRequest),
    /// Reset the envs of `mask` (all if `None`), reseeding them as `seeds` says.
    Reset {
        /// New seeds.
        seeds: ResetSeeds,
        /// Which envs.
        mask: Option<Vec<bool>>,
    },
    /// Step every env.
    Step {
        /// One action per env.
        actions: Vec<f32>,
    },
    /// Spec of the session.
    Spec,
    /// Snapshot of the session.
    Snapshot,
    /// Restore the session.
    Restore {
        /// Snapshot JSON text (as a snapshot reply carries it).
        snapshot: String,
    },
    /// Close the session.
    Close,
    /// Server information.
    Info,
}

fn expect_empty(f: &Frame<'_>, what: &str) -> Result<(), ProtoError> {
    let h = &f.header;
    if h.flags != 0 || h.n != 0 || h.d != 0 || h.bin_len != 0 || h.json_len != 0 {
        return Err(err(
            ErrorCode::Malformed,
            format!("a {what} request has no flags, counts or body"),
        ));
    }
    Ok(())
}

fn json_str<'a>(f: &Frame<'a>) -> Result<&'a str, ProtoError> {
    std::str::from_utf8(f.json).map_err(|e| {
        err(
            ErrorCode::Malformed,
            format!("JSON section is not UTF-8: {e}"),
        )
    })
}

/// Decodes and checks a request (the server's whole input validation short of the
/// environment's own: see [`Request`]). Total: never panics, whatever the bytes.
pub fn decode_request(bytes: &[u8], max_len: usize) -> Result<(Header, Request), ProtoError> {
    use ErrorCode::*;
    let f = decode_frame(bytes, max_len)?;
    let h = f.header;
    if !h.msg_type.is_request() {
        return Err(err(
            UnknownType,
            format!("{:?} is a reply type, not a request", h.msg_type),
        ));
    }
    let req = match h.msg_type {
        MsgType::Open => {
            if h.flags != 0 || h.n != 0 || h.d != 0 || h.bin_len != 0 {
                return Err(err(
                    Malformed,
                    "an open request has only a JSON body (no flags, counts, binary)",
                ));
            }
            let open: OpenRequest = serde_json::from_str(json_str(&f)?)
                .map_err(|e| err(Malformed, format!("open request JSON: {e}")))?;
            if !open.config.is_object() {
                return Err(err(Malformed, "open request: `config` must be an object"));
            }
            Request::Open(open)
        }
        MsgType::Reset => {
            if h.flags & !RESET_HAS_MASK != 0 || h.d != 0 {
                return Err(err(
                    Malformed,
                    format!("reset request: bad flags 0x{:02x} or d", h.flags),
                ));
            }
            let mask = if h.flags & RESET_HAS_MASK != 0 {
                if h.bin_len != h.n {
                    return Err(err(
                        Malformed,
                        format!("reset mask: {} bytes for n = {}", h.bin_len, h.n),
                    ));
                }
                if let Some(i) = f.binary.iter().position(|&b| b > 1) {
                    return Err(err(
                        Malformed,
                        format!("reset mask entry {i} is {} (0 or 1)", f.binary[i]),
                    ));
                }
                Some(f.binary.iter().map(|&b| b == 1).collect())
            } else {
                if h.bin_len != 0 || h.n != 0 {
                    return Err(err(Malformed, "reset without mask has no binary section"));
                }
                None
            };
            let seeds = if f.json.is_empty() {
                ResetSeeds::default()
            } else {
                serde_json::from_str::<ResetSeeds>(json_str(&f)?)
                    .map_err(|e| err(Malformed, format!("reset request JSON: {e}")))?
            };
            if seeds.seed.is_some() && seeds.seeds.is_some() {
                return Err(err(
                    Malformed,
                    "reset request: `seed` and `seeds` exclude each other",
                ));
            }
            Request::Reset { seeds, mask }
        }
        MsgType::Step => {
            if h.flags != 0 || h.d != 0 || h.json_len != 0 {
                return Err(err(
                    Malformed,
                    "a step request has only its actions (no flags, d or JSON)",
                ));
            }
            if u64::from(h.bin_len) != 4 * u64::from(h.n) {
                return Err(err(
                    Malformed,
                    format!("step: {} bytes of actions for n = {}", h.bin_len, h.n),
                ));
            }
            Request::Step {
                actions: f32s(f.binary),
            }
        }
        MsgType::Restore => {
            if h.flags != 0 || h.n != 0 || h.d != 0 || h.bin_len != 0 || h.json_len == 0 {
                return Err(err(
                    Malformed,
                    "a restore request has only a JSON body: the snapshot",
                ));
            }
            Request::Restore {
                snapshot: json_str(&f)?.to_string(),
            }
        }
        t @ (MsgType::Spec | MsgType::Snapshot | MsgType::Close | MsgType::Info) => {
            expect_empty(&f, t.op())?;
            match t {
                MsgType::Spec => Request::Spec,
                MsgType::Snapshot => Request::Snapshot,
                MsgType::Close => Request::Close,
                _ => Request::Info,
            }
        }
        _ => unreachable!("reply types are refused above"),
    };
    Ok((h, req))
}

/// An open request.
pub fn encode_open(request_id: u64, open: &OpenRequest) -> Vec<u8> {
    let json = serde_json::to_vec(open).expect("JSON serialises");
    encode(MsgType::Open, 0, request_id, 0, 0, &[], &json)
}

/// A reset request with one seed (or none) for all envs.
pub fn encode_reset(request_id: u64, seed: Option<u64>, mask: Option<&[bool]>) -> Vec<u8> {
    encode_reset_seeds(request_id, &ResetSeeds::all(seed), mask)
}

/// A reset request.
pub fn encode_reset_seeds(request_id: u64, seeds: &ResetSeeds, mask: Option<&[bool]>) -> Vec<u8> {
    let json = if *seeds == ResetSeeds::default() {
        Vec::new()
    } else {
        serde_json::to_vec(seeds).expect("JSON serialises")
    };
    match mask {
        Some(m) => {
            let bin: Vec<u8> = m.iter().map(|&b| u8::from(b)).collect();
            encode(
                MsgType::Reset,
                RESET_HAS_MASK,
                request_id,
                m.len(),
                0,
                &bin,
                &json,
            )
        }
        None => encode(MsgType::Reset, 0, request_id, 0, 0, &[], &json),
    }
}

/// A step request.
pub fn encode_step(request_id: u64, actions: &[f32]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + 4 * actions.len());
    write_header(
        &mut out,
        header(
            MsgType::Step,
            0,
            request_id,
            (actions.len(), 0),
            4 * actions.len(),
            0,
        ),
    );
    put_f32s(&mut out, actions);
    out
}

/// A request without body (spec, snapshot, close, info).
pub fn encode_empty(msg_type: MsgType, request_id: u64) -> Vec<u8> {
    encode(msg_type, 0, request_id, 0, 0, &[], &[])
}

/// A restore request.
pub fn encode_restore(request_id: u64, snapshot: &str) -> Vec<u8> {
    encode(
        MsgType::Restore,
        0,
        request_id,
        0,
        0,
        &[],
        snapshot.as_bytes(),
    )
}

// ---------------------------------------------------------------------------------------------
// Replies

/// An error reply.
pub fn encode_error(request_id: u64, e: &ProtoError) -> Vec<u8> {
    let json = serde_json::json!({
        "code": e.code as u16,
        "error": e.code.name(),
        "message": e.message,
    });
    encode(
        MsgType::Error,
        0,
        request_id,
        0,
        0,
        &[],
        json.to_string().as_bytes(),
    )
}

/// A reply whose body is JSON only.
pub fn encode_json_reply(msg_type: MsgType, request_id: u64, json: &[u8]) -> Vec<u8> {
    encode(msg_type, 0, request_id, 0, 0, &[], json)
}

/// A reply carrying observations `f32[n·d]` (reset, restore).
pub fn encode_obs_reply(
    msg_type: MsgType,
    request_id: u64,
    n: usize,
    d: usize,
    obs: &[f32],
) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + 4 * obs.len());
    write_header(
        &mut out,
        header(msg_type, 0, request_id, (n, d), 4 * obs.len(), 0),
    );
    put_f32s(&mut out, obs);
    out
}

/// The outputs of one step of `n` envs, as a step reply carries them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepReply {
    /// Number of envs.
    pub n: usize,
    /// Observation dimension.
    pub d: usize,
    /// Rewards `f64[n]`.
    pub rewards: Vec<f64>,
    /// Vehicle jerk `f64[n]` [m/s³].
    pub jerk: Vec<f64>,
    /// Baseline currents `f64[n]` [A] (residual mode).
    pub base_current: Option<Vec<f64>>,
    /// Clamp-load references `f64[n]` [N] of the baselines, NaN without one (residual mode).
    pub clamp_load_ref: Option<Vec<f64>>,
    /// Observations `f32[n·d]`, row-major.
    pub obs: Vec<f32>,
    /// Final observations `f32[n·d]` when an episode ended (rows of the other envs are 0).
    pub final_obs: Option<Vec<f32>>,
    /// Terminated flags.
    pub terminated: Vec<bool>,
    /// Truncated flags.
    pub truncated: Vec<bool>,
    /// Infos JSON (`{"episodes": [{"env": i, "summary": {…}}]}`), `Null` when empty.
    pub infos: serde_json::Value,
}

/// A step reply. Arrays must have consistent lengths (`n`, `n·d`).
pub struct StepReplyParts<'a> {
    /// Number of envs.
    pub n: usize,
    /// Observation dimension.
    pub d: usize,
    /// Rewards `f64[n]`.
    pub rewards: &'a [f64],
    /// Jerk `f64[n]`.
    pub jerk: &'a [f64],
    /// Baseline currents and clamp-load references `f64[n]` each (residual mode).
    pub residual: Option<(&'a [f64], &'a [f64])>,
    /// Observations `f32[n·d]`.
    pub obs: &'a [f32],
    /// Final observations `f32[n·d]`.
    pub final_obs: Option<&'a [f32]>,
    /// Terminated flags.
    pub terminated: &'a [bool],
    /// Truncated flags.
    pub truncated: &'a [bool],
    /// Infos JSON (empty for none).
    pub infos: &'a [u8],
}

/// Encodes a step reply.
pub fn encode_step_reply(request_id: u64, p: &StepReplyParts<'_>) -> Vec<u8> {
    let (n, d) = (p.n, p.d);
    let mut flags = 0;
    let mut bin_len = 16 * n + 4 * n * d + 2 * n;
    if p.residual.is_some() {
        flags |= STEP_HAS_RESIDUAL;
        bin_len += 16 * n;
    }
    if p.final_obs.is_some() {
        flags |= STEP_HAS_FINAL_OBS;
        bin_len += 4 * n * d;
    }
    let mut out = Vec::with_capacity(HEADER_LEN + bin_len + p.infos.len());
    write_header(
        &mut out,
        header(
            MsgType::StepOk,
            flags,
            request_id,
            (n, d),
            bin_len,
            p.infos.len(),
        ),
    );
    put_f64s(&mut out, p.rewards);
    put_f64s(&mut out, p.jerk);
    if let Some((b, c)) = p.residual {
        put_f64s(&mut out, b);
        put_f64s(&mut out, c);
    }
    put_f32s(&mut out, p.obs);
    if let Some(f) = p.final_obs {
        put_f32s(&mut out, f);
    }
    out.extend(p.terminated.iter().map(|&b| u8::from(b)));
    out.extend(p.truncated.iter().map(|&b| u8::from(b)));
    out.extend_from_slice(p.infos);
    out
}

/// The error of an error reply, if `f` is one.
pub fn reply_error(f: &Frame<'_>) -> Option<ProtoError> {
    if f.header.msg_type != MsgType::Error {
        return None;
    }
    #[derive(Deserialize)]
    struct E {
        code: u16,
        message: String,
    }
    Some(match serde_json::from_slice::<E>(f.json) {
        Ok(e) => ProtoError::new(
            ErrorCode::from_u16(e.code).unwrap_or(ErrorCode::Internal),
            e.message,
        ),
        Err(e) => err(ErrorCode::Malformed, format!("unreadable error reply: {e}")),
    })
}

/// Checks a reply: the expected type (or an error reply, returned as `Err`) and request id.
pub fn decode_reply<'a>(
    bytes: &'a [u8],
    expected: MsgType,
    request_id: u64,
) -> Result<Frame<'a>, ProtoError> {
    let f = decode_frame(bytes, usize::MAX)?;
    if let Some(e) = reply_error(&f) {
        return Err(e);
    }
    if f.header.msg_type != expected {
        return Err(err(
            ErrorCode::Malformed,
            format!("expected a {expected:?} reply, got {:?}", f.header.msg_type),
        ));
    }
    if f.header.request_id != request_id {
        return Err(err(
            ErrorCode::OutOfOrder,
            format!(
                "reply to request {} while waiting for {request_id}",
                f.header.request_id
            ),
        ));
    }
    Ok(f)
}

/// The observations of a reset or restore reply.
pub fn decode_obs(f: &Frame<'_>) -> Result<(usize, usize, Vec<f32>), ProtoError> {
    let (n, d) = (f.header.n as u128, f.header.d as u128);
    if 4 * n * d != f.binary.len() as u128 {
        return Err(err(
            ErrorCode::Malformed,
            format!(
                "{} bytes of observations for n = {n}, d = {d}",
                f.binary.len()
            ),
        ));
    }
    Ok((n as usize, d as usize, f32s(f.binary)))
}

impl StepReply {
    /// Decodes the body of a step reply frame.
    pub fn decode(f: &Frame<'_>) -> Result<Self, ProtoError> {
        let h = &f.header;
        let (n, d) = (u128::from(h.n), u128::from(h.d));
        let has_residual = h.flags & STEP_HAS_RESIDUAL != 0;
        let has_final = h.flags & STEP_HAS_FINAL_OBS != 0;
        let expected = 16 * n
            + if has_residual { 16 * n } else { 0 }
            + 4 * n * d * if has_final { 2 } else { 1 }
            + 2 * n;
        if h.flags & !(STEP_HAS_RESIDUAL | STEP_HAS_FINAL_OBS) != 0
            || expected != f.binary.len() as u128
        {
            return Err(err(
                ErrorCode::Malformed,
                format!(
                    "step reply: {} binary bytes, flags 0x{:02x}, n = {n}, d = {d}",
                    f.binary.len(),
                    h.flags
                ),
            ));
        }
        let (n, d) = (n as usize, d as usize);
        let mut at = 0;
        let mut take = |len: usize| {
            let s = &f.binary[at..at + len];
            at += len;
            s
        };
        let rewards = f64s(take(8 * n));
        let jerk = f64s(take(8 * n));
        let base_current = has_residual.then(|| f64s(take(8 * n)));
        let clamp_load_ref = has_residual.then(|| f64s(take(8 * n)));
        let obs = f32s(take(4 * n * d));
        let final_obs = has_final.then(|| f32s(take(4 * n * d)));
        let terminated = take(n).iter().map(|&b| b != 0).collect();
        let truncated = take(n).iter().map(|&b| b != 0).collect();
        let infos = if f.json.is_empty() {
            serde_json::Value::Null
        } else {
            serde_json::from_slice(f.json)
                .map_err(|e| err(ErrorCode::Malformed, format!("step reply infos: {e}")))?
        };
        Ok(Self {
            n,
            d,
            rewards,
            jerk,
            base_current,
            clamp_load_ref,
            obs,
            final_obs,
            terminated,
            truncated,
            infos,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAX: usize = 1 << 20;

    #[test]
    fn requests_round_trip() {
        let open = OpenRequest {
            num_envs: 3,
            seed: 7,
            stream_offset: 3,
            config: serde_json::json!({"time_limit": 1.0}),
        };
        let cases = [
            (encode_open(1, &open), Request::Open(open.clone())),
            (
                encode_reset(2, Some(u64::MAX), Some(&[true, false])),
                Request::Reset {
                    seeds: ResetSeeds::all(Some(u64::MAX)),
                    mask: Some(vec![true, false]),
                },
            ),
            (
                encode_reset(3, None, None),
                Request::Reset {
                    seeds: ResetSeeds::default(),
                    mask: None,
                },
            ),
            (
                encode_step(4, &[0.5, -1.0, 2.0]),
                Request::Step {
                    actions: vec![0.5, -1.0, 2.0],
                },
            ),
            (
                encode_reset_seeds(
                    8,
                    &ResetSeeds {
                        seed: None,
                        seeds: Some(vec![Some(1), None]),
                        stream_offset: 4,
                    },
                    None,
                ),
                Request::Reset {
                    seeds: ResetSeeds {
                        seed: None,
                        seeds: Some(vec![Some(1), None]),
                        stream_offset: 4,
                    },
                    mask: None,
                },
            ),
            (encode_empty(MsgType::Spec, 5), Request::Spec),
            (encode_empty(MsgType::Close, 6), Request::Close),
            (
                encode_restore(7, "{}"),
                Request::Restore {
                    snapshot: "{}".into(),
                },
            ),
        ];
        for (bytes, want) in cases {
            let (h, got) = decode_request(&bytes, MAX).unwrap();
            assert_eq!(got, want);
            assert_eq!(h.request_id, peek_request_id(&bytes));
        }
    }

    #[test]
    fn step_reply_round_trips() {
        let parts = StepReplyParts {
            n: 2,
            d: 3,
            rewards: &[-0.5, 1.0],
            jerk: &[3.0, -4.0],
            residual: Some((&[0.1, f64::NAN], &[f64::NAN, 2e3])),
            obs: &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            final_obs: Some(&[0.0, 0.0, 0.0, 7.0, 8.0, 9.0]),
            terminated: &[false, true],
            truncated: &[false, false],
            infos: br#"{"episodes":[]}"#,
        };
        let bytes = encode_step_reply(9, &parts);
        let f = decode_reply(&bytes, MsgType::StepOk, 9).unwrap();
        let r = StepReply::decode(&f).unwrap();
        assert_eq!(r.obs, parts.obs);
        assert_eq!(r.rewards, parts.rewards);
        assert_eq!(r.jerk, parts.jerk);
        assert!(r.base_current.as_ref().unwrap()[1].is_nan());
        assert_eq!(r.clamp_load_ref.as_ref().unwrap()[1], 2e3);
        assert_eq!(r.final_obs.as_deref(), parts.final_obs);
        assert_eq!(r.terminated, vec![false, true]);
        assert_eq!(r.infos, serde_json::json!({"episodes": []}));
    }

    fn code(bytes: &[u8]) -> ErrorCode {
        decode_request(bytes, 4096).unwrap_err().code
    }

    #[test]
    fn every_kind_of_bad_request_has_its_code() {
        use ErrorCode::*;
        let good = encode_step(1, &[0.0, 0.5]);
        assert_eq!(code(b""), Truncated);
        assert_eq!(code(&good[..20]), Truncated);
        assert_eq!(code(&good[..good.len() - 1]), Truncated);
        assert_eq!(
            code(b"XXXX and more bytes than a header has, surely"),
            Malformed
        );
        let mut trailing = good.clone();
        trailing.push(0);
        assert_eq!(code(&trailing), Malformed);
        let mut v = good.clone();
        v[4] = 9;
        assert_eq!(code(&v), UnsupportedVersion);
        let mut t = good.clone();
        t[6] = 0x42;
        assert_eq!(code(&t), UnknownType);
        t[6] = MsgType::StepOk as u8;
        assert_eq!(code(&t), UnknownType);
        assert_eq!(code(&vec![0u8; 5000]), Oversized);
        let mut huge = good.clone();
        huge[24..28].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(code(&huge), Oversized);
        // n disagrees with the binary length.
        let mut n = good.clone();
        n[16] = 3;
        assert_eq!(code(&n), Malformed);
        // Bad JSON, unknown field, wrong type.
        assert_eq!(
            code(&encode(MsgType::Open, 0, 1, 0, 0, &[], b"{")),
            Malformed
        );
        assert_eq!(
            code(&encode(
                MsgType::Open,
                0,
                1,
                0,
                0,
                &[],
                br#"{"num_envs":1,"x":2}"#
            )),
            Malformed
        );
        assert_eq!(
            code(&encode(
                MsgType::Open,
                0,
                1,
                0,
                0,
                &[],
                br#"{"num_envs":-1}"#
            )),
            Malformed
        );
        assert_eq!(
            code(&encode(
                MsgType::Reset,
                RESET_HAS_MASK,
                1,
                2,
                0,
                &[1, 2],
                &[]
            )),
            Malformed
        );
        assert_eq!(
            code(&encode(MsgType::Spec, 1, 1, 0, 0, &[], &[])),
            Malformed
        );
        assert_eq!(
            code(&encode(
                MsgType::Reset,
                0,
                1,
                0,
                0,
                &[],
                br#"{"seed":1,"seeds":[1]}"#
            )),
            Malformed
        );
        assert_eq!(
            code(&encode(MsgType::Close, 0, 1, 0, 0, &[], b"{}")),
            Malformed
        );
        assert_eq!(
            code(&encode(MsgType::Restore, 0, 1, 0, 0, &[], &[])),
            Malformed
        );
        assert_eq!(
            code(&encode(MsgType::Restore, 0, 1, 0, 0, &[], &[0xff, 0xfe])),
            Malformed
        );
    }

    /// SplitMix64, to generate inputs without a dependency.
    struct Gen(u64);
    impl Gen {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
    }

    /// What the fuzz target does, bounded: random bytes, and valid messages with random
    /// corruptions, never panic the decoder; the valid ones decode.
    #[test]
    fn random_bytes_never_panic_the_decoder() {
        let mut g = Gen(42);
        let open = OpenRequest {
            num_envs: 4,
            seed: 1,
            stream_offset: 0,
            config: serde_json::json!({}),
        };
        let seeds = [
            encode_open(1, &open),
            encode_reset(2, Some(3), Some(&[true, false, true])),
            encode_step(3, &[0.1, 0.2, 0.3, 0.4]),
            encode_empty(MsgType::Snapshot, 4),
            encode_restore(5, r#"{"config":{}}"#),
        ];
        for s in &seeds {
            assert!(decode_request(s, MAX).is_ok());
        }
        for round in 0..20_000 {
            let bytes: Vec<u8> = if round % 2 == 0 {
                let len = (g.next() % 96) as usize;
                let mut b: Vec<u8> = (0..len).map(|_| g.next() as u8).collect();
                if round % 4 == 0 && b.len() >= 8 {
                    b[..4].copy_from_slice(&MAGIC);
                    b[4..6].copy_from_slice(&VERSION.to_le_bytes());
                    b[6] = (g.next() % 10) as u8;
                }
                b
            } else {
                let mut b = seeds[(g.next() % seeds.len() as u64) as usize].clone();
                for _ in 0..=(g.next() % 4) {
                    match g.next() % 3 {
                        0 if !b.is_empty() => {
                            let i = (g.next() % b.len() as u64) as usize;
                            b[i] = g.next() as u8;
                        }
                        1 => b.truncate((g.next() % (b.len() as u64 + 1)) as usize),
                        _ => b.push(g.next() as u8),
                    }
                }
                b
            };
            let _ = decode_request(&bytes, MAX);
            let _ = peek_request_id(&bytes);
            if let Ok(f) = decode_frame(&bytes, MAX) {
                let _ = StepReply::decode(&f);
                let _ = decode_obs(&f);
                let _ = reply_error(&f);
            }
        }
    }
}
