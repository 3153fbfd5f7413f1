//! What crosses the network: frames of one kind, session and step, a payload, and an
//! HMAC-SHA256 tag over all of them and the run id with the [`RunKey`]. Numbers travel as their
//! little-endian bits (`f64::to_le_bytes`), so a controller across the link sees the same
//! [`Input`] to the bit, and its [`Output`] comes back unchanged.

use samples::{Estimate, Header, InstanceId, Reference};

use crate::io::{Input, Limits, Output};
use crate::key::RunKey;
use model::Params;

/// Bytes of a session id (chosen at random by the remote for each join).
pub const SESSION_BYTES: usize = 16;
/// A remote's session: one join, one session id.
pub type SessionId = [u8; SESSION_BYTES];

/// Bytes of the tag.
const TAG_BYTES: usize = 32;
/// Bytes before the payload: kind, session, step.
const HEAD_BYTES: usize = 1 + SESSION_BYTES + 8;

/// What a frame says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    /// Remote -> supervisor host: join (payload: protocol version, description).
    Hello = 1,
    /// Supervisor host -> remote: admitted (payload: the run id).
    Welcome = 2,
    /// Supervisor host -> remote: the input of a step.
    Input = 3,
    /// Remote -> supervisor host: the output of a step.
    Output = 4,
    /// Supervisor host -> remote: the run is over for this controller.
    Bye = 5,
}

impl Kind {
    fn of(byte: u8) -> Option<Self> {
        [Self::Hello, Self::Welcome, Self::Input, Self::Output, Self::Bye]
            .into_iter()
            .find(|k| *k as u8 == byte)
    }
}

/// An authenticated message.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// What it says.
    pub kind: Kind,
    /// The remote's session.
    pub session: SessionId,
    /// The lockstep step it is about (0 for hello, welcome and bye).
    pub step: u64,
    /// Its content.
    pub payload: Vec<u8>,
}

/// A frame or payload that cannot be read.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WireError {
    /// The tag does not match: made with another key (or altered on the way).
    #[error("the message does not carry this run's key (wrong key, or altered on the way)")]
    BadKey,
    /// Too short, or of an unknown kind.
    #[error("malformed message: {0}")]
    Malformed(&'static str),
}

impl Frame {
    /// The frame's bytes with its tag for run `run`.
    pub fn seal(&self, key: &RunKey, run: &str) -> Vec<u8> {
        let mut bytes = Vec::with_capacity(HEAD_BYTES + self.payload.len() + TAG_BYTES);
        bytes.push(self.kind as u8);
        bytes.extend_from_slice(&self.session);
        bytes.extend_from_slice(&self.step.to_le_bytes());
        bytes.extend_from_slice(&self.payload);
        let tag = ring::hmac::sign(&key.hmac(), &tagged(run, &bytes));
        bytes.extend_from_slice(tag.as_ref());
        bytes
    }

    /// The frame of `bytes` if its tag is run `run`'s with `key`.
    pub fn open(bytes: &[u8], key: &RunKey, run: &str) -> Result<Self, WireError> {
        if bytes.len() < HEAD_BYTES + TAG_BYTES {
            return Err(WireError::Malformed("shorter than a frame"));
        }
        let (body, tag) = bytes.split_at(bytes.len() - TAG_BYTES);
        ring::hmac::verify(&key.hmac(), &tagged(run, body), tag).map_err(|_| WireError::BadKey)?;
        let kind = Kind::of(body[0]).ok_or(WireError::Malformed("unknown kind"))?;
        let mut session = [0; SESSION_BYTES];
        session.copy_from_slice(&body[1..=SESSION_BYTES]);
        let step = u64::from_le_bytes(body[1 + SESSION_BYTES..HEAD_BYTES].try_into().unwrap());
        Ok(Self { kind, session, step, payload: body[HEAD_BYTES..].to_vec() })
    }
}

/// What the tag covers: the run id (length-prefixed) and the frame.
fn tagged(run: &str, body: &[u8]) -> Vec<u8> {
    let mut data = Vec::with_capacity(8 + run.len() + body.len());
    data.extend_from_slice(&(run.len() as u64).to_le_bytes());
    data.extend_from_slice(run.as_bytes());
    data.extend_from_slice(body);
    data
}

