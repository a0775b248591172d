//! Replies: the encoder of each reply the server sends and the decoders the clients use.

use super::codes::{malformed, ErrorCode, ProtoError};
use super::framing::{decode_frame, encode, f32s, Reader, Writer, VERSION};
use super::operations::{Frame, MsgType};
use env_core::spec::Signal;
use env_core::{StepOutputs, VecEnv};
use serde::Deserialize;

/// Step reply flag: the binary section holds final observations `f32[n·d]`.
pub const STEP_HAS_FINAL_OBS: u8 = 0x01;
/// Step reply flag (residual mode): the binary section holds the baseline currents and the
/// clamp-load references, `f64[n]` each.
pub const STEP_HAS_RESIDUAL: u8 = 0x02;
/// Step reply flag: the binary section ends with the reset-in-step mask `u8[n]` (1 = the env
/// was autoreset at the start of this step instead of stepping).
pub const STEP_HAS_RESET_IN_STEP: u8 = 0x04;
/// Every step reply flag.
const STEP_FLAGS: u8 = STEP_HAS_FINAL_OBS | STEP_HAS_RESIDUAL | STEP_HAS_RESET_IN_STEP;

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
    serde_json::json!({
        "protocol_version": VERSION,
        "server": server,
        "session": session,
        "num_envs": env.num_envs(),
        "obs_dim": env.obs_dim(),
        "seed": seed,
        "observation": space_json(env.signals()),
        "action": space_json(env.action_signals()),
        "autoreset": env.config().autoreset,
        "config": env.config(),
    })
}

