//! The wire protocol (version 3), specified in `PROTOCOL.md`: a 32-byte little-endian header,
//! a binary section of raw little-endian arrays, then a UTF-8 JSON section.
//!
//! ```text
//! offset size  field
//!      0    4  magic "CLZB"
//!      4    2  version (u16) = 3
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
//! One module per part, all re-exported here; from the bottom up (each uses only modules listed
//! before it):
//! - `codes`: the `wire_codes!` macro of the code tables, [`ErrorCode`] and [`ProtoError`];
//! - `auth`: session tokens and client keys, and the tags and signatures they make;
//! - `framing`: the frame (header, sections, size limit: [`decode_frame`], [`encode`]), which
//!   carries the message type as a byte ([`TypeByte`]);
//! - `operations`: every operation's wire declaration, whole: its request and reply types
//!   ([`MsgType`], the typed [`Header`] and [`Frame`]), what its request carries
//!   ([`Request`]), the request's decoding ([`decode_request`]) and encoder (`encode_*`);
//! - `replies`: the replies' encoders (`encode_*_reply`) and decoders ([`decode_reply`],
//!   [`StepReply::decode`]).
//!
//! Everything here is pure (no I/O) and total: decoders return a [`ProtoError`] with an
//! [`ErrorCode`] for every input, never panic.

mod auth;
mod codes;
mod framing;
mod operations;
mod replies;

pub use auth::{
    split_attachment, verify_open, ClientKey, SessionKey, CLIENT_KEY_LEN, COUNTER_LEN,
    OPEN_ATTACHMENT_LEN, REQUEST_ATTACHMENT_LEN, TAG_LEN, TOKEN_LEN,
};
pub use codes::{ErrorCode, ProtoError};
pub use framing::{
    decode_frame, encode, encode_empty, peek_request_id, TypeByte, HEADER_LEN, MAGIC, VERSION,
};
pub use operations::{
    decode_request, encode_open, encode_reset, encode_reset_seeds, encode_restore, encode_step,
    encode_step_entries, Frame, Header, MsgType, OpenRequest, Request, ResetSeeds, MAX_CONFIG_LIST,
    MAX_OPEN_JSON, RESET_HAS_MASK,
};
pub use replies::{
    decode_obs, decode_reply, encode_error, encode_json_reply, encode_obs_reply, encode_step_reply,
    reply_error, spec_json, StepReply, STEP_HAS_FINAL_OBS, STEP_HAS_RESET_IN_STEP,
    STEP_HAS_RESIDUAL,
};

#[cfg(test)]
mod tests {
    use super::*;

    const MAX: usize = 1 << 20;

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
            client: None,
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
