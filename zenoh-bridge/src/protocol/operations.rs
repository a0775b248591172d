//! The operations, each declared here whole: its message types (its request's and its
//! reply's, in the [`MsgType`] table), what its request carries ([`Request`]), the request's
//! decoding ([`decode_request`], the server's check of every request) and its encoder. A new
//! operation is this file, its handler on the server and its call in the client (and its
//! reply's encoder and decoder in `replies` if that reply is not JSON).
//!
//! The frame below carries a message's type as a byte; [`MsgType`] says which bytes are types
//! ([`Header`] and [`Frame`] are the frame's, typed).

use super::auth::CLIENT_KEY_LEN;
use super::codes::{malformed, wire_codes, ErrorCode, ProtoError};
use super::framing::{self, decode_frame, encode, f32s, Reader, TypeByte, Writer};
use env_core::Seeds;
use serde::{Deserialize, Serialize};

wire_codes! {
    /// Message types. A reply has the type of its request with the high bit set, or `Error`.
    /// A request's name is the last chunk of its key.
    pub enum MsgType: u8, fn from_u8 {
        /// Open a session (server key `…/open`).
        Open = 0x01 => "open",
        /// Reset envs of a session.
        Reset = 0x02 => "reset",
        /// Step all envs of a session.
        Step = 0x03 => "step",
        /// Spaces, options, protocol version of a session.
        Spec = 0x04 => "spec",
        /// Complete state of a session.
        Snapshot = 0x05 => "snapshot",
        /// Put a session back to a snapshot.
        Restore = 0x06 => "restore",
        /// Close a session.
        Close = 0x07 => "close",
        /// Server information (server key `…/info`).
        Info = 0x08 => "info",
        /// Reply to `Open`.
        OpenOk = 0x81 => "open_ok",
        /// Reply to `Reset`.
        ResetOk = 0x82 => "reset_ok",
        /// Reply to `Step`.
        StepOk = 0x83 => "step_ok",
        /// Reply to `Spec`.
        SpecOk = 0x84 => "spec_ok",
        /// Reply to `Snapshot`.
        SnapshotOk = 0x85 => "snapshot_ok",
        /// Reply to `Restore`.
        RestoreOk = 0x86 => "restore_ok",
        /// Reply to `Close`.
        CloseOk = 0x87 => "close_ok",
        /// Reply to `Info`.
        InfoOk = 0x88 => "info_ok",
        /// Error reply to any request.
        Error = 0xFF => "error",
    }
}

/// The bit that makes a request type its reply type.
const REPLY_BIT: u8 = 0x80;

impl MsgType {
    /// Whether a client sends this type.
    pub fn is_request(self) -> bool {
        (self as u8) & REPLY_BIT == 0
    }

    /// The success reply of a request type (itself for a reply type).
    pub fn reply(self) -> Self {
        Self::from_u8(self as u8 | REPLY_BIT).unwrap_or(MsgType::Error)
    }

    /// The last key chunk of a request type (`open`, `step`, …); a reply type gives its
    /// request's, `Error` gives `error`.
    pub fn op(self) -> &'static str {
        Self::from_u8(self as u8 & !REPLY_BIT)
            .unwrap_or(self)
            .name()
    }

    /// The request type of a key chunk.
    pub fn from_op(op: &str) -> Option<Self> {
        Self::from_name(op).filter(|t| t.is_request())
    }

    /// Whether the request is addressed to the server (`…/<server>/<op>`) rather than to a
    /// session (`…/<server>/<session>/<op>`).
    pub fn is_server_op(self) -> bool {
        matches!(self, MsgType::Open | MsgType::Info)
    }

    /// The request types addressed to the server (`server`) or to a session, in table order.
    pub fn requests(server: bool) -> impl Iterator<Item = Self> {
        Self::ALL
            .iter()
            .copied()
            .filter(move |t| t.is_request() && t.is_server_op() == server)
    }
}

impl TypeByte for MsgType {
    fn from_byte(byte: u8) -> Option<Self> {
        Self::from_u8(byte)
    }

    fn byte(self) -> u8 {
        self as u8
    }
}

