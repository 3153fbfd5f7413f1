//! The deterministic variation of one sweep seed: robot parameters off by up to a given
//! fraction, one random push on the body, and optional sensor noise, all drawn from a ChaCha8
//! generator seeded with the seed alone (same seed, same variation, whatever the thread).
//!
//! A scenario has one parameter set, which the plant, the estimator, the controllers and the
//! planner all use: the varied parameters change the robot *and* what the components know of
//! it. What the components cannot know is the push (and the noise).

use planner::MapBounds;
use planner::movers::{Motion, MoverSpec};
use plant::{NoiseConfig, Push};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sim::Scenario;
use std::collections::BTreeMap;

/// The ranges the variations are drawn from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ranges {
    /// Largest relative error of each mass and inertia (0.2: factors in `[0.8, 1.2]`).
    pub param_spread: f64,
    /// Largest horizontal push force \[N\]; the magnitude is drawn from `[0.5, 1] x` this.
    pub push_force_max: f64,
    /// Height of the push above the ball centre \[m\], drawn from `[lo, hi]`.
    pub push_height: [f64; 2],
    /// Start of the push as fractions `[lo, hi]` of the run's duration.
    pub push_window: [f64; 2],
    /// Duration of the push \[s\].
    pub push_duration: f64,
    /// Standard deviation of the measurement noise per output `[x, y, phi_x, phi_y, phi_z]`
    /// \[m, rad\]; none when absent.
    pub noise: Option<[f64; 5]>,
    /// How many movers (`--movers N` or `MIN-MAX`) walk through the map, each a disc of
    /// [`MOVER_RADIUS`] at a speed drawn from [`MOVER_SPEED`], from a random start in a random
    /// direction, reflected at the walls.
    #[serde(default)]
    pub movers: MoverCount,
}

/// How many movers a sweep's seed adds: `N`, or a range `MIN-MAX` from which each seed draws
/// its count. Written as `N` or `"MIN-MAX"` in `sweep.json`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "MoverCountText", into = "MoverCountText")]
pub struct MoverCount {
    /// The least count.
    pub min: usize,
    /// The largest count (`min` for a fixed count).
    pub max: usize,
}

/// [`MoverCount`] as `sweep.json` holds it.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(untagged)]
enum MoverCountText {
    Fixed(usize),
    Range(String),
}

impl MoverCount {
    /// Exactly `n` movers.
    pub const fn fixed(n: usize) -> Self {
        Self { min: n, max: n }
    }

    /// Whether no seed adds a mover.
    pub fn is_none(&self) -> bool {
        self.max == 0
    }
}

impl std::fmt::Display for MoverCount {
    /// `N` or `MIN-MAX`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.min == self.max {
            write!(f, "{}", self.min)
        } else {
            write!(f, "{}-{}", self.min, self.max)
        }
    }
}

impl std::str::FromStr for MoverCount {
    type Err = String;

    /// `N` or `MIN-MAX` with `MIN <= MAX`, both whole numbers.
    fn from_str(text: &str) -> Result<Self, String> {
        let number = |part: &str| {
            part.trim().parse::<usize>().map_err(|_| {
                format!("`{text}` is not a mover count: expected N or MIN-MAX (e.g. 2 or 1-3)")
            })
        };
        let count = match text.split_once('-') {
            Some((min, max)) => Self { min: number(min)?, max: number(max)? },
            None => Self::fixed(number(text)?),
        };
        if count.min > count.max {
            return Err(format!(
                "`{text}`: the range's first count {} is larger than its last {}",
                count.min, count.max
            ));
        }
        Ok(count)
    }
}

impl TryFrom<MoverCountText> for MoverCount {
    type Error = String;
    fn try_from(text: MoverCountText) -> Result<Self, String> {
        match text {
            MoverCountText::Fixed(n) => Ok(Self::fixed(n)),
            MoverCountText::Range(range) => range.parse(),
        }
    }
}