/// A space of the spec: one `float32` entry per signal, with its bounds.
fn space_json(signals: &[Signal]) -> serde_json::Value {
    serde_json::json!({
        "dtype": "float32",
        "shape": [signals.len()],
        "low": signals.iter().map(|s| s.low).collect::<Vec<_>>(),
        "high": signals.iter().map(|s| s.high).collect::<Vec<_>>(),
        "signals": signals,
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
    /// Baseline currents `f64[n]` \[A\] (residual mode).
    pub base_current: Option<Vec<f64>>,
    /// Clamp-load references `f64[n]` \[N\] of the baselines, NaN without one (residual mode).
    pub clamp_load_ref: Option<Vec<f64>>,
    /// Observations `f32[n·d]`, row-major.
    pub obs: Vec<f32>,
    /// Final observations `f32[n·d]` when an episode ended (rows of the other envs are 0).
    pub final_obs: Option<Vec<f32>>,
    /// Terminated flags.
    pub terminated: Vec<bool>,
    /// Truncated flags.
    pub truncated: Vec<bool>,
    /// The envs autoreset at the start of this step instead of stepping (all `false` when
    /// the reply carries no mask).
    pub reset_in_step: Vec<bool>,
    /// Infos JSON (`{"episodes": [{"env": i, "summary": {…}}]}`), `Null` when empty.
    pub infos: serde_json::Value,
}

/// Length of a step reply's binary section in bytes: the one statement of its layout's sizes,
/// for `n` envs of dimension `d` with the arrays `flags` selects.
fn step_binary_len(n: u128, d: u128, flags: u8) -> u128 {
    let has = |flag: u8| u128::from(flags & flag != 0);
    let f64_arrays = 2 + 2 * has(STEP_HAS_RESIDUAL);
    let obs_arrays = 1 + has(STEP_HAS_FINAL_OBS);
    let flag_arrays = 2 + has(STEP_HAS_RESET_IN_STEP);
    8 * n * f64_arrays + 4 * n * d * obs_arrays + n * flag_arrays
}

/// Encodes the step reply of a step's outputs: the residual arrays when present, the final
/// observations (rows of the envs that did not end are 0) and the episode summaries when an
/// episode ended, the reset-in-step mask when an env was autoreset.
pub fn encode_step_reply(request_id: u64, out: &StepOutputs<'_>) -> Vec<u8> {
    let (n, d) = (out.num_envs, out.obs_dim);
    let residual = out.base_current.zip(out.clamp_load_ref);
    let done = out.any_done();
    let reset_in_step = out.reset_in_step.contains(&true);
    let flag = |present: bool, flag: u8| if present { flag } else { 0 };
    let flags = flag(residual.is_some(), STEP_HAS_RESIDUAL)
        | flag(done, STEP_HAS_FINAL_OBS)
        | flag(reset_in_step, STEP_HAS_RESET_IN_STEP);
    let infos = if done { episodes_json(out) } else { Vec::new() };
    let bin_len = step_binary_len(n as u128, d as u128, flags) as usize;
    let mut w = Writer::new(
        MsgType::StepOk,
        flags,
        request_id,
        (n, d),
        bin_len,
        infos.len(),
    );
    w.f64s(out.rewards);
    w.f64s(out.jerk);
    if let Some((base_current, clamp_load_ref)) = residual {
        w.f64s(base_current);
        w.f64s(clamp_load_ref);
    }
    w.f32s(out.observations);
    if done {
        for i in 0..n {
            if out.terminated[i] || out.truncated[i] {
                w.f32s(&out.final_observations[i * d..(i + 1) * d]);
            } else {
                w.zeros(4 * d);
            }
        }
    }
    w.flags(out.terminated);
    w.flags(out.truncated);
    if reset_in_step {
        w.flags(out.reset_in_step);
    }
    w.bytes(&infos);
    w.finish()
}

/// The infos JSON of a step in which episodes ended: `{"episodes": [{"env", "summary"}]}`.
fn episodes_json(out: &StepOutputs<'_>) -> Vec<u8> {
    let episodes: Vec<serde_json::Value> = out
        .summaries
        .iter()
        .enumerate()
        .filter_map(|(i, s)| {
            s.as_ref()
                .map(|s| serde_json::json!({"env": i, "summary": s}))
        })
        .collect();
    serde_json::json!({ "episodes": episodes })
        .to_string()
        .into_bytes()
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
        let has = |flag: u8| h.flags & flag != 0;
        let (n, d) = (n as usize, d as usize);
        let mut r = Reader::new(f.binary);
        let rewards = r.f64s(n);
        let jerk = r.f64s(n);
        let base_current = has(STEP_HAS_RESIDUAL).then(|| r.f64s(n));
        let clamp_load_ref = has(STEP_HAS_RESIDUAL).then(|| r.f64s(n));
        let obs = r.f32s(n * d);
        let final_obs = has(STEP_HAS_FINAL_OBS).then(|| r.f32s(n * d));
        let terminated = r.flags(n);
        let truncated = r.flags(n);
        let reset_in_step = if has(STEP_HAS_RESET_IN_STEP) {
            r.flags(n)
        } else {
            vec![false; n]
        };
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
            reset_in_step,
            infos,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outputs<'a>(reset_in_step: &'a [bool], residual: bool) -> StepOutputs<'a> {
        StepOutputs {
            num_envs: 2,
            obs_dim: 3,
            observations: &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            final_observations: &[-1.0, -1.0, -1.0, 7.0, 8.0, 9.0],
            rewards: &[-0.5, 1.0],
            jerk: &[3.0, -4.0],
            base_current: residual.then_some(&[0.1, f64::NAN]),
            clamp_load_ref: residual.then_some(&[f64::NAN, 2e3]),
            terminated: &[false, true],
            truncated: &[false, false],
            reset_in_step,
            summaries: &[None, None],
        }
    }

    #[test]
    fn step_reply_round_trips() {
        let out = outputs(&[true, false], true);
        let bytes = encode_step_reply(9, &out);
        let f = decode_reply(&bytes, MsgType::StepOk, 9).unwrap();
        assert_eq!(
            f.header.flags,
            STEP_HAS_RESIDUAL | STEP_HAS_FINAL_OBS | STEP_HAS_RESET_IN_STEP
        );
        let r = StepReply::decode(&f).unwrap();
        assert_eq!((r.n, r.d), (2, 3));
        assert_eq!(r.obs, out.observations);
        assert_eq!(r.rewards, out.rewards);
        assert_eq!(r.jerk, out.jerk);
        assert!(r.base_current.as_ref().unwrap()[1].is_nan());
        assert_eq!(r.clamp_load_ref.as_ref().unwrap()[1], 2e3);
        // The row of the env that did not end is 0.
        assert_eq!(
            r.final_obs.as_deref(),
            Some(&[0.0, 0.0, 0.0, 7.0, 8.0, 9.0][..])
        );
        assert_eq!(r.terminated, vec![false, true]);
        assert_eq!(r.truncated, vec![false, false]);
        assert_eq!(r.reset_in_step, vec![true, false]);
        assert_eq!(r.infos, serde_json::json!({"episodes": []}));
    }

    #[test]
    fn optional_arrays_are_left_out() {
        let mut out = outputs(&[false, false], false);
        out.terminated = &[false, false];
        let bytes = encode_step_reply(1, &out);
        let f = decode_reply(&bytes, MsgType::StepOk, 1).unwrap();
        assert_eq!(f.header.flags, 0);
        assert_eq!(f.binary.len(), 2 * 16 + 4 * 6 + 2 * 2);
        assert!(f.json.is_empty());
        let r = StepReply::decode(&f).unwrap();
        assert_eq!((r.base_current, r.final_obs), (None, None));
        assert_eq!(r.reset_in_step, vec![false, false]);
        assert!(r.infos.is_null());
        // An unknown flag, or a mask flag without its mask, is malformed.
        for flags in [0x08, STEP_HAS_RESET_IN_STEP] {
            let mut bad = bytes.clone();
            bad[7] = flags;
            let f = decode_frame(&bad, usize::MAX).unwrap();
            assert_eq!(
                StepReply::decode(&f).unwrap_err().code,
                ErrorCode::Malformed
            );
        }
    }
}
