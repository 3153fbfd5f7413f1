//! The messages between the run's [gate](super::gate) and a remote's
//! [proxy](super::proxy) over their Unix socket: a kind byte, the length (`u32`, little
//! endian) and the bytes. Inputs and outputs cross in `link::wire`'s encoding, as on the
//! network.

use std::io::{self, Read, Write};

/// Proxy to gate, first message: the proxy is the run's controller (`remote = true`).
pub const FIRST: u8 = b'F';
/// Proxy to gate, first message: the proxy attaches as a standby.
pub const STANDBY: u8 = b'S';
/// Gate to proxy: the remote it is handed, as `ballbot ps` is to list it.
pub const DESCRIBE: u8 = b'D';
/// Proxy to gate: a step's input for the remote.
pub const INPUT: u8 = b'I';
/// Gate to proxy: the remote's output of that step.
pub const OUTPUT: u8 = b'O';
/// Gate to proxy: the step failed (the link's error, as text).
pub const FAILED: u8 = b'E';
/// Proxy to gate: the run is over for the remote, tell it so.
pub const BYE: u8 = b'B';

/// Longest message accepted (an input is a few hundred bytes).
const MAX_LEN: usize = 1 << 20;

/// Sends one message.
pub fn send(to: &mut impl Write, kind: u8, bytes: &[u8]) -> io::Result<()> {
    let len = u32::try_from(bytes.len()).map_err(io::Error::other)?;
    let mut message = Vec::with_capacity(5 + bytes.len());
    message.push(kind);
    message.extend_from_slice(&len.to_le_bytes());
    message.extend_from_slice(bytes);
    to.write_all(&message)
}

/// Receives one message: its kind and bytes (an error at the other end's close).
pub fn receive(from: &mut impl Read) -> io::Result<(u8, Vec<u8>)> {
    let mut head = [0u8; 5];
    from.read_exact(&mut head)?;
    let len = u32::from_le_bytes([head[1], head[2], head[3], head[4]]) as usize;
    if len > MAX_LEN {
        return Err(io::Error::other(format!("a message of {len} bytes")));
    }
    let mut bytes = vec![0u8; len];
    from.read_exact(&mut bytes)?;
    Ok((head[0], bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_message_reads_back_as_sent_and_a_cut_one_is_an_error() {
        let mut wire = Vec::new();
        send(&mut wire, INPUT, b"abc").unwrap();
        send(&mut wire, BYE, b"").unwrap();
        let mut from = wire.as_slice();
        assert_eq!(receive(&mut from).unwrap(), (INPUT, b"abc".to_vec()));
        assert_eq!(receive(&mut from).unwrap(), (BYE, Vec::new()));
        assert!(receive(&mut from).is_err(), "nothing left");
        assert!(receive(&mut &wire[..6]).is_err(), "a cut message");
    }
}
