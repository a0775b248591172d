//! Session capabilities (PROTOCOL.md § Authentication): the secret token a server creates
//! at open, and the HMAC-SHA256 tags that carry it. A session request is tagged with its
//! token over its key and payload, and so is every reply to an authenticated request: knowing
//! a session id, or sniffing its requests, is not enough to send it a request or to forge a
//! reply. Tags travel in the Zenoh attachment of the query or reply; the message itself is
//! unchanged. Pure: no I/O.

use ring::hmac;
use ring::rand::{SecureRandom, SystemRandom};

/// Bytes of a session token (its hex text has twice as many characters).
pub const TOKEN_LEN: usize = 32;
/// Bytes of a tag (HMAC-SHA256).
pub const TAG_LEN: usize = 32;

/// Domain of a request tag.
const REQUEST: u8 = b'Q';
/// Domain of a reply tag.
const REPLY: u8 = b'R';

/// The key of one session: the token, as the HMAC key of its tags.
#[derive(Clone)]
pub struct SessionKey(hmac::Key);

impl std::fmt::Debug for SessionKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SessionKey(..)")
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

impl SessionKey {
    /// A new random token (from the operating system's generator) and its key; `None` if
    /// the generator fails.
    pub fn generate() -> Option<(String, Self)> {
        let mut token = [0u8; TOKEN_LEN];
        SystemRandom::new().fill(&mut token).ok()?;
        Some((hex(&token), Self::from_bytes(&token)))
    }

    fn from_bytes(token: &[u8]) -> Self {
        Self(hmac::Key::new(hmac::HMAC_SHA256, token))
    }

    /// The key of a token in its hex form (as the open reply sends it); `None` if it is not
    /// `2 * TOKEN_LEN` hex digits.
    pub fn from_hex(token: &str) -> Option<Self> {
        if token.len() != 2 * TOKEN_LEN || !token.is_ascii() {
            return None;
        }
        let bytes: Option<Vec<u8>> = (0..TOKEN_LEN)
            .map(|i| u8::from_str_radix(&token[2 * i..2 * i + 2], 16).ok())
            .collect();
        bytes.map(|b| Self::from_bytes(&b))
    }

    fn tag(&self, domain: u8, key: &str, payload: &[u8]) -> hmac::Tag {
        let mut ctx = hmac::Context::with_key(&self.0);
        ctx.update(&[domain]);
        ctx.update(key.as_bytes());
        ctx.update(&[0]);
        ctx.update(payload);
        ctx.sign()
    }

    fn verify(&self, domain: u8, key: &str, payload: &[u8], tag: &[u8]) -> bool {
        // Recomputed and compared in constant time (`hmac::verify` would need the key and
        // the payload copied into one slice).
        let expected = self.tag(domain, key, payload);
        tag.len() == TAG_LEN && ct_eq(expected.as_ref(), tag)
    }

    /// The tag of a request with `payload` on `key`.
    pub fn request_tag(&self, key: &str, payload: &[u8]) -> Vec<u8> {
        self.tag(REQUEST, key, payload).as_ref().to_vec()
    }

    /// Whether `tag` is the tag of a request with `payload` on `key` (constant time).
    pub fn verify_request(&self, key: &str, payload: &[u8], tag: &[u8]) -> bool {
        self.verify(REQUEST, key, payload, tag)
    }

    /// The tag of a reply with `payload` to a request on `key`.
    pub fn reply_tag(&self, key: &str, payload: &[u8]) -> Vec<u8> {
        self.tag(REPLY, key, payload).as_ref().to_vec()
    }

    /// Whether `tag` is the tag of a reply with `payload` to a request on `key` (constant
    /// time).
    pub fn verify_reply(&self, key: &str, payload: &[u8], tag: &[u8]) -> bool {
        self.verify(REPLY, key, payload, tag)
    }
}

/// Constant-time equality of two tags of the same length.
fn ct_eq(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tags_bind_token_key_payload_and_direction() {
        let (token, k) = SessionKey::generate().unwrap();
        assert_eq!(token.len(), 2 * TOKEN_LEN);
        let same = SessionKey::from_hex(&token).unwrap();
        let (_, other) = SessionKey::generate().unwrap();
        let t = k.request_tag("clutch/a/s/step", b"x");
        assert!(same.verify_request("clutch/a/s/step", b"x", &t));
        assert!(!other.verify_request("clutch/a/s/step", b"x", &t));
        assert!(!k.verify_request("clutch/a/s/close", b"x", &t));
        assert!(!k.verify_request("clutch/a/s/step", b"y", &t));
        assert!(!k.verify_reply("clutch/a/s/step", b"x", &t));
        assert!(!k.verify_request("clutch/a/s/step", b"x", &t[..31]));
        assert!(SessionKey::from_hex("zz").is_none());
        assert!(SessionKey::from_hex(&"g".repeat(64)).is_none());
    }
}
