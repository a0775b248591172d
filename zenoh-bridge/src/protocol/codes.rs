//! The numbered codes of the wire (message types, error codes) and the error they make.
//!
//! Each code is listed once, with its number and its name, in a [`wire_codes!`] table: the
//! enum and every conversion (number, name, both ways) are generated from it, so that the
//! tables cannot disagree.

use std::fmt;

/// An enum of wire codes from one table of `Variant = number => "name"`, with
/// `$from_number(number)`, `name()` and `from_name(name)`.
macro_rules! wire_codes {
    (
        $(#[$meta:meta])*
        pub enum $enum:ident: $repr:ident, fn $from_number:ident {
            $( $(#[$doc:meta])* $variant:ident = $number:literal => $name:literal, )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr($repr)]
        pub enum $enum {
            $( $(#[$doc])* $variant = $number, )+
        }

        impl $enum {
            /// Every code, in table order.
            pub const ALL: &'static [Self] = &[$(Self::$variant),+];

            /// The code of a number, if any.
            pub fn $from_number(number: $repr) -> Option<Self> {
                match number {
                    $( $number => Some(Self::$variant), )+
                    _ => None,
                }
            }

            /// The code's name on the wire.
            pub fn name(self) -> &'static str {
                match self {
                    $( Self::$variant => $name, )+
                }
            }

            /// The code of a name, if any.
            pub fn from_name(name: &str) -> Option<Self> {
                match name {
                    $( $name => Some(Self::$variant), )+
                    _ => None,
                }
            }
        }
    };
}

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
}

wire_codes! {
    /// Error codes of an error reply (PROTOCOL.md § Errors); the name is the reply's `error`.
    pub enum ErrorCode: u16, fn from_u16 {
        /// The message does not follow the layout (bad magic, trailing bytes, bad JSON, bad
        /// flags, type and key disagree, …).
        Malformed = 1 => "malformed",
        /// The message is shorter than its header says.
        Truncated = 2 => "truncated",
        /// The message (or what its header declares) exceeds the server's size limit.
        Oversized = 3 => "oversized",
        /// Unknown message type or key operation, or a reply type sent as a request.
        UnknownType = 4 => "unknown_type",
        /// Protocol version not spoken by the server.
        UnsupportedVersion = 5 => "unsupported_version",
        /// No session with this id on this server.
        UnknownSession = 6 => "unknown_session",
        /// Request id neither newer nor a byte-identical retry, or step before the first reset.
        OutOfOrder = 7 => "out_of_order",
        /// The environment rejected an argument (bad config field, wrong number of actions,
        /// NaN action, bad snapshot, …).
        InvalidArgument = 8 => "invalid_argument",
        /// A server limit (sessions, envs per session) would be exceeded.
        LimitExceeded = 9 => "limit_exceeded",
        /// The session's request queue is full.
        Busy = 10 => "busy",
        /// A server fault (a bug): the request was not executed.
        Internal = 11 => "internal",
        /// A transmission counter not larger than the session's (or client's) last one: a
        /// replayed transmission, answered with nothing else. A client that gets it for its
        /// own transmission sends the same request again with a new counter.
        Replayed = 12 => "replayed",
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

/// A `malformed` error: what most layout checks answer.
pub(super) fn malformed(message: impl Into<String>) -> ProtoError {
    ProtoError::new(ErrorCode::Malformed, message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_round_trips_through_its_number_and_name() {
        for &t in MsgType::ALL {
            assert_eq!(MsgType::from_u8(t as u8), Some(t));
            assert_eq!(MsgType::from_name(t.name()), Some(t));
        }
        for &c in ErrorCode::ALL {
            assert_eq!(ErrorCode::from_u16(c as u16), Some(c));
            assert_eq!(ErrorCode::from_name(c.name()), Some(c));
        }
        assert_eq!(MsgType::from_u8(0x09), None);
        assert_eq!(ErrorCode::from_u16(0), None);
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
}
