//! What a robot may change in the world model, and as whom. A robot's edits arrive on its
//! own key (`world/edit/robot/<robot>`, which the router's ACL ties to the robot's login):
//! it may say where it set an object down and what its pushes measured, always as itself,
//! never insert, delete, rename or redeclare anything. Operators' declarations come through
//! the hub on `world/edit`.

use schemas::world::{Evidence, Observation, Source, WorldEdit};
use uuid::Uuid;

use crate::store::Store;

/// Why a robot's edit is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotEditError {
    #[error("a robot may move objects it handled and report measurements, not {0}")]
    NotARobotEdit(&'static str),
    #[error("no object {0}")]
    Unknown(Uuid),
}

/// `edit` as `robot` may make it: a move keeps everything of the object but its pose (and
/// the time), evidence must be a measurement; both are recorded as the robot's.
pub fn as_robot(store: &Store, robot: &str, edit: WorldEdit) -> Result<WorldEdit, RobotEditError> {
    let by = Source::Robot(robot.to_string());
    match edit {
        WorldEdit::Modify(moved) => {
            let mut object = store
                .get(moved.id)
                .cloned()
                .ok_or(RobotEditError::Unknown(moved.id))?;
            object.pose = moved.pose;
            object.updated_unix_ms = moved.updated_unix_ms;
            object.source = by;
            Ok(WorldEdit::Modify(object))
        }
        WorldEdit::Evidence(Evidence {
            observation: Observation::Declared(_),
            ..
        }) => Err(RobotEditError::NotARobotEdit("declare a fact")),
        WorldEdit::Evidence(evidence) => Ok(WorldEdit::Evidence(Evidence {
            source: by,
            ..evidence
        })),
        WorldEdit::Insert(_) => Err(RobotEditError::NotARobotEdit("insert objects")),
        WorldEdit::Delete(_) => Err(RobotEditError::NotARobotEdit("delete objects")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::tests::object;

    #[test]
    fn a_robot_moves_what_it_handled_and_measures_as_itself_only() {
        let mut store = Store::new();
        let mut cone = object("cone", 1.0, 1.0);
        cone.label = Some("marker".into());
        store.insert(cone.clone()).expect("new");
        // A move that also tries to rename, reclassify and speak as the map.
        let mut moved = cone.clone();
        moved.pose.x = 4.0;
        moved.object_type = "barrel".into();
        moved.label = None;
        moved.source = Source::Operator("alice".into());
        let WorldEdit::Modify(kept) =
            as_robot(&store, "husky", WorldEdit::Modify(moved)).expect("a move")
        else {
            panic!("a move stays a move")
        };
        assert_eq!(kept.pose.x, 4.0);
        assert_eq!(
            (kept.object_type.as_str(), kept.label.as_deref()),
            ("cone", Some("marker"))
        );
        assert_eq!(kept.source, Source::Robot("husky".into()));
        // A measurement is the key's robot's, whoever the payload names.
        let measured = Evidence {
            object: cone.id,
            property: "heavy".into(),
            source: Source::Robot("ur5".into()),
            observation: Observation::Measured { p_true: 0.9 },
            unix_ms: 1,
        };
        let WorldEdit::Evidence(e) =
            as_robot(&store, "husky", WorldEdit::Evidence(measured.clone())).expect("evidence")
        else {
            panic!("evidence stays evidence")
        };
        assert_eq!(e.source, Source::Robot("husky".into()));
        // Declarations, inserts, deletes and unknown objects are refused.
        let declared = Evidence {
            observation: Observation::Declared(true),
            ..measured
        };
        for edit in [
            WorldEdit::Evidence(declared),
            WorldEdit::Insert(object("cone", 0.0, 0.0)),
            WorldEdit::Delete(cone.id),
        ] {
            assert!(matches!(
                as_robot(&store, "husky", edit),
                Err(RobotEditError::NotARobotEdit(_))
            ));
        }
        let stranger = object("cone", 9.0, 9.0);
        assert_eq!(
            as_robot(&store, "husky", WorldEdit::Modify(stranger.clone())),
            Err(RobotEditError::Unknown(stranger.id))
        );
    }
}
