//! Answering a Zenoh query: its request decoded for the operation of its key, the reply or
//! error reply sent back.

use crate::protocol::{self, ErrorCode, Header, MsgType, ProtoError, Request};
use tracing::{debug, warn};
use zenoh::query::Query;
use zenoh::Wait;

/// Decodes the request of `query`, received on the key of `op`: its type must be `op`.
pub(super) fn decode(
    op: MsgType,
    query: &Query,
    max_len: usize,
) -> Result<(Header, Request), ProtoError> {
    let payload = query.payload().map(|p| p.to_bytes());
    let (h, req) = protocol::decode_request(payload.as_deref().unwrap_or(&[]), max_len)?;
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

/// Sends `bytes` as the reply to `query`.
pub(super) fn send(query: &Query, bytes: Vec<u8>) {
    let key = query.key_expr().clone();
    if let Err(e) = query.reply(key, bytes).wait() {
        warn!(key = %query.key_expr(), "cannot send reply: {e}");
    }
}

/// Answers `query` with an error, echoing its request id when readable.
pub(super) fn send_error(query: &Query, e: &ProtoError) {
    debug!(key = %query.key_expr(), "error reply: {e}");
    let id = query
        .payload()
        .map_or(0, |p| protocol::peek_request_id(&p.to_bytes()));
    let bytes = protocol::encode_error(id, e);
    if query.key_expr().as_str().contains(['*', '$']) {
        // A reply cannot carry a wildcard key: send it as a Zenoh error reply.
        if let Err(e) = query.reply_err(bytes).wait() {
            warn!("cannot send error reply: {e}");
        }
    } else {
        send(query, bytes);
    }
}

/// Answers `query` with the outcome of `answer`.
pub(super) fn reply(query: &Query, answer: Result<Vec<u8>, ProtoError>) {
    match answer {
        Ok(bytes) => send(query, bytes),
        Err(e) => send_error(query, &e),
    }
}
