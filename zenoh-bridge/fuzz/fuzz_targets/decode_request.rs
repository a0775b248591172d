//! Fuzz target of the request decoder (and of the reply decoders the clients use): any bytes
//! give `Ok` or a `ProtoError`, never a panic, and accepted requests re-encode consistently.
#![no_main]

use libfuzzer_sys::fuzz_target;
use zenoh_bridge::protocol::{self, Request, StepReply};

fuzz_target!(|data: &[u8]| {
    let _ = protocol::peek_request_id(data);
    if let Ok((h, req)) = protocol::decode_request(data, 1 << 20) {
        // A decoded step re-encodes to the same bytes.
        // (`d = 0` is read as one entry per env but encoded as `d = 1`.)
        if let Request::Step { actions, action_dim } = &req {
            if h.d != 0 {
                assert_eq!(
                    protocol::encode_step_entries(h.request_id, *action_dim, actions),
                    data
                );
            }
        }
    }
    if let Ok(f) = protocol::decode_frame(data, usize::MAX) {
        let _ = StepReply::decode(&f);
        let _ = protocol::decode_obs(&f);
        let _ = protocol::reply_error(&f);
    }
});