/// Appends numbers as little-endian bits.
#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn f64s(&mut self, values: &[f64]) {
        values.iter().for_each(|v| self.0.extend_from_slice(&v.to_le_bytes()));
    }
    fn u64(&mut self, value: u64) {
        self.0.extend_from_slice(&value.to_le_bytes());
    }
    fn header(&mut self, header: &Header) {
        self.u64(header.step);
        self.f64s(&[header.sim_time]);
        self.u64(header.sender.0);
    }
}

/// Reads what a [`Writer`] wrote.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn word(&mut self) -> Result<[u8; 8], WireError> {
        let (word, rest) = self.0.split_at_checked(8).ok_or(WireError::Malformed("too short"))?;
        self.0 = rest;
        Ok(word.try_into().unwrap())
    }
    fn u64(&mut self) -> Result<u64, WireError> {
        self.word().map(u64::from_le_bytes)
    }
    fn f64(&mut self) -> Result<f64, WireError> {
        self.word().map(f64::from_le_bytes)
    }
    fn f64s<const N: usize>(&mut self) -> Result<[f64; N], WireError> {
        let mut values = [0.0; N];
        for v in &mut values {
            *v = self.f64()?;
        }
        Ok(values)
    }
    fn header(&mut self) -> Result<Header, WireError> {
        Ok(Header { step: self.u64()?, sim_time: self.f64()?, sender: InstanceId(self.u64()?) })
    }
    fn done(&self) -> Result<(), WireError> {
        if self.0.is_empty() { Ok(()) } else { Err(WireError::Malformed("trailing bytes")) }
    }
}

/// The payload of an [`Kind::Input`] frame.
pub fn encode_input(input: &Input) -> Vec<u8> {
    let mut w = Writer::default();
    w.u64(input.step);
    w.f64s(&[input.time]);
    let e = &input.estimate;
    w.header(&e.header);
    for part in [&e.q[..], &e.dq, &e.disturbance] {
        w.f64s(part);
    }
    let r = &input.reference;
    w.header(&r.header);
    for part in [&r.q[..], &r.dq, &r.ddq, &r.tau_ff] {
        w.f64s(part);
    }
    w.u64(r.obstacle_count);
    for part in [&r.obstacle_normal[..], &r.obstacle_offset, &r.obstacle_speed, &r.obstacle_disc] {
        w.f64s(part);
    }
    w.f64s(&input.applied_tau_v);
    let l = &input.limits;
    w.f64s(&[l.period, l.theta_max, l.tau_max]);
    w.f64s(&l.omega);
    w.f64s(&l.params.to_array());
    w.u64(u64::from(input.taking_over));
    w.0
}

/// The [`Input`] of an [`Kind::Input`] frame's payload.
pub fn decode_input(payload: &[u8]) -> Result<Input, WireError> {
    let mut r = Reader(payload);
    let step = r.u64()?;
    let time = r.f64()?;
    let estimate =
        Estimate { header: r.header()?, q: r.f64s()?, dq: r.f64s()?, disturbance: r.f64s()? };
    let reference = Reference {
        header: r.header()?,
        q: r.f64s()?,
        dq: r.f64s()?,
        ddq: r.f64s()?,
        tau_ff: r.f64s()?,
        obstacle_count: r.u64()?,
        obstacle_normal: r.f64s()?,
        obstacle_offset: r.f64s()?,
        obstacle_speed: r.f64s()?,
        obstacle_disc: r.f64s()?,
    };
    let applied_tau_v = r.f64s()?;
    let limits = Limits {
        period: r.f64()?,
        theta_max: r.f64()?,
        tau_max: r.f64()?,
        omega: r.f64s()?,
        params: Params::from_array(r.f64s()?),
    };
    let taking_over = r.u64()? != 0;
    r.done()?;
    Ok(Input { step, time, estimate, reference, applied_tau_v, limits, taking_over })
}

/// Bits of the output's presence word: which optional diagnostics follow.
const HAS_TAU: u64 = 1;
const HAS_NOMINAL: u64 = 2;
const HAS_BARRIER: u64 = 4;

