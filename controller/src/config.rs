//! The scenario's `[controller]` table. Every default is the paper's value where the paper gives
//! one (Section 4); the rest are ours and say why.

use crate::ControlError;
use serde::{Deserialize, Serialize};

/// Which law computes the tilt torques.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Law {
    /// HSMC with ESO (paper Section 3.2), LQG yaw, ECBF safety filter on by default.
    #[default]
    #[serde(rename = "hsmc-eso")]
    HsmcEso,
    /// PD on the ESO's estimates (Eq. 95-96), LQG yaw.
    #[serde(rename = "pd-eso")]
    PdEso,
    /// LQR on the 3D model linearised at upright (Eq. 97-98), yaw included.
    #[serde(rename = "lqr-3d")]
    Lqr3d,
}

impl Law {
    /// Every law, in the paper's order.
    pub const ALL: [Law; 3] = [Law::HsmcEso, Law::PdEso, Law::Lqr3d];

    /// The name scenario files and the command line use (`hsmc-eso`, `pd-eso`, `lqr-3d`); the
    /// same as its serde name.
    pub fn name(self) -> &'static str {
        match self {
            Law::HsmcEso => "hsmc-eso",
            Law::PdEso => "pd-eso",
            Law::Lqr3d => "lqr-3d",
        }
    }

    /// The name as the paper writes it (Table 2).
    pub fn label(self) -> &'static str {
        match self {
            Law::HsmcEso => "HSMC-ESO",
            Law::PdEso => "PD-ESO",
            Law::Lqr3d => "LQR-3D",
        }
    }

    /// The law whose [`Law::name`] is `name`.
    pub fn from_name(name: &str) -> Option<Law> {
        Law::ALL.into_iter().find(|law| law.name() == name)
    }
}

/// Controller settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    /// The law (`"hsmc-eso"`, `"pd-eso"` or `"lqr-3d"`).
    pub law: Law,
    /// Largest allowed tilt from vertical `theta_max` of the cone (Eq. 58) \[rad\]; paper 0.1.
    pub theta_max: f64,
    /// Wheel torque limit `|tau_i| <= tau_max` \[N m\]. Not in the paper; the default 10 N m
    /// does not bind in the paper's scenarios.
    pub tau_max: f64,
    /// Add the reference's feedforward torques `tau_ff` to the baselines' commands (PD-ESO,
    /// LQR-3D). Off by default: the paper's Eq. 95-98 have none. HSMC-ESO always feeds the
    /// reference's accelerations forward through Eq. 48 and never uses `tau_ff`.
    pub feedforward: bool,
    /// The ECBF safety filter.
    pub ecbf: EcbfConfig,
    /// HSMC gains.
    pub hsmc: HsmcGains,
    /// PD-ESO gains.
    pub pd: PdGains,
    /// LQR-3D weights.
    pub lqr: LqrWeights,
    /// LQG yaw (HSMC-ESO and PD-ESO).
    pub yaw: YawGains,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            law: Law::HsmcEso,
            theta_max: 0.1,
            tau_max: 10.0,
            feedforward: false,
            ecbf: EcbfConfig::default(),
            hsmc: HsmcGains::default(),
            pd: PdGains::default(),
            lqr: LqrWeights::default(),
            yaw: YawGains::default(),
        }
    }
}