impl From<MoverCount> for MoverCountText {
    fn from(count: MoverCount) -> Self {
        if count.min == count.max { Self::Fixed(count.min) } else { Self::Range(count.to_string()) }
    }
}

/// Radius of a sweep's movers \[m\] (a person's).
pub const MOVER_RADIUS: f64 = 0.25;
/// Range of a sweep's movers' speeds \[m/s\] (walking people, issue 32).
pub const MOVER_SPEED: [f64; 2] = [0.3, 0.5];
/// Least distance of a mover's disc from the robot's start at `t = 0` \[m\].
pub const MOVER_START_CLEARANCE: f64 = 1.0;

impl Default for Ranges {
    /// Parameters within 20 %; a push of 20 to 40 N for 0.1 s at 0.3 to 0.7 m (the body's
    /// centre of mass is at `l = 0.5 m`) in the first 70 % of the run; no noise.
    fn default() -> Self {
        Self {
            param_spread: 0.2,
            push_force_max: 40.0,
            push_height: [0.3, 0.7],
            push_window: [0.05, 0.7],
            push_duration: 0.1,
            noise: None,
            movers: MoverCount::default(),
        }
    }
}

impl std::fmt::Display for Ranges {
    /// In the sweep's terms: `--param-spread 0.2, --max-push 40 N (at 0.3 to 0.7 m, starting
    /// at 0.05 to 0.7 of the run, for 0.1 s), no noise`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [h0, h1] = self.push_height;
        let [w0, w1] = self.push_window;
        write!(
            f,
            "--param-spread {}, --max-push {} N (at {h0} to {h1} m, starting at {w0} to {w1} of \
             the run, for {} s), ",
            self.param_spread, self.push_force_max, self.push_duration
        )?;
        match self.noise {
            Some(std_dev) => write!(f, "--noise (std dev {std_dev:?})"),
            None => write!(f, "no noise"),
        }?;
        write!(f, ", --movers {}", self.movers)
    }
}

impl Ranges {
    /// Checks every range, naming the offending field.
    pub fn validate(&self) -> Result<(), String> {
        let ordered = |name: &str, r: [f64; 2]| {
            if r[0].is_finite() && r[1].is_finite() && r[0] <= r[1] {
                Ok(())
            } else {
                Err(format!("{name} = {r:?} must be finite with lo <= hi"))
            }
        };
        if !(0.0..1.0).contains(&self.param_spread) {
            return Err(format!("param_spread = {} must lie in [0, 1)", self.param_spread));
        }
        if !(self.push_force_max.is_finite() && self.push_force_max >= 0.0) {
            return Err(format!(
                "push_force_max = {} must be finite and >= 0",
                self.push_force_max
            ));
        }
        if !(self.push_duration.is_finite() && self.push_duration > 0.0) {
            return Err(format!("push_duration = {} must be > 0", self.push_duration));
        }
        ordered("push_height", self.push_height)?;
        ordered("push_window", self.push_window)?;
        if let Some(n) = self.noise
            && n.iter().any(|s| !(s.is_finite() && *s >= 0.0))
        {
            return Err(format!("noise = {n:?} must be finite and >= 0"));
        }
        Ok(())
    }
}

/// Multiplicative factors on the masses and inertias of Table 1, by parameter name (every
/// one of `model::Params::mass_properties_mut`, so a new one is varied too).
pub type ParamScales = BTreeMap<String, f64>;

/// One seed's variation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variation {
    /// The seed it was drawn from.
    pub seed: u64,
    /// Parameter factors.
    pub scales: ParamScales,
    /// The push on the body.
    pub push: Push,
    /// Measurement noise, if the ranges ask for it (seeded from the seed too).
    pub noise: Option<NoiseConfig>,
    /// The movers, drawn after everything else (so `--movers` leaves the rest of a seed's
    /// variation as it was).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub movers: Vec<MoverDraw>,
}

