//! Session capabilities and client identities (PROTOCOL.md § Authentication): the secret
//! token a server creates at open, the HMAC-SHA256 tags that carry it, and the Ed25519 key
//! of a client process that signs its open requests.
//!
//! A session request carries a transmission counter (strictly increasing over the session's
//! transmissions, retries included) and the tag of the token over its key, that counter and
//! its payload; the reply to it carries the tag over the key, the same counter and the
//! reply's payload. So knowing a session id, or sniffing its requests, is not enough to send
//! it a request or to forge a reply; a replayed transmission is recognised by its counter;
//! and a reply answers one transmission only (an old genuine reply does not verify against
//! the counter in flight). Counters and tags travel in the Zenoh attachment of the query or
//! reply; the message itself is unchanged. Pure: no I/O.

use ring::hmac;
use ring::rand::{SecureRandom, SystemRandom};
use ring::signature::{self, Ed25519KeyPair, KeyPair};

/// Bytes of a session token (its hex text has twice as many characters).
pub const TOKEN_LEN: usize = 32;
/// Bytes of a tag (HMAC-SHA256).
pub const TAG_LEN: usize = 32;
/// Bytes of the transmission counter that precedes a request's tag in its attachment.
pub const COUNTER_LEN: usize = 8;
/// Bytes of a session request's attachment: counter (`u64`, little-endian), then tag.
pub const REQUEST_ATTACHMENT_LEN: usize = COUNTER_LEN + TAG_LEN;
/// Bytes of a client's public key (Ed25519; its hex text is the open request's `client`).
pub const CLIENT_KEY_LEN: usize = 32;
/// Bytes of an open request's attachment: counter, then the Ed25519 signature.
pub const OPEN_ATTACHMENT_LEN: usize = COUNTER_LEN + 64;

/// Domain of a request tag.
const REQUEST: u8 = b'Q';
/// Domain of a reply tag.
const REPLY: u8 = b'R';
/// Domain of an open request's signature.
const OPEN: u8 = b'O';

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

/// The bytes of `text` if it is `2 * len` hex digits.
fn unhex(text: &str, len: usize) -> Option<Vec<u8>> {
    if text.len() != 2 * len || !text.is_ascii() {
        return None;
    }
    (0..len)
        .map(|i| u8::from_str_radix(&text[2 * i..2 * i + 2], 16).ok())
        .collect()
}

/// A request attachment's counter and the rest (tag or signature), if it has the length.
pub fn split_attachment(attachment: &[u8], len: usize) -> Option<(u64, &[u8])> {
    if attachment.len() != len {
        return None;
    }
    let (c, rest) = attachment.split_at(COUNTER_LEN);
    Some((u64::from_le_bytes(c.try_into().ok()?), rest))
}

/// What a tag or signature covers: domain, key, 0, counter, payload.
fn signed_bytes(domain: u8, key: &str, counter: u64, payload: &[u8]) -> Vec<u8> {
    let mut m = Vec::with_capacity(1 + key.len() + 1 + COUNTER_LEN + payload.len());
    m.push(domain);
    m.extend_from_slice(key.as_bytes());
    m.push(0);
    m.extend_from_slice(&counter.to_le_bytes());
    m.extend_from_slice(payload);
    m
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
        unhex(token, TOKEN_LEN).map(|b| Self::from_bytes(&b))
    }

    fn tag(&self, domain: u8, key: &str, counter: u64, payload: &[u8]) -> hmac::Tag {
        let mut ctx = hmac::Context::with_key(&self.0);
        ctx.update(&[domain]);
        ctx.update(key.as_bytes());
        ctx.update(&[0]);
        ctx.update(&counter.to_le_bytes());
        ctx.update(payload);
        ctx.sign()
    }

    fn verify(&self, domain: u8, key: &str, counter: u64, payload: &[u8], tag: &[u8]) -> bool {
        // Recomputed and compared in constant time (`hmac::verify` would need the key and
        // the payload copied into one slice).
        let expected = self.tag(domain, key, counter, payload);
        tag.len() == TAG_LEN && ct_eq(expected.as_ref(), tag)
    }

    /// The attachment of transmission `counter` of a request with `payload` on `key`: the
    /// counter (little-endian), then its tag.
    pub fn request_attachment(&self, key: &str, counter: u64, payload: &[u8]) -> Vec<u8> {
        let mut a = counter.to_le_bytes().to_vec();
        a.extend_from_slice(self.tag(REQUEST, key, counter, payload).as_ref());
        a
    }

    /// The counter of a request attachment, if it is the right one of a request with
    /// `payload` on `key` (constant time).
    pub fn verify_request(&self, key: &str, payload: &[u8], attachment: &[u8]) -> Option<u64> {
        let (counter, tag) = split_attachment(attachment, REQUEST_ATTACHMENT_LEN)?;
        self.verify(REQUEST, key, counter, payload, tag)
            .then_some(counter)
    }

    /// The tag of a reply with `payload` to transmission `counter` of a request on `key`.
    pub fn reply_tag(&self, key: &str, counter: u64, payload: &[u8]) -> Vec<u8> {
        self.tag(REPLY, key, counter, payload).as_ref().to_vec()
    }

    /// Whether `tag` is the tag of a reply with `payload` to transmission `counter` of a
    /// request on `key` (constant time).
    pub fn verify_reply(&self, key: &str, counter: u64, payload: &[u8], tag: &[u8]) -> bool {
        self.verify(REPLY, key, counter, payload, tag)
    }
}

