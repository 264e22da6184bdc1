//! Any bytes, decoded as every message of the protocol: an error or a message, never a
//! panic; and a message that decodes encodes back to the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use schemas::{behavior, grounding, mission, operator, sim, world};

fn check<M: schemas::Message + PartialEq + std::fmt::Debug>(bytes: &[u8]) {
    if let Ok(message) = schemas::decode::<M>(bytes) {
        let again = schemas::encode(&message).expect("a decoded message encodes");
        assert_eq!(again, bytes, "{message:?}");
    }
}

fuzz_target!(|bytes: &[u8]| {
    check::<world::WorldQuery>(bytes);
    check::<world::WorldEdit>(bytes);
    check::<world::WorldChange>(bytes);
    check::<world::Inconsistency>(bytes);
    check::<sim::Detections>(bytes);
    check::<sim::LaserScan>(bytes);
    check::<sim::ArmCommand>(bytes);
    check::<mission::RobotCommand>(bytes);
    check::<mission::MissionEvent>(bytes);
    check::<mission::RobotState>(bytes);
    check::<behavior::ActionGoal>(bytes);
    check::<grounding::GroundRequest>(bytes);
    check::<grounding::CorrectionRequest>(bytes);
    check::<operator::Utterance>(bytes);
    check::<operator::SayReply>(bytes);
});