/// The exponential CBF safety filter (paper Section 3.3, Eq. 58-60) and its robust margin
/// (Theorem 3, Eq. 64-78).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EcbfConfig {
    /// On or off; when absent, on for `hsmc-eso` and off for the baselines, as in the paper.
    pub enabled: Option<bool>,
    /// The barrier's form: `"polygon"` (the default: linear barriers on a K-gon inscribed in
    /// the tilt cone, with a braking term, whose input term never vanishes; see
    /// [`crate::ecbf::polygon`]) or `"paper"` (the cone's quadratic barrier of Eq. 58, which
    /// loses its authority at upright; kept to reproduce the paper's figures).
    pub form: BarrierForm,
    /// Number of sides `K` of the polygon inscribed in the tilt cone (form `"polygon"`), 3 to
    /// [`crate::ecbf::polygon::MAX_SIDES`]; 16 keeps 98 % of the cone's radius. With 8 (92 %)
    /// HSMC-ESO arrives 2.6 s later on `rest_to_rest_cone.toml` (19.6 against 17.0 s), whose
    /// diagonal reference tilts to 0.085 rad, close to the octagon's sides at 0.092 rad.
    pub sides: u32,
    /// `K_l = [l1, l2]` of `h'' + l2 h' + l1 h >= 0` (Eq. 60); paper `[10, 10]`. Both positive
    /// puts the roots of `s^2 + l2 s + l1` in the open left half plane, as Eq. 60 requires.
    pub k: [f64; 2],
    /// Tighten the barrier condition by the ESO's error bound (Theorem 3), see
    /// [`crate::ecbf::ErrorBound`].
    pub robust_margin: bool,
    /// Bound on the rate of change of the total disturbance `|f'| <= fdot_max` (Theorem 1)
    /// \[rad/s^3\]. Not in the paper; 10 covers the gravity term `52.6 phi'` up to 0.2 rad/s.
    pub fdot_max: f64,
    /// Weight `rho` of the barrier condition's violation in a relaxed QP; absent (the default):
    /// the paper's hard QP. See [`crate::qp`] for why and for measured figures (100 is a good
    /// value for the paper's robot).
    pub relaxation_weight: Option<f64>,
    /// The ESO's `gamma`, for the error bound (copy of `[estimator].gamma`).
    pub observer_gamma: [f64; 3],
    /// The ESO's `eps`, for the error bound (copy of `[estimator].eps`) \[s\].
    pub observer_eps: f64,
}

impl Default for EcbfConfig {
    fn default() -> Self {
        Self {
            enabled: None,
            form: BarrierForm::Polygon,
            sides: 16,
            k: [10.0, 10.0],
            robust_margin: false,
            fdot_max: 10.0,
            relaxation_weight: None,
            observer_gamma: [3.0, 3.0, 1.0],
            observer_eps: 0.01,
        }
    }
}

/// The scenario's `[safety]` table: a safety filter for whatever controller is active.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyConfig {
    /// What the filter keeps (default `"off"`).
    pub filter: SafetyMode,
    /// The obstacle barrier's rate `lambda` \[1/s\]: all four roots of its exponential CBF
    /// at `-lambda` ([`crate::ecbf::obstacle`]). Ours, default 4, measured on scenario 3
    /// (`cli/tests/obstacle_barrier.rs`): with 2 the barrier slows HSMC-ESO's arrival by 4 s
    /// (27.3 against 23.4 s), with 1 it fights the reference; with 4 arrival is 23.5 s and a
    /// 10 N push at the closest approach keeps the footprint clear.
    pub obstacle_rate: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self { filter: SafetyMode::Off, obstacle_rate: 4.0 }
    }
}

/// What `[safety] filter` projects every command onto.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SafetyMode {
    /// No filter: the active controller's commands go to the gate as they are.
    #[default]
    #[serde(rename = "off")]
    Off,
    /// The tilt barrier of `[controller.ecbf]` ([`crate::safety::TiltFilter`]) on every
    /// command, whatever the controller (a built-in law, an `exec`'d or attached one).
    #[serde(rename = "tilt")]
    Tilt,
    /// The tilt barrier and the in-loop obstacle barrier on the flat output
    /// ([`crate::ecbf::obstacle`]), whose half-planes come with every reference.
    #[serde(rename = "tilt+obstacles")]
    TiltObstacles,
}