/// The identity of a client process: an Ed25519 key pair whose public key (64 hex digits)
/// is the open request's `client`, the key of the server's per-client quota. Open requests
/// are signed with it over their key, a counter and their payload, so that a process that
/// sniffed an open can neither present the id nor replay the open.
pub struct ClientKey {
    pair: Ed25519KeyPair,
    id: String,
}

impl std::fmt::Debug for ClientKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ClientKey({})", self.id)
    }
}

impl ClientKey {
    /// A new random key (`None` if the operating system's generator fails).
    pub fn generate() -> Option<Self> {
        let rng = SystemRandom::new();
        let pkcs8 = Ed25519KeyPair::generate_pkcs8(&rng).ok()?;
        let pair = Ed25519KeyPair::from_pkcs8(pkcs8.as_ref()).ok()?;
        let id = hex(pair.public_key().as_ref());
        Some(Self { pair, id })
    }

    /// The client id: the public key as 64 hex digits.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The attachment of an open request with `payload` on `key`: `counter`, then the
    /// signature.
    pub fn open_attachment(&self, key: &str, counter: u64, payload: &[u8]) -> Vec<u8> {
        let mut a = counter.to_le_bytes().to_vec();
        let sig = self.pair.sign(&signed_bytes(OPEN, key, counter, payload));
        a.extend_from_slice(sig.as_ref());
        a
    }
}

/// The counter of an open request's attachment if it is signed by client `id` (64 hex
/// digits) over `key` and `payload`.
pub fn verify_open(id: &str, key: &str, payload: &[u8], attachment: &[u8]) -> Option<u64> {
    let public = unhex(id, CLIENT_KEY_LEN)?;
    let (counter, sig) = split_attachment(attachment, OPEN_ATTACHMENT_LEN)?;
    signature::UnparsedPublicKey::new(&signature::ED25519, public)
        .verify(&signed_bytes(OPEN, key, counter, payload), sig)
        .ok()
        .map(|()| counter)
}

/// Constant-time equality of two tags of the same length.
fn ct_eq(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tags_bind_token_key_counter_payload_and_direction() {
        let (token, k) = SessionKey::generate().unwrap();
        assert_eq!(token.len(), 2 * TOKEN_LEN);
        let same = SessionKey::from_hex(&token).unwrap();
        let (_, other) = SessionKey::generate().unwrap();
        let a = k.request_attachment("clutch/a/s/step", 7, b"x");
        assert_eq!(a.len(), REQUEST_ATTACHMENT_LEN);
        assert_eq!(same.verify_request("clutch/a/s/step", b"x", &a), Some(7));
        assert_eq!(other.verify_request("clutch/a/s/step", b"x", &a), None);
        assert_eq!(k.verify_request("clutch/a/s/close", b"x", &a), None);
        assert_eq!(k.verify_request("clutch/a/s/step", b"y", &a), None);
        assert_eq!(k.verify_request("clutch/a/s/step", b"x", &a[..39]), None);
        let mut bumped = a.clone();
        bumped[0] = 8; // another counter with the same tag
        assert_eq!(k.verify_request("clutch/a/s/step", b"x", &bumped), None);
        let t = k.reply_tag("clutch/a/s/step", 7, b"r");
        assert!(k.verify_reply("clutch/a/s/step", 7, b"r", &t));
        assert!(!k.verify_reply("clutch/a/s/step", 6, b"r", &t));
        assert!(!k.verify_reply("clutch/a/s/step", 7, b"x", &a[8..]));
        assert!(SessionKey::from_hex("zz").is_none());
        assert!(SessionKey::from_hex(&"g".repeat(64)).is_none());
    }

    #[test]
    fn open_signatures_bind_the_client_key_counter_and_payload() {
        let c = ClientKey::generate().unwrap();
        let d = ClientKey::generate().unwrap();
        assert_eq!(c.id().len(), 2 * CLIENT_KEY_LEN);
        let a = c.open_attachment("clutch/s/open", 3, b"p");
        assert_eq!(verify_open(c.id(), "clutch/s/open", b"p", &a), Some(3));
        assert_eq!(verify_open(d.id(), "clutch/s/open", b"p", &a), None);
        assert_eq!(verify_open(c.id(), "clutch/t/open", b"p", &a), None);
        assert_eq!(verify_open(c.id(), "clutch/s/open", b"q", &a), None);
        assert_eq!(verify_open("zz", "clutch/s/open", b"p", &a), None);
        let mut bumped = a.clone();
        bumped[0] = 4;
        assert_eq!(verify_open(c.id(), "clutch/s/open", b"p", &bumped), None);
    }
}