/// The header of a message.
pub type Header = framing::Header<MsgType>;
/// A decoded message: header and the two sections (borrowed from the input).
pub type Frame<'a> = framing::Frame<'a, MsgType>;

/// Reset request flag: the binary section holds a `u8[n]` mask.
pub const RESET_HAS_MASK: u8 = 0x01;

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
    /// The client's id, when it gives one: its Ed25519 public key as 64 hex digits
    /// ([`ClientKey`](super::auth::ClientKey)). The open request is then signed with that key (in
    /// its attachment), and the server counts the client's sessions against
    /// `--max-sessions-per-client` under it (clients without one share a count).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub client: Option<String>,
}

/// Largest JSON section of an open request \[bytes\]: larger ones are `oversized` before
/// they are parsed.
pub const MAX_OPEN_JSON: usize = 1 << 20;
/// Most entries of any list in an open request's `config` (env-core's bound, checked at
/// decoding): longer ones are `invalid_argument` before the environment sees them.
pub use env_core::env::MAX_CONFIG_LIST;
/// Length of the `client` id of an open request (hex digits of an Ed25519 public key).
const CLIENT_ID_LEN: usize = 2 * CLIENT_KEY_LEN;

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

    /// The seeds as the env's reset takes them (with [`ResetSeeds::stream_offset`]). The
    /// decoder has refused `seed` and `seeds` together.
    pub fn as_seeds(&self) -> Seeds<'_> {
        match (&self.seeds, self.seed) {
            (Some(each), _) => Seeds::Each(each),
            (None, Some(seed)) => Seeds::All(seed),
            (None, None) => Seeds::Keep,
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
        /// `n × action_dim` action entries, row-major (env by env).
        actions: Vec<f32>,
        /// Action entries per env (the header's `d`; 0 there stands for 1).
        action_dim: usize,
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

/// Decodes and checks a request (the server's whole input validation short of the
/// environment's own: see [`Request`]). Total: never panics, whatever the bytes.
pub fn decode_request(bytes: &[u8], max_len: usize) -> Result<(Header, Request), ProtoError> {
    let f: Frame<'_> = decode_frame(bytes, max_len)?;
    let h = f.header;
    let req = match h.msg_type {
        MsgType::Open => decode_open(&f)?,
        MsgType::Reset => decode_reset(&f)?,
        MsgType::Step => decode_step(&f)?,
        MsgType::Restore => decode_restore(&f)?,
        t @ (MsgType::Spec | MsgType::Snapshot | MsgType::Close | MsgType::Info) => {
            if !f.is_empty() {
                return Err(malformed(format!(
                    "a {} request has no flags, counts or body",
                    t.op()
                )));
            }
            match t {
                MsgType::Spec => Request::Spec,
                MsgType::Snapshot => Request::Snapshot,
                MsgType::Close => Request::Close,
                _ => Request::Info,
            }
        }
        t => {
            return Err(ProtoError::new(
                ErrorCode::UnknownType,
                format!("{t:?} is a reply type, not a request"),
            ))
        }
    };
    Ok((h, req))
}

fn decode_open(f: &Frame<'_>) -> Result<Request, ProtoError> {
    let h = &f.header;
    if h.flags != 0 || h.n != 0 || h.d != 0 || h.bin_len != 0 {
        return Err(malformed(
            "an open request has only a JSON body (no flags, counts, binary)",
        ));
    }
    if f.json.len() > MAX_OPEN_JSON {
        return Err(ProtoError::new(
            ErrorCode::Oversized,
            format!(
                "open request JSON of {} bytes exceeds {MAX_OPEN_JSON}",
                f.json.len()
            ),
        ));
    }
    let open: OpenRequest = serde_json::from_str(f.json_str()?)
        .map_err(|e| malformed(format!("open request JSON: {e}")))?;
    if !open.config.is_object() {
        return Err(malformed("open request: `config` must be an object"));
    }
    env_core::env::check_list_lengths(&open.config, "config")
        .map_err(|e| ProtoError::new(ErrorCode::InvalidArgument, e.to_string()))?;
    if open
        .client
        .as_ref()
        .is_some_and(|c| c.len() != CLIENT_ID_LEN || !c.chars().all(|ch| ch.is_ascii_hexdigit()))
    {
        return Err(malformed(format!(
            "open request: `client` must be {CLIENT_ID_LEN} hex digits (the client's public key)"
        )));
    }
    Ok(Request::Open(open))
}

fn decode_reset(f: &Frame<'_>) -> Result<Request, ProtoError> {
    let h = &f.header;
    if h.flags & !RESET_HAS_MASK != 0 || h.d != 0 {
        return Err(malformed(format!(
            "reset request: bad flags 0x{:02x} or d",
            h.flags
        )));
    }
    let mask = if h.flags & RESET_HAS_MASK != 0 {
        if h.bin_len != h.n {
            return Err(malformed(format!(
                "reset mask: {} bytes for n = {}",
                h.bin_len, h.n
            )));
        }
        if let Some(i) = f.binary.iter().position(|&b| b > 1) {
            return Err(malformed(format!(
                "reset mask entry {i} is {} (0 or 1)",
                f.binary[i]
            )));
        }
        Some(Reader::new(f.binary).flags(f.binary.len()))
    } else {
        if h.bin_len != 0 || h.n != 0 {
            return Err(malformed("reset without mask has no binary section"));
        }
        None
    };
    let seeds = if f.json.is_empty() {
        ResetSeeds::default()
    } else {
        serde_json::from_str::<ResetSeeds>(f.json_str()?)
            .map_err(|e| malformed(format!("reset request JSON: {e}")))?
    };
    if seeds.seed.is_some() && seeds.seeds.is_some() {
        return Err(malformed(
            "reset request: `seed` and `seeds` exclude each other",
        ));
    }
    Ok(Request::Reset { seeds, mask })
}

fn decode_step(f: &Frame<'_>) -> Result<Request, ProtoError> {
    let h = &f.header;
    if h.flags != 0 || h.json_len != 0 {
        return Err(malformed(
            "a step request has only its actions (no flags or JSON)",
        ));
    }
    // `d` = action entries per env; 0 is what clients of one entry sent before `d` counted.
    let action_dim = h.d.max(1);
    if u64::from(h.bin_len) != 4 * u64::from(h.n) * u64::from(action_dim) {
        return Err(malformed(format!(
            "step: {} bytes of actions for n = {} envs × d = {action_dim} entries",
            h.bin_len, h.n
        )));
    }
    Ok(Request::Step {
        actions: f32s(f.binary),
        action_dim: action_dim as usize,
    })
}

fn decode_restore(f: &Frame<'_>) -> Result<Request, ProtoError> {
    let h = &f.header;
    if h.flags != 0 || h.n != 0 || h.d != 0 || h.bin_len != 0 || h.json_len == 0 {
        return Err(malformed(
            "a restore request has only a JSON body: the snapshot",
        ));
    }
    Ok(Request::Restore {
        snapshot: f.json_str()?.to_string(),
    })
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
    let (flags, n) = match mask {
        Some(m) => (RESET_HAS_MASK, m.len()),
        None => (0, 0),
    };
    let mut w = Writer::new(MsgType::Reset, flags, request_id, (n, 0), n, json.len());
    w.flags(mask.unwrap_or_default());
    w.bytes(&json);
    w.finish()
}

/// A step request with one action entry per env.
pub fn encode_step(request_id: u64, actions: &[f32]) -> Vec<u8> {
    encode_step_entries(request_id, 1, actions)
}

/// A step request with `action_dim` entries per env (`actions` row-major, env by env: two
/// per env in `coordinated` mode). `action_dim` ≥ 1 divides `actions.len()`.
pub fn encode_step_entries(request_id: u64, action_dim: usize, actions: &[f32]) -> Vec<u8> {
    let dim = action_dim.max(1);
    let n = actions.len() / dim;
    let mut w = Writer::new(MsgType::Step, 0, request_id, (n, dim), 4 * actions.len(), 0);
    w.f32s(actions);
    w.finish()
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

#[cfg(test)]
mod tests {
    use super::super::framing::{encode_empty, peek_request_id};
    use super::*;

    const MAX: usize = 1 << 20;

    #[test]
    fn every_type_round_trips_through_its_number_and_name() {
        for &t in MsgType::ALL {
            assert_eq!(MsgType::from_u8(t as u8), Some(t));
            assert_eq!(MsgType::from_name(t.name()), Some(t));
        }
        assert_eq!(MsgType::from_u8(0x09), None);
    }

    #[test]
    fn requests_and_replies_pair_by_the_high_bit() {
        for &t in MsgType::ALL.iter().filter(|t| t.is_request()) {
            let r = t.reply();
            assert!(!r.is_request() && r != MsgType::Error, "{t:?}");
            assert_eq!((r.op(), t.op()), (t.name(), t.name()));
            assert_eq!(MsgType::from_op(t.op()), Some(t));
            assert_eq!(MsgType::from_op(r.name()), None);
        }
        assert_eq!(MsgType::Error.op(), "error");
        assert_eq!(MsgType::Error.reply(), MsgType::Error);
        assert_eq!(MsgType::from_op("error"), None);
    }

    #[test]
    fn requests_round_trip() {
        let open = OpenRequest {
            num_envs: 3,
            seed: 7,
            stream_offset: 3,
            config: serde_json::json!({"time_limit": 1.0}),
            client: Some("ab".repeat(32)),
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
                    action_dim: 1,
                },
            ),
            (
                encode_step_entries(9, 2, &[0.5, -1.0, 2.0, 0.25]),
                Request::Step {
                    actions: vec![0.5, -1.0, 2.0, 0.25],
                    action_dim: 2,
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

    fn code(bytes: &[u8]) -> ErrorCode {
        decode_request(bytes, 4096).unwrap_err().code
    }

    /// A message of `msg_type` with flags `flags`, `n = d = 0` unless a binary is given.
    fn msg(msg_type: MsgType, flags: u8, n: usize, binary: &[u8], json: &[u8]) -> Vec<u8> {
        encode(msg_type, flags, 1, n, 0, binary, json)
    }

    /// env-core's list bound, at decoding: `invalid_argument` naming the list.
    #[test]
    fn an_open_request_with_a_long_config_list_is_an_invalid_argument() {
        let open = |gears: usize| OpenRequest {
            num_envs: 1,
            seed: 0,
            stream_offset: 0,
            config: serde_json::json!({"randomization": {"gears": vec![2; gears]}}),
            client: None,
        };
        let bytes = encode_open(1, &open(MAX_CONFIG_LIST + 1));
        let e = decode_request(&bytes, 1 << 20).unwrap_err();
        assert_eq!(e.code, ErrorCode::InvalidArgument, "{e:?}");
        assert!(
            e.message.contains("config.randomization.gears") && e.message.contains("4097"),
            "{e:?}"
        );
        let bytes = encode_open(1, &open(MAX_CONFIG_LIST));
        assert!(decode_request(&bytes, 1 << 20).is_ok());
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
        // d (action entries per env) disagrees with the binary length.
        let mut d = good.clone();
        d[20] = 2;
        assert_eq!(code(&d), Malformed);
        // An old client's d = 0 reads as one entry per env.
        let mut d0 = good.clone();
        d0[20] = 0;
        assert!(decode_request(&d0, 4096).is_ok());
        // Bad JSON, unknown field, wrong type.
        let bad = [
            msg(MsgType::Open, 0, 0, &[], b"{"),
            msg(MsgType::Open, 0, 0, &[], br#"{"num_envs":1,"x":2}"#),
            msg(MsgType::Open, 0, 0, &[], br#"{"num_envs":-1}"#),
            msg(MsgType::Reset, RESET_HAS_MASK, 2, &[1, 2], &[]),
            msg(MsgType::Spec, 1, 0, &[], &[]),
            msg(MsgType::Reset, 0, 0, &[], br#"{"seed":1,"seeds":[1]}"#),
            msg(MsgType::Close, 0, 0, &[], b"{}"),
            msg(MsgType::Restore, 0, 0, &[], &[]),
            msg(MsgType::Restore, 0, 0, &[], &[0xff, 0xfe]),
        ];
        for (k, b) in bad.iter().enumerate() {
            assert_eq!(code(b), Malformed, "case {k}");
        }
    }
}