impl SafetyMode {
    /// The name scenario files use (`off`, `tilt`, `tilt+obstacles`); the same as its serde
    /// name.
    pub fn name(self) -> &'static str {
        match self {
            SafetyMode::Off => "off",
            SafetyMode::Tilt => "tilt",
            SafetyMode::TiltObstacles => "tilt+obstacles",
        }
    }
}

impl SafetyConfig {
    /// A positive finite `obstacle_rate`.
    pub fn validate(&self) -> Result<(), ControlError> {
        positive(&[("safety.obstacle_rate", self.obstacle_rate)])
    }
}

/// The form of the tilt barrier (`[controller.ecbf] form`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum BarrierForm {
    /// Linear barriers on the sides of a polygon inscribed in the cone, with a braking term
    /// ([`crate::ecbf::polygon`]).
    #[default]
    #[serde(rename = "polygon")]
    Polygon,
    /// The paper's `h = theta_max^2 - phi_x^2 - phi_y^2` (Eq. 58).
    #[serde(rename = "paper")]
    Paper,
}

impl BarrierForm {
    /// Both forms, the default first.
    pub const ALL: [BarrierForm; 2] = [BarrierForm::Polygon, BarrierForm::Paper];

    /// The name scenario files and the command line use (`polygon`, `paper`); the same as its
    /// serde name.
    pub fn name(self) -> &'static str {
        match self {
            BarrierForm::Polygon => "polygon",
            BarrierForm::Paper => "paper",
        }
    }

    /// What reports call it (`polygon`, `paper cone`).
    pub fn label(self) -> &'static str {
        match self {
            BarrierForm::Polygon => "polygon",
            BarrierForm::Paper => "paper cone",
        }
    }

    /// The form whose [`BarrierForm::name`] is `name`.
    pub fn from_name(name: &str) -> Option<BarrierForm> {
        BarrierForm::ALL.into_iter().find(|form| form.name() == name)
    }
}

/// HSMC gains (paper Section 3.2, Eq. 39-50), the same for both planes.
///
/// Mapping of the paper's list `k1..k7 = 1, 5, 2, 3, -5, -1, 1` (Section 4, unlabelled): `k1`,
/// `k2` are the first-layer slopes, `k3 = k_alpha`, `k4 = k_beta`, `k7 = k` the reaching gain.
/// With these the sliding dynamics are stable (see [`HsmcGains::validate`]): on `s = 0` the
/// xz plane's error obeys `(kb + ka r) s^3 + (kb k2 + ka k1 r) s^2 + ka c s + ka k1 c = 0` with
/// `c = 7.58`, `r = -0.546` (from the planar model, `x'' = c phi + r phi''`), roots
/// `-6.22, -0.54 +- 1.00i`; stable iff the coefficients are positive and `k2 > k1`. The negative
/// `k5`, `k6` fit no gain of Eq. 39-50 (all positive by Theorem 2); the yz plane needs the sign
/// of the position gain mirrored instead (our `phi_x > 0` leans towards -y), which the law does
/// itself. The paper's switching gain `eta` is not identifiable: ours is small, with a boundary
/// layer, so the command stays smooth at the control rate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HsmcGains {
    /// Position surface slope `k1` in `s1 = e1' + k1 e1` (Eq. 40).
    pub k1: f64,
    /// Tilt surface slope `k2` in `s2 = e2' + k2 e2` (Eq. 41).
    pub k2: f64,
    /// Weight of the position surface `k_alpha` in `s = k_alpha s1 + k_beta s2` (Eq. 42).
    pub k_alpha: f64,
    /// Weight of the tilt surface `k_beta` (Eq. 42).
    pub k_beta: f64,
    /// Reaching gain `k` of `-k s - eta sat(s / boundary)` (Eq. 49).
    pub k: f64,
    /// Switching gain `eta` (Eq. 49).
    pub eta: f64,
    /// Boundary layer width of `sat(s / boundary)` replacing `sign(s)` (0 would be `sign`).
    pub boundary: f64,
}

