//! Catch-up histories for restarted components.
//!
//! A stateful component that dies mid-run (the plant, the estimator) is restarted with the input
//! samples of every step before the one it rejoins at, written by the supervisor to its stdin.
//! The new process replays them through its stage before it joins the bus, so it resumes in
//! exactly the state the dead one had: the stages are deterministic functions of their inputs.
//!
//! Wire format: each sample as its field values in [`Record::visit`] order, one 8-byte
//! little-endian word per value (floats by their bits, arrays element by element), samples back
//! to back. Only samples made of numbers can be encoded (no text).

use bus::samples::{Header, InstanceId, Measurement, Record, Tick, Value};

/// A history that cannot be decoded.
#[derive(Debug, thiserror::Error)]
pub enum CatchUpError {
    /// The byte count is not a whole number of samples.
    #[error(
        "catch-up history of {bytes} bytes is not a whole number of {type_name} samples ({sample_bytes} bytes each)"
    )]
    Length {
        /// Bytes received.
        bytes: usize,
        /// The sample type.
        type_name: &'static str,
        /// Bytes per sample.
        sample_bytes: usize,
    },
    /// The samples are not the consecutive steps 0, 1, 2, ...
    #[error("catch-up history: sample {index} is of step {step}, expected step {index}")]
    Order {
        /// Position in the history.
        index: usize,
        /// The step the sample carries.
        step: u64,
    },
}

/// A sample type that can be rebuilt from its words.
pub trait Replayable: Record {
    /// Rebuilds a sample from its words in [`Record::visit`] order (exactly [`words_per_sample`]
    /// of them).
    fn from_words(words: &[u64]) -> Self;
}

/// Number of words one sample of `T` takes.
pub fn words_per_sample<T: Record>() -> usize {
    let mut n = 0;
    T::default().visit(&mut |_, value| {
        n += match value {
            Value::U64(_) | Value::F64(_) => 1,
            Value::F64s(v) => v.len(),
            Value::U64s(v) => v.len(),
            Value::Text(_) => 0,
        }
    });
    n
}

/// The history a restarted process gets: its inputs so far, encoded, and whether the last one
/// is a live input (the dead process never published that step's output, and the plant has
/// already moved on from it, so the new process steps it after it joins instead of replaying it).
#[derive(Clone, Debug)]
pub struct History {
    /// The samples in the wire format.
    pub bytes: Vec<u8>,
    /// Whether the last sample is the first live input.
    pub last_is_live: bool,
}

impl History {
    /// A history of `samples`, all to replay.
    pub fn replay<T: Record>(samples: &[T]) -> Self {
        Self { bytes: encode(samples), last_is_live: false }
    }
}

/// Encodes `samples` in the wire format.
pub fn encode<T: Record>(samples: &[T]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(samples.len() * words_per_sample::<T>() * 8);
    for sample in samples {
        sample.visit(&mut |_, value| match value {
            Value::U64(v) => bytes.extend_from_slice(&v.to_le_bytes()),
            Value::F64(v) => bytes.extend_from_slice(&v.to_bits().to_le_bytes()),
            Value::F64s(v) => {
                v.iter().for_each(|x| bytes.extend_from_slice(&x.to_bits().to_le_bytes()))
            }
            Value::U64s(v) => v.iter().for_each(|x| bytes.extend_from_slice(&x.to_le_bytes())),
            Value::Text(_) => {}
        });
    }
    bytes
}

/// Decodes a history of consecutive steps `0, 1, 2, ...`.
pub fn decode<T: Replayable>(bytes: &[u8]) -> Result<Vec<T>, CatchUpError> {
    let sample_bytes = words_per_sample::<T>() * 8;
    if bytes.len() % sample_bytes != 0 {
        return Err(CatchUpError::Length {
            bytes: bytes.len(),
            type_name: T::TYPE_NAME,
            sample_bytes,
        });
    }
    let mut words = Vec::with_capacity(sample_bytes / 8);
    bytes
        .chunks_exact(sample_bytes)
        .enumerate()
        .map(|(index, chunk)| {
            words.clear();
            words.extend(
                chunk
                    .chunks_exact(8)
                    .map(|w| u64::from_le_bytes(w.try_into().expect("chunks of 8 bytes"))),
            );
            let sample = T::from_words(&words);
            let step = sample.header().step;
            if step == index as u64 { Ok(sample) } else { Err(CatchUpError::Order { index, step }) }
        })
        .collect()
}

/// Reads words off the front of a slice.
struct Words<'a>(&'a [u64]);

impl Words<'_> {
    fn u64(&mut self) -> u64 {
        let (first, rest) = self.0.split_first().expect("sized by words_per_sample");
        self.0 = rest;
        *first
    }

    fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }

    fn f64s<const N: usize>(&mut self) -> [f64; N] {
        std::array::from_fn(|_| self.f64())
    }

    fn header(&mut self) -> Header {
        Header { step: self.u64(), sim_time: self.f64(), sender: InstanceId(self.u64()) }
    }
}

impl Replayable for Tick {
    fn from_words(words: &[u64]) -> Self {
        let mut w = Words(words);
        Tick {
            header: w.header(),
            tau_v: w.f64s(),
            source: InstanceId(w.u64()),
            active_controller: InstanceId(w.u64()),
        }
    }
}

impl Replayable for Measurement {
    fn from_words(words: &[u64]) -> Self {
        let mut w = Words(words);
        Measurement { header: w.header(), y: w.f64s(), applied_tau_v: w.f64s() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tick(step: u64) -> Tick {
        Tick {
            header: Header { step, sim_time: step as f64 * 1e-3, sender: InstanceId(1) },
            tau_v: [0.1 * step as f64, -0.0, f64::MIN_POSITIVE],
            source: InstanceId(100 + step),
            active_controller: InstanceId(101),
        }
    }

    #[test]
    fn ticks_and_measurements_round_trip_bit_for_bit() {
        let ticks: Vec<Tick> = (0..5).map(tick).collect();
        let decoded: Vec<Tick> = decode(&encode(&ticks)).unwrap();
        assert_eq!(decoded, ticks);
        assert_eq!(decoded[0].tau_v[1].to_bits(), (-0.0f64).to_bits(), "sign of zero kept");
        let measurements: Vec<Measurement> = (0..3)
            .map(|k| Measurement {
                header: Header { step: k, sim_time: k as f64, sender: InstanceId(2) },
                y: [1.0, 2.0, 3.0, 4.0, k as f64],
                applied_tau_v: [5.0, 6.0, 7.0],
            })
            .collect();
        assert_eq!(decode::<Measurement>(&encode(&measurements)).unwrap(), measurements);
        assert_eq!(encode(&measurements).len(), 3 * 11 * 8, "header 3 + y 5 + applied 3 words");
    }

    #[test]
    fn a_cut_or_reordered_history_is_refused() {
        let bytes = encode(&[tick(0), tick(1)]);
        assert!(matches!(
            decode::<Tick>(&bytes[..bytes.len() - 3]),
            Err(CatchUpError::Length { .. })
        ));
        let swapped = encode(&[tick(1), tick(0)]);
        assert!(matches!(decode::<Tick>(&swapped), Err(CatchUpError::Order { index: 0, step: 1 })));
        assert!(decode::<Tick>(&[]).unwrap().is_empty());
    }
}
