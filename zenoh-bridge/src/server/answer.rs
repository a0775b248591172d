//! Answering a Zenoh query: its request decoded for the operation of its key, the reply or
//! error reply sent back, tagged with the session's key and the transmission's counter when
//! the request was authenticated (PROTOCOL.md § Authentication).

use crate::protocol::{self, ErrorCode, Header, MsgType, ProtoError, Request, SessionKey};
use tracing::{debug, warn};
use zenoh::query::Query;
use zenoh::Wait;

/// The payload of `query` (empty when it has none).
pub(super) fn payload(query: &Query) -> Vec<u8> {
    query
        .payload()
        .map(|p| p.to_bytes().into_owned())
        .unwrap_or_default()
}

/// Decodes `bytes`, received on the key of `op`: its type must be `op`.
pub(super) fn decode(
    op: MsgType,
    bytes: &[u8],
    max_len: usize,
) -> Result<(Header, Request), ProtoError> {
    let (h, req) = protocol::decode_request(bytes, max_len)?;
    if h.msg_type != op {
        return Err(ProtoError::new(
            ErrorCode::Malformed,
            format!(
                "message type {:?} sent on the key of `{}`",
                h.msg_type,
                op.op()
            ),
        ));
    }
    Ok((h, req))
}

/// An error of the environment, as the `invalid_argument` error it answers.
pub(super) fn invalid(e: env_core::Error) -> ProtoError {
    ProtoError::new(ErrorCode::InvalidArgument, e.to_string())
}

/// The key of an authenticated request's session and the request's transmission counter:
/// what its reply is tagged with.
pub(super) type Auth<'a> = Option<(&'a SessionKey, u64)>;

/// Sends `bytes` as the reply to `query`, tagged for `auth` if given.
pub(super) fn send(query: &Query, bytes: &[u8], auth: Auth<'_>) {
    let k = query.key_expr().clone();
    let tag = auth.map(|(s, counter)| s.reply_tag(k.as_str(), counter, bytes));
    let bytes = bytes.to_vec();
    let mut reply = query.reply(k, bytes);
    if let Some(tag) = tag {
        reply = reply.attachment(tag);
    }
    if let Err(e) = reply.wait() {
        warn!(key = %query.key_expr(), "cannot send reply: {e}");
    }
}

/// Answers `query` (whose payload is `request`) with an error, echoing its request id when
/// readable; tagged for `auth` if given.
pub(super) fn send_error(query: &Query, request: &[u8], e: &ProtoError, auth: Auth<'_>) {
    debug!(key = %query.key_expr(), "error reply: {e}");
    let bytes = protocol::encode_error(protocol::peek_request_id(request), e);
    if query.key_expr().as_str().contains(['*', '$']) {
        // A reply cannot carry a wildcard key: send it as a Zenoh error reply.
        if let Err(e) = query.reply_err(bytes).wait() {
            warn!("cannot send error reply: {e}");
        }
    } else {
        send(query, &bytes, auth);
    }
}

/// Answers `query` with the outcome of `answer` (untagged: a server request).
pub(super) fn reply(query: &Query, request: &[u8], answer: Result<Vec<u8>, ProtoError>) {
    match answer {
        Ok(bytes) => send(query, &bytes, None),
        Err(e) => send_error(query, request, &e, None),
    }
}