impl Default for HsmcGains {
    fn default() -> Self {
        Self { k1: 1.0, k2: 5.0, k_alpha: 2.0, k_beta: 3.0, k: 1.0, eta: 0.1, boundary: 0.05 }
    }
}

/// PD-ESO gains (Eq. 95-96); paper `kp1 = 1, kd1 = 1.77, kp2 = 10.3, kd2 = 2.6`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PdGains {
    /// Position gain.
    pub kp1: f64,
    /// Velocity gain.
    pub kd1: f64,
    /// Tilt gain.
    pub kp2: f64,
    /// Tilt-rate gain.
    pub kd2: f64,
}

impl Default for PdGains {
    fn default() -> Self {
        Self { kp1: 1.0, kd1: 1.77, kp2: 10.3, kd2: 2.6 }
    }
}

/// LQR-3D weights (Eq. 97-98): `Q` diagonal over `[q, q']`, `R` diagonal over the wheels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LqrWeights {
    /// Diagonal of `Q`; paper `(5, 5, 9, 9, 3, 5, 5, 9, 9, 3)`.
    pub q: [f64; 10],
    /// Diagonal of `R`; paper `(3, 3, 3)`.
    pub r: [f64; 3],
}

impl Default for LqrWeights {
    fn default() -> Self {
        Self { q: [5.0, 5.0, 9.0, 9.0, 3.0, 5.0, 5.0, 9.0, 9.0, 3.0], r: [3.0; 3] }
    }
}

/// LQG yaw (paper Section 3.4): LQR on `[phi_z, phi_z']` plus the integral `w = k_i int e dt`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct YawGains {
    /// Diagonal of `Q`; paper `(0.7, 0.7)`.
    pub q: [f64; 2],
    /// `R`; paper 0.01.
    pub r: f64,
    /// Integral gain `k_p` of Eq. 81; paper 30.
    pub k_i: f64,
}

impl Default for YawGains {
    fn default() -> Self {
        Self { q: [0.7, 0.7], r: 0.01, k_i: 30.0 }
    }
}

fn invalid(field: &'static str, value: f64, rule: &'static str) -> Result<(), ControlError> {
    Err(ControlError::InvalidConfig { field, value, rule })
}

