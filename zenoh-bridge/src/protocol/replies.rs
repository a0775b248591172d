//! Replies: the encoder of each reply the server sends and the decoders the clients use.

use super::codes::{malformed, ErrorCode, MsgType, ProtoError};
use super::framing::VERSION;
use super::framing::{decode_frame, encode, f32s, Frame, Reader, Writer};
use env_core::spec::{ACTION_HIGH, ACTION_LOW};
use env_core::VecEnv;
use serde::Deserialize;

/// Step reply flag: the binary section holds final observations `f32[n·d]`.
pub const STEP_HAS_FINAL_OBS: u8 = 0x01;
/// Step reply flag (residual mode): the binary section holds the baseline currents and the
/// clamp-load references, `f64[n]` each.
pub const STEP_HAS_RESIDUAL: u8 = 0x02;
/// Every step reply flag.
const STEP_FLAGS: u8 = STEP_HAS_FINAL_OBS | STEP_HAS_RESIDUAL;

/// An error reply.
pub fn encode_error(request_id: u64, e: &ProtoError) -> Vec<u8> {
    let json = serde_json::json!({
        "code": e.code as u16,
        "error": e.code.name(),
        "message": e.message,
    });
    encode_json_reply(MsgType::Error, request_id, json.to_string().as_bytes())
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
    let mut w = Writer::new(msg_type, 0, request_id, (n, d), 4 * obs.len(), 0);
    w.f32s(obs);
    w.finish()
}

/// The spec of a session (PROTOCOL.md § Spec): the JSON of the spec reply and of the open
/// reply's `spec`.
pub fn spec_json(server: &str, session: &str, env: &VecEnv, seed: u64) -> serde_json::Value {
    let sig = env.signals();
    serde_json::json!({
        "protocol_version": VERSION,
        "server": server,
        "session": session,
        "num_envs": env.num_envs(),
        "obs_dim": env.obs_dim(),
        "seed": seed,
        "observation": {
            "dtype": "float32",
            "shape": [env.obs_dim()],
            "low": sig.iter().map(|s| s.low).collect::<Vec<_>>(),
            "high": sig.iter().map(|s| s.high).collect::<Vec<_>>(),
            "signals": sig,
        },
        "action": {
            "dtype": "float32",
            "shape": [1],
            "low": ACTION_LOW,
            "high": ACTION_HIGH,
        },
        "autoreset": env.config().autoreset,
        "config": env.config(),
    })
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
#[derive(Debug)]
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

/// Length of a step reply's binary section [bytes]: the one statement of its layout's sizes,
/// for `n` envs of dimension `d` with the arrays `flags` selects.
fn step_binary_len(n: u128, d: u128, flags: u8) -> u128 {
    let has = |flag: u8| u128::from(flags & flag != 0);
    let f64_arrays = 2 + 2 * has(STEP_HAS_RESIDUAL);
    let obs_arrays = 1 + has(STEP_HAS_FINAL_OBS);
    let flag_arrays = 2;
    8 * n * f64_arrays + 4 * n * d * obs_arrays + n * flag_arrays
}

/// Encodes a step reply.
pub fn encode_step_reply(request_id: u64, p: &StepReplyParts<'_>) -> Vec<u8> {
    let (n, d) = (p.n, p.d);
    let mut flags = 0;
    if p.residual.is_some() {
        flags |= STEP_HAS_RESIDUAL;
    }
    if p.final_obs.is_some() {
        flags |= STEP_HAS_FINAL_OBS;
    }
    let bin_len = step_binary_len(n as u128, d as u128, flags) as usize;
    let mut w = Writer::new(
        MsgType::StepOk,
        flags,
        request_id,
        (n, d),
        bin_len,
        p.infos.len(),
    );
    w.f64s(p.rewards);
    w.f64s(p.jerk);
    if let Some((b, c)) = p.residual {
        w.f64s(b);
        w.f64s(c);
    }
    w.f32s(p.obs);
    if let Some(f) = p.final_obs {
        w.f32s(f);
    }
    w.flags(p.terminated);
    w.flags(p.truncated);
    w.bytes(p.infos);
    w.finish()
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
        Err(e) => malformed(format!("unreadable error reply: {e}")),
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
        return Err(malformed(format!(
            "expected a {expected:?} reply, got {:?}",
            f.header.msg_type
        )));
    }
    if f.header.request_id != request_id {
        return Err(ProtoError::new(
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
    let (n, d) = (u128::from(f.header.n), u128::from(f.header.d));
    if 4 * n * d != f.binary.len() as u128 {
        return Err(malformed(format!(
            "{} bytes of observations for n = {n}, d = {d}",
            f.binary.len()
        )));
    }
    Ok((n as usize, d as usize, f32s(f.binary)))
}

impl StepReply {
    /// Decodes the body of a step reply frame.
    pub fn decode(f: &Frame<'_>) -> Result<Self, ProtoError> {
        let h = &f.header;
        let (n, d) = (u128::from(h.n), u128::from(h.d));
        if h.flags & !STEP_FLAGS != 0 || step_binary_len(n, d, h.flags) != f.binary.len() as u128 {
            return Err(malformed(format!(
                "step reply: {} binary bytes, flags 0x{:02x}, n = {n}, d = {d}",
                f.binary.len(),
                h.flags
            )));
        }
        let has_residual = h.flags & STEP_HAS_RESIDUAL != 0;
        let has_final = h.flags & STEP_HAS_FINAL_OBS != 0;
        let (n, d) = (n as usize, d as usize);
        let mut r = Reader::new(f.binary);
        let rewards = r.f64s(n);
        let jerk = r.f64s(n);
        let base_current = has_residual.then(|| r.f64s(n));
        let clamp_load_ref = has_residual.then(|| r.f64s(n));
        let obs = r.f32s(n * d);
        let final_obs = has_final.then(|| r.f32s(n * d));
        let terminated = r.flags(n);
        let truncated = r.flags(n);
        let infos = if f.json.is_empty() {
            serde_json::Value::Null
        } else {
            serde_json::from_slice(f.json)
                .map_err(|e| malformed(format!("step reply infos: {e}")))?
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
}
