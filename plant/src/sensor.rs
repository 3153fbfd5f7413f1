//! The position and angle sensor: optional seeded Gaussian noise and quantisation.

use crate::NoiseConfig;
use nalgebra::Vector5;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Reads `[x, y, phi_x, phi_y, phi_z]` from the true configuration.
#[derive(Clone, Debug)]
pub struct Sensor {
    noise: Option<(ChaCha8Rng, [f64; 5])>,
    quantization: [f64; 5],
}

impl Sensor {
    /// A sensor with the given noise (standard deviations per output, seeded) and quantisation
    /// steps per output (0 = none).
    pub fn new(noise: Option<NoiseConfig>, quantization: [f64; 5]) -> Self {
        Self { noise: noise.map(|n| (ChaCha8Rng::seed_from_u64(n.seed), n.std_dev)), quantization }
    }

    /// The reading of configuration `q`: noise first, then quantisation.
    pub fn read(&mut self, q: &Vector5<f64>) -> [f64; 5] {
        let mut y: [f64; 5] = (*q).into();
        if let Some((rng, std_dev)) = &mut self.noise {
            for (value, &sd) in y.iter_mut().zip(std_dev.iter()) {
                if sd > 0.0 {
                    *value += Normal::new(0.0, sd).expect("validated std dev").sample(rng);
                }
            }
        }
        for (value, &step) in y.iter_mut().zip(self.quantization.iter()) {
            if step > 0.0 {
                *value = (*value / step).round() * step;
            }
        }
        y
    }
}