fn positive(named: &[(&'static str, f64)]) -> Result<(), ControlError> {
    for &(field, value) in named {
        if !value.is_finite() || value <= 0.0 {
            return invalid(field, value, "must be finite and > 0");
        }
    }
    Ok(())
}

impl ControllerConfig {
    /// Checks every field, naming the first bad one. The HSMC's sliding-dynamics check needs
    /// the robot, so it is done by [`HsmcGains::validate`] when the law is built.
    pub fn validate(&self) -> Result<(), ControlError> {
        positive(&[("theta_max", self.theta_max), ("tau_max", self.tau_max)])?;
        if self.theta_max >= std::f64::consts::FRAC_PI_2 {
            return invalid("theta_max", self.theta_max, "must be below pi/2");
        }
        self.ecbf.validate()?;
        self.pd.validate()?;
        self.lqr.validate()?;
        self.yaw.validate()
    }

    /// Whether the safety filter runs (see [`EcbfConfig::enabled`]).
    pub fn ecbf_enabled(&self) -> bool {
        self.ecbf.enabled.unwrap_or(self.law == Law::HsmcEso)
    }
}

impl EcbfConfig {
    /// Positive `K_l`, error-bound inputs and a stable ESO.
    pub fn validate(&self) -> Result<(), ControlError> {
        positive(&[
            ("ecbf.k[0]", self.k[0]),
            ("ecbf.k[1]", self.k[1]),
            ("ecbf.fdot_max", self.fdot_max),
            ("ecbf.observer_gamma[0]", self.observer_gamma[0]),
            ("ecbf.observer_gamma[1]", self.observer_gamma[1]),
            ("ecbf.observer_gamma[2]", self.observer_gamma[2]),
            ("ecbf.observer_eps", self.observer_eps),
        ])?;
        if let Some(rho) = self.relaxation_weight {
            positive(&[("ecbf.relaxation_weight", rho)])?;
        }
        let max_sides = crate::ecbf::polygon::MAX_SIDES as u32;
        if !(3..=max_sides).contains(&self.sides) {
            return invalid("ecbf.sides", f64::from(self.sides), "must be 3 to 32");
        }
        let [g1, g2, g3] = self.observer_gamma;
        if g1 * g2 <= g3 {
            return invalid("ecbf.observer_gamma[2]", g3, "must be < gamma[0] * gamma[1]");
        }
        Ok(())
    }
}

impl HsmcGains {
    /// Positive gains and Hurwitz sliding dynamics for a plane with `x'' = c phi + r phi''`
    /// (`c`, `r` from the planar model at upright; see the type's doc).
    pub fn validate(&self, c: f64, r: f64) -> Result<(), ControlError> {
        positive(&[
            ("hsmc.k1", self.k1),
            ("hsmc.k2", self.k2),
            ("hsmc.k_alpha", self.k_alpha),
            ("hsmc.k_beta", self.k_beta),
            ("hsmc.k", self.k),
        ])?;
        if !self.eta.is_finite() || self.eta < 0.0 {
            return invalid("hsmc.eta", self.eta, "must be finite and >= 0");
        }
        if !self.boundary.is_finite() || self.boundary < 0.0 {
            return invalid("hsmc.boundary", self.boundary, "must be finite and >= 0");
        }
        let (ka, kb) = (self.k_alpha, self.k_beta);
        let a3 = kb + ka * r;
        let a2 = kb * self.k2 + ka * self.k1 * r;
        let (a1, a0) = (ka * c, ka * self.k1 * c);
        let hurwitz = [a3, a2, a1, a0].iter().all(|&a| a > 0.0) && a2 * a1 > a3 * a0;
        if !hurwitz {
            return invalid(
                "hsmc.k_beta",
                kb,
                "unstable sliding dynamics: need k_beta + k_alpha r > 0, \
                 k_beta k2 + k_alpha k1 r > 0 and k2 > k1 (r = -0.55 for the paper's robot)",
            );
        }
        Ok(())
    }
}

impl PdGains {
    /// All gains positive (the law sets the signs, see [`crate::pd`]).
    pub fn validate(&self) -> Result<(), ControlError> {
        positive(&[
            ("pd.kp1", self.kp1),
            ("pd.kd1", self.kd1),
            ("pd.kp2", self.kp2),
            ("pd.kd2", self.kd2),
        ])
    }
}

impl LqrWeights {
    /// `Q` positive semidefinite, `R` positive definite (the Riccati solver checks the rest).
    pub fn validate(&self) -> Result<(), ControlError> {
        const Q: [&str; 10] = [
            "lqr.q[0]", "lqr.q[1]", "lqr.q[2]", "lqr.q[3]", "lqr.q[4]", "lqr.q[5]", "lqr.q[6]",
            "lqr.q[7]", "lqr.q[8]", "lqr.q[9]",
        ];
        for (field, &value) in Q.iter().zip(&self.q) {
            if !value.is_finite() || value < 0.0 {
                return invalid(field, value, "must be finite and >= 0");
            }
        }
        positive(&[("lqr.r[0]", self.r[0]), ("lqr.r[1]", self.r[1]), ("lqr.r[2]", self.r[2])])
    }
}

impl YawGains {
    /// Positive weights and integral gain.
    pub fn validate(&self) -> Result<(), ControlError> {
        positive(&[
            ("yaw.q[0]", self.q[0]),
            ("yaw.q[1]", self.q[1]),
            ("yaw.r", self.r),
            ("yaw.k_i", self.k_i),
        ])
    }
}