/// One mover of a variation, its start in fractions of the range its centre may take in the
/// map (the scenario's map is applied in [`Variation::apply`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MoverDraw {
    /// Start as fractions `[0, 1]` of the centre's range along x and y.
    pub at: [f64; 2],
    /// Speed \[m/s\].
    pub speed: f64,
    /// Direction of motion \[rad\].
    pub heading: f64,
}

impl MoverDraw {
    /// The mover in the map `map` of a robot starting at `robot` with footprint `footprint`:
    /// its start mirrored along an axis when its disc would begin within
    /// [`MOVER_START_CLEARANCE`] of the robot's.
    fn spec(&self, map: &MapBounds, robot: [f64; 2], footprint: f64) -> MoverSpec {
        let r = MOVER_RADIUS;
        let range = [(map.x_min + r, map.x_max - r), (map.y_min + r, map.y_max - r)];
        let place = |at: [f64; 2]| [0, 1].map(|i| range[i].0 + at[i] * (range[i].1 - range[i].0));
        let clear = |c: [f64; 2]| {
            (c[0] - robot[0]).hypot(c[1] - robot[1]) - r - footprint >= MOVER_START_CLEARANCE
        };
        let [u, v] = self.at;
        let start = [[u, v], [1.0 - u, v], [u, 1.0 - v], [1.0 - u, 1.0 - v]]
            .map(place)
            .into_iter()
            .find(|c| clear(*c))
            .unwrap_or_else(|| place([1.0 - u, 1.0 - v]));
        let velocity = [self.speed * self.heading.cos(), self.speed * self.heading.sin()];
        MoverSpec { radius: r, motion: Motion::Bouncing { start, velocity } }
    }
}

