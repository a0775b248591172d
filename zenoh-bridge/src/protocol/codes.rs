//! The numbered codes of the wire: the [`wire_codes!`] macro that makes their tables, the
//! error codes and the error they make. (The message types' table stands in `operations`,
//! with the operations it numbers.)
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
pub(super) use wire_codes;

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
        for &c in ErrorCode::ALL {
            assert_eq!(ErrorCode::from_u16(c as u16), Some(c));
            assert_eq!(ErrorCode::from_name(c.name()), Some(c));
        }
        assert_eq!(ErrorCode::from_u16(0), None);
    }
}