/// The payload of an [`Kind::Output`] frame.
pub fn encode_output(output: &Output) -> Vec<u8> {
    let mut w = Writer::default();
    let present = u64::from(output.tau.is_some()) * HAS_TAU
        | u64::from(output.nominal_tau_v.is_some()) * HAS_NOMINAL
        | u64::from(output.barrier.is_some()) * HAS_BARRIER;
    w.u64(present);
    w.u64(output.flags);
    w.f64s(&output.tau_v);
    w.f64s(&output.tau.unwrap_or_default());
    w.f64s(&output.nominal_tau_v.unwrap_or_default());
    w.f64s(&[output.barrier.unwrap_or_default()]);
    w.0
}

/// The [`Output`] of an [`Kind::Output`] frame's payload.
pub fn decode_output(payload: &[u8]) -> Result<Output, WireError> {
    let mut r = Reader(payload);
    let present = r.u64()?;
    let flags = r.u64()?;
    let tau_v = r.f64s()?;
    let (tau, nominal_tau_v, barrier) = (r.f64s()?, r.f64s()?, r.f64()?);
    r.done()?;
    Ok(Output {
        tau_v,
        tau: Some(tau).filter(|_| present & HAS_TAU != 0),
        nominal_tau_v: Some(nominal_tau_v).filter(|_| present & HAS_NOMINAL != 0),
        barrier: Some(barrier).filter(|_| present & HAS_BARRIER != 0),
        flags,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An input whose every number differs, with bit patterns text would not keep.
    fn odd_input() -> Input {
        let mut n = 0.0_f64;
        let mut next = || {
            n += 1.0;
            (n * std::f64::consts::PI).sin() / 3.0 + f64::EPSILON * n
        };
        let mut estimate = Estimate::default();
        estimate.q.iter_mut().chain(&mut estimate.dq).for_each(|v| *v = next());
        estimate.disturbance = [next(), -0.0, f64::MIN_POSITIVE / 2.0, next()];
        estimate.header = Header { step: 41, sim_time: next(), sender: InstanceId(7) };
        let mut reference = Reference { obstacle_count: 3, ..Reference::default() };
        reference.obstacle_disc.iter_mut().for_each(|v| *v = next());
        reference.tau_ff = [next(), next(), next()];
        Input {
            step: 41,
            time: 0.41,
            estimate,
            reference,
            applied_tau_v: [next(), next(), next()],
            limits: Limits {
                period: 0.01,
                theta_max: next(),
                tau_max: 4.0,
                omega: [next(); 9],
                params: Params::default(),
            },
            taking_over: true,
        }
    }

    #[test]
    fn inputs_and_outputs_cross_bit_for_bit() {
        let input = odd_input();
        let back = decode_input(&encode_input(&input)).unwrap();
        assert_eq!(back, input);
        assert_eq!(back.estimate.disturbance[1].to_bits(), (-0.0_f64).to_bits());
        let output = Output {
            tau_v: [0.1, -0.2, 1e-300],
            tau: None,
            nominal_tau_v: Some([1.0 / 3.0, 2.0, -0.0]),
            barrier: Some(-1.5),
            flags: 5,
        };
        assert_eq!(decode_output(&encode_output(&output)).unwrap(), output);
        assert!(decode_output(&encode_output(&output)[1..]).is_err());
    }

    #[test]
    fn a_frame_opens_only_with_its_key_and_run() {
        let key = RunKey::generate().unwrap();
        let frame = Frame { kind: Kind::Output, session: [9; 16], step: 12, payload: vec![1, 2] };
        let sealed = frame.seal(&key, "run-1");
        assert_eq!(Frame::open(&sealed, &key, "run-1").unwrap(), frame);
        let other = RunKey::generate().unwrap();
        assert_eq!(Frame::open(&sealed, &other, "run-1"), Err(WireError::BadKey));
        assert_eq!(Frame::open(&sealed, &key, "run-2"), Err(WireError::BadKey));
        let mut altered = sealed.clone();
        altered[1 + SESSION_BYTES] ^= 1; // the step
        assert_eq!(Frame::open(&altered, &key, "run-1"), Err(WireError::BadKey));
        assert!(matches!(Frame::open(&sealed[..10], &key, "run-1"), Err(WireError::Malformed(_))));
    }
}
