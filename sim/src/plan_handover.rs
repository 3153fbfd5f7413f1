//! The supervisor's planned reference handed to the planner process, so that the process does
//! not plan it a second time (planning is most of a run's start-up: scenario 1 plans in 30 to
//! 55 ms).
//!
//! The hand-over is the trajectory's pieces (the flat variables of each grid, Eq. 90-92 turn
//! them into the reference) as JSON, whose floats read back to the same bits, beside the
//! planning inputs it was planned from: the scenario's `[planner]` table, its robot parameters
//! and its control period. The receiving process compares those with its own scenario's and
//! refuses a hand-over planned from other inputs (a scenario file edited since, or another
//! scenario), so its references are the ones it would have planned itself, bit for bit.

use crate::reference::ReferenceSource;
use crate::scenario::Scenario;
use model::planar::Plane;
use planner::Trajectory;
use planner::flat_chain::PlaneConsts;
use planner::trajectory::Piece;
use serde::{Deserialize, Serialize};

/// A hand-over that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum HandOverError {
    /// The bytes are not a hand-over.
    #[error("the planned reference handed over is not readable: {0}")]
    Unreadable(#[from] serde_json::Error),
    /// It was planned from other planning inputs than this process's scenario has.
    #[error(
        "the planned reference handed over was planned from other inputs than this scenario's \
         ([planner], [params], control_period_s): was the scenario file edited during the run?"
    )]
    Stale,
    /// This process's scenario has nothing to plan.
    #[error("a planned reference was handed over, but the scenario has no [planner]")]
    NothingToPlan,
    /// It has no pieces.
    #[error("the planned reference handed over has no pieces")]
    Empty,
}

/// What the supervisor hands over.
#[derive(Serialize, Deserialize)]
struct HandOver {
    /// The planning inputs, as [`planning_inputs`] writes them.
    inputs: String,
    /// The trajectory's pieces.
    pieces: Vec<Piece>,
}

/// The inputs a scenario's plan depends on, as text: its `[planner]` table, its robot
/// parameters and its control period (`planner::plan`'s arguments).
fn planning_inputs(scenario: &Scenario) -> String {
    let inputs = (&scenario.planner, &scenario.params, scenario.control_period_s);
    serde_json::to_string(&inputs).expect("a scenario serializes")
}

/// The hand-over of `source`, planned from `scenario`; `None` for a held pose (there is
/// nothing to plan).
pub fn encode(source: &ReferenceSource, scenario: &Scenario) -> Option<Vec<u8>> {
    let trajectory = source.trajectory()?;
    let hand_over =
        HandOver { inputs: planning_inputs(scenario), pieces: trajectory.pieces().to_vec() };
    Some(serde_json::to_vec(&hand_over).expect("a trajectory serializes"))
}

/// The reference source of a hand-over, for `scenario` (this process's); refused if it was
/// planned from other inputs.
pub fn decode(bytes: &[u8], scenario: &Scenario) -> Result<ReferenceSource, HandOverError> {
    let hand_over: HandOver = serde_json::from_slice(bytes)?;
    if hand_over.inputs != planning_inputs(scenario) {
        return Err(HandOverError::Stale);
    }
    if scenario.planner.is_none() {
        return Err(HandOverError::NothingToPlan);
    }
    if hand_over.pieces.is_empty() {
        return Err(HandOverError::Empty);
    }
    // The plane constants every plan is made with (`planner::plan`), from the same parameters.
    let params = &scenario.params;
    let planes = [PlaneConsts::new(params, Plane::Xz), PlaneConsts::new(params, Plane::Yz)];
    Ok(ReferenceSource::HandedOver(Box::new(Trajectory::new(planes, hand_over.pieces))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn scenario(name: &str) -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name);
        Scenario::load(&path).expect("scenario")
    }

    /// Scenarios 1 to 3 (Algorithm 1, around obstacles, RRT* and corridor): the handed
    /// trajectory is the planned one, plane constants included, and samples to the same bits.
    #[test]
    fn a_handed_over_plan_is_the_plan_bit_for_bit() {
        for name in ["rest_to_rest.toml", "obstacle.toml", "indoor_rrt.toml"] {
            let scenario = scenario(name);
            let planned = ReferenceSource::plan(&scenario).expect("plan");
            let bytes = encode(&planned, &scenario).expect("planned");
            let handed = decode(&bytes, &scenario).expect("hand-over");
            assert_eq!(handed.trajectory(), planned.trajectory(), "{name}");
            let end = planned.trajectory().expect("planned").duration();
            for k in 0..=(end / scenario.control_period_s).ceil() as u64 + 3 {
                let t = k as f64 * scenario.control_period_s;
                let (a, b) = (planned.at(t), handed.at(t));
                let bits = |r: &controller::Reference| {
                    [r.q, r.dq, r.ddq]
                        .concat()
                        .iter()
                        .chain(&r.tau_ff)
                        .map(|v| v.to_bits())
                        .collect::<Vec<_>>()
                };
                assert_eq!(bits(&a), bits(&b), "{name} step {k}");
            }
            assert_eq!(handed.goal(), planned.goal(), "{name}");
        }
    }

    #[test]
    fn a_hand_over_from_other_inputs_is_refused() {
        let scenario = scenario("rest_to_rest.toml");
        let bytes = encode(&ReferenceSource::plan(&scenario).expect("plan"), &scenario).unwrap();
        let mut other = scenario.clone();
        other.params.m_b *= 1.01;
        assert!(matches!(decode(&bytes, &other), Err(HandOverError::Stale)));
        let mut other = scenario.clone();
        other.planner.as_mut().expect("planner").goal[0] += 0.5;
        assert!(matches!(decode(&bytes, &other), Err(HandOverError::Stale)));
        let err = decode(b"{\"inputs\": 3}", &scenario).unwrap_err();
        assert!(err.to_string().contains("not readable"), "{err}");
    }

    #[test]
    fn a_held_pose_hands_nothing_over() {
        let scenario = scenario("balance.toml");
        let source = ReferenceSource::plan(&scenario).expect("hold");
        assert!(encode(&source, &scenario).is_none());
    }
}
