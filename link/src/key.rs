//! [`RunKey`]: the secret a run shares with its remote controllers. Every message over the
//! link carries an HMAC-SHA256 tag made with it ([`crate::wire`]), so only a host that holds
//! the key can command the run.

use ring::rand::{SecureRandom, SystemRandom};

/// Environment variable with the run key, hex (read by both ends when no key is given).
pub const KEY_ENV: &str = "BALLBOT_RUN_KEY";

/// Bytes of a run key: 256 bits.
pub const KEY_BYTES: usize = 32;

/// A run's 256-bit key.
#[derive(Clone, PartialEq, Eq)]
pub struct RunKey([u8; KEY_BYTES]);

/// A run key that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// Not 64 hex digits.
    #[error("the run key must be {digits} hex digits (as `ballbot run --listen` prints it), not {0:?}", digits = 2 * KEY_BYTES)]
    Malformed(String),
    /// The system's random source failed.
    #[error("no random run key: the system's random source failed")]
    NoRandom,
}

impl RunKey {
    /// A fresh key from the system's random source.
    pub fn generate() -> Result<Self, KeyError> {
        random().map(Self)
    }

    /// The key of 64 hex digits `text` (surrounding white space ignored).
    pub fn parse(text: &str) -> Result<Self, KeyError> {
        let text = text.trim();
        let malformed = || KeyError::Malformed(text.to_owned());
        if text.len() != 2 * KEY_BYTES || !text.is_ascii() {
            return Err(malformed());
        }
        let mut key = [0; KEY_BYTES];
        for (byte, pair) in key.iter_mut().zip(text.as_bytes().chunks(2)) {
            let pair = std::str::from_utf8(pair).map_err(|_| malformed())?;
            *byte = u8::from_str_radix(pair, 16).map_err(|_| malformed())?;
        }
        Ok(Self(key))
    }

    /// The key of [`KEY_ENV`], if it is set.
    pub fn from_env() -> Result<Option<Self>, KeyError> {
        std::env::var(KEY_ENV).ok().map(|text| Self::parse(&text)).transpose()
    }

    /// The key as 64 lower-case hex digits.
    pub fn hex(&self) -> String {
        hex(&self.0)
    }

    /// The HMAC-SHA256 key.
    pub(crate) fn hmac(&self) -> ring::hmac::Key {
        ring::hmac::Key::new(ring::hmac::HMAC_SHA256, &self.0)
    }
}

impl std::fmt::Debug for RunKey {
    /// Never prints the secret.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RunKey(..)")
    }
}

/// `bytes` as lower-case hex digits.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// `N` bytes from the system's random source.
pub(crate) fn random<const N: usize>() -> Result<[u8; N], KeyError> {
    let mut bytes = [0; N];
    SystemRandom::new().fill(&mut bytes).map_err(|_| KeyError::NoRandom)?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_reads_back_from_its_hex_and_malformed_ones_are_refused() {
        let key = RunKey::generate().unwrap();
        assert_eq!(RunKey::parse(&key.hex()).unwrap(), key);
        assert_ne!(RunKey::generate().unwrap(), key);
        assert!(matches!(RunKey::parse("abc"), Err(KeyError::Malformed(_))));
        assert!(RunKey::parse(&"g".repeat(64)).is_err());
        assert!(!format!("{key:?}").contains(&key.hex()));
    }
}