impl Variation {
    /// The variation of `seed` for a run of `duration` seconds.
    pub fn draw(seed: u64, duration: f64, ranges: &Ranges) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let spread = ranges.param_spread;
        let mut factor = || 1.0 + spread * (2.0 * rng.random::<f64>() - 1.0);
        let scales: ParamScales = model::Params::default()
            .mass_properties_mut()
            .into_iter()
            .map(|(name, _)| (name.to_owned(), factor()))
            .collect();
        let mut within = |r: [f64; 2]| r[0] + (r[1] - r[0]) * rng.random::<f64>();
        let angle = within([0.0, std::f64::consts::TAU]);
        let magnitude = ranges.push_force_max * within([0.5, 1.0]);
        let height = within(ranges.push_height);
        let start = duration * within(ranges.push_window);
        let push = Push {
            force: [magnitude * angle.cos(), magnitude * angle.sin(), 0.0],
            height,
            start,
            duration: ranges.push_duration,
        };
        let noise = ranges.noise.map(|std_dev| NoiseConfig { std_dev, seed: rng.random() });
        let count = match ranges.movers {
            MoverCount { min, max } if min == max => min,
            MoverCount { min, max } => rng.random_range(min..=max),
        };
        let movers = (0..count)
            .map(|_| MoverDraw {
                at: [rng.random(), rng.random()],
                speed: MOVER_SPEED[0] + (MOVER_SPEED[1] - MOVER_SPEED[0]) * rng.random::<f64>(),
                heading: std::f64::consts::TAU * rng.random::<f64>(),
            })
            .collect();
        Self { seed, scales, push, noise, movers }
    }

    /// `scenario` with this variation: scaled parameters, the push added to the scenario's own
    /// pushes, the noise replacing the scenario's (if any is drawn), the movers added to the
    /// planner's (a scenario without a planner has no map for them).
    pub fn apply(&self, scenario: &Scenario) -> Scenario {
        let mut s = scenario.clone();
        for (name, value) in s.params.mass_properties_mut() {
            *value *= self.scales.get(name).copied().unwrap_or(1.0);
        }
        s.plant.pushes.push(self.push.clone());
        if let Some(noise) = &self.noise {
            s.plant.noise = Some(noise.clone());
        }
        if let Some(planner) = &mut s.planner {
            let (map, start, footprint) = (planner.map, planner.start, planner.footprint_radius);
            planner.movers.extend(self.movers.iter().map(|m| m.spec(&map, start, footprint)));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_variation_other_seed_other_variation() {
        let r = Ranges { noise: Some([1e-3; 5]), ..Ranges::default() };
        assert_eq!(Variation::draw(7, 25.0, &r), Variation::draw(7, 25.0, &r));
        assert_ne!(Variation::draw(7, 25.0, &r), Variation::draw(8, 25.0, &r));
    }

    #[test]
    fn draws_stay_inside_their_ranges() {
        let r = Ranges::default();
        for seed in 0..200 {
            let v = Variation::draw(seed, 20.0, &r);
            assert_eq!(v.scales.len(), 7, "every mass property is varied");
            for f in v.scales.values() {
                assert!((0.8..=1.2).contains(f), "seed {seed}: factor {f}");
            }
            let force = v.push.force[0].hypot(v.push.force[1]);
            assert!((20.0..=40.0).contains(&force) && v.push.force[2] == 0.0);
            assert!((0.3..=0.7).contains(&v.push.height));
            assert!((1.0..=14.0).contains(&v.push.start));
            assert!(v.noise.is_none() && v.movers.is_empty());
        }
    }

    #[test]
    fn movers_are_added_after_the_rest_and_start_clear_of_the_robot() {
        let with = Ranges { movers: MoverCount::fixed(3), ..Ranges::default() };
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/indoor_rrt_cone.toml");
        let scenario = Scenario::load(std::path::Path::new(path)).unwrap();
        for seed in 0..200 {
            let (a, b) = (
                Variation::draw(seed, 40.0, &with),
                Variation::draw(seed, 40.0, &Ranges::default()),
            );
            assert_eq!(Variation { movers: Vec::new(), ..a.clone() }, b, "the rest is unchanged");
            let varied = a.apply(&scenario);
            let planner = varied.planner.as_ref().unwrap();
            assert_eq!(planner.movers.len(), 3);
            planner.validate().unwrap();
            for m in &planner.movers {
                let s = m.at(0.0, &planner.map);
                let speed = s.velocity[0].hypot(s.velocity[1]);
                assert!((0.3..=0.5).contains(&speed), "seed {seed}: {speed}");
                let d = s.centre[0].hypot(s.centre[1]) - m.radius - planner.footprint_radius;
                assert!(d >= MOVER_START_CLEARANCE, "seed {seed}: {d}");
            }
        }
    }

    #[test]
    fn a_range_of_movers_draws_each_count_from_the_seed_alone() {
        let ranged = Ranges { movers: "1-3".parse().unwrap(), ..Ranges::default() };
        let counts: Vec<usize> =
            (0..60).map(|seed| Variation::draw(seed, 40.0, &ranged).movers.len()).collect();
        assert!(counts.iter().all(|n| (1..=3).contains(n)), "{counts:?}");
        for n in 1..=3 {
            assert!(counts.contains(&n), "{n} movers in some seed: {counts:?}");
        }
        let again: Vec<usize> =
            (0..60).map(|seed| Variation::draw(seed, 40.0, &ranged).movers.len()).collect();
        assert_eq!(counts, again);
        let fixed = Ranges { movers: "2".parse().unwrap(), ..Ranges::default() };
        assert!((0..60).all(|seed| Variation::draw(seed, 40.0, &fixed).movers.len() == 2));
        let json = serde_json::to_string(&ranged.movers).unwrap();
        assert_eq!(json, "\"1-3\"");
        assert_eq!(serde_json::from_str::<MoverCount>(&json).unwrap(), ranged.movers);
        assert_eq!(serde_json::from_str::<MoverCount>("2").unwrap(), MoverCount::fixed(2));
        for bad in ["3-1", "x", "1-", "-2", "1-2-3", ""] {
            assert!(bad.parse::<MoverCount>().is_err(), "{bad:?}");
        }
    }
}
