//! Telling operators when a robot's measurement contradicts what they declared (paper
//! §3.3.5, §5.4): "The leftmost barrel is empty, not full." The sentence comes from the
//! grounding service's generation module, naming the object as the measuring robot sees it.
//!
//! A contradiction reaches the hub two ways: the world model's `world/inconsistencies`
//! feed, and the hub's own check of the pushed objects before it relays a push mission's
//! final event, so the correction always comes before "I pushed …". Each declaration is
//! corrected once, whichever way comes first.

use std::collections::HashSet;
use std::time::Duration;

use fleet_net::wire;
use schemas::grounding::{CorrectionReply, CorrectionRequest, RobotContext};
use schemas::keys::Keys;
use schemas::mission::MissionStatus;
use schemas::operator::OperatorEvent;
use schemas::world::{Act, Declaration, Inconsistency, Source, WorldObject};
use uuid::Uuid;
use zenoh::Session;

/// A declared property that a robot measured otherwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Contradiction {
    pub object: Uuid,
    pub object_type: Option<String>,
    pub property: String,
    pub declared: Declaration,
    /// What the measurement found: `true` when the property holds.
    pub measured: bool,
    /// The robot that measured, if a robot did.
    pub robot: Option<String>,
}

impl Contradiction {
    pub fn from_inconsistency(i: &Inconsistency) -> Self {
        Self {
            object: i.object,
            object_type: None,
            property: i.property.clone(),
            declared: i.declared.clone(),
            measured: i.p_true > 0.5,
            robot: robot_of(&i.measured_by),
        }
    }

    /// The contradictions in `object`'s beliefs: a declaration whose latest measurement
    /// says otherwise.
    pub fn in_object(object: &WorldObject) -> Vec<Self> {
        object
            .properties
            .iter()
            .filter_map(|(property, belief)| {
                let declared = belief.declared.clone()?;
                let (source, p_true) =
                    object.provenance.iter().rev().find_map(|p| match &p.act {
                        Act::Measured {
                            property: q,
                            p_true,
                        } if q == property => Some((&p.source, *p_true)),
                        _ => None,
                    })?;
                let contradicts = (p_true > 0.5) != declared.value && p_true != 0.5;
                contradicts.then(|| Self {
                    object: object.id,
                    object_type: Some(object.object_type.clone()),
                    property: property.clone(),
                    declared,
                    measured: p_true > 0.5,
                    robot: robot_of(source),
                })
            })
            .collect()
    }

    /// Who declared it, if an operator did.
    pub fn declared_by(&self) -> Option<&str> {
        match &self.declared.by {
            Source::Operator(op) => Some(op),
            Source::Robot(_) | Source::Map => None,
        }
    }

    /// One declaration is corrected once.
    fn key(&self) -> (Uuid, String, u64) {
        (self.object, self.property.clone(), self.declared.unix_ms)
    }

    /// The sentence without generation: plain, but still specific.
    fn plain(&self) -> String {
        let thing = self.object_type.as_deref().unwrap_or("object");
        let (was, is) = if self.declared.value {
            (self.property.clone(), format!("not {}", self.property))
        } else {
            (format!("not {}", self.property), self.property.clone())
        };
        format!("The {thing} said to be {was} is {is}.")
    }
}

fn robot_of(source: &Source) -> Option<String> {
    match source {
        Source::Robot(r) => Some(r.clone()),
        Source::Operator(_) | Source::Map => None,
    }
}

/// The declarations already corrected. The lock is held while a correction is generated
/// and sent, so a mission's final event waits for a correction already on its way.
#[derive(Default)]
pub struct Corrections {
    told: tokio::sync::Mutex<HashSet<(Uuid, String, u64)>>,
}

/// Where a correction goes and in which exchange.
pub struct Telling<'a> {
    pub session: &'a Session,
    pub keys: &'a Keys,
    pub timeout: Duration,
    /// The measuring robot's viewpoint, for naming the object.
    pub robot: Option<RobotContext>,
    /// Operators besides the declaring one (the one who commanded the push).
    pub also: Option<String>,
    /// The command the measurement belongs to, or nil.
    pub command_id: Uuid,
}

impl Corrections {
    /// Tells the declaring operator (and `also`) of each contradiction not told yet.
    pub async fn tell(&self, how: &Telling<'_>, found: Vec<Contradiction>) {
        let mut told = self.told.lock().await;
        for c in found {
            if told.contains(&c.key()) {
                continue;
            }
            let mut to: Vec<String> = c.declared_by().map(str::to_string).into_iter().collect();
            if let Some(op) = &how.also
                && !to.contains(op)
            {
                to.push(op.clone());
            }
            if to.is_empty() {
                continue;
            }
            let speaker = to[0].clone();
            let request = CorrectionRequest {
                robot: how.robot.clone(),
                speaker,
                object: c.object,
                property: c.property.clone(),
                measured: c.measured,
            };
            let text = match wire::get::<_, CorrectionReply>(
                how.session,
                &how.keys.grounding_correct(),
                &request,
                how.timeout,
            )
            .await
            {
                Ok(CorrectionReply { text: Some(text) }) => text,
                Ok(CorrectionReply { text: None }) => c.plain(),
                Err(e) => {
                    tracing::warn!("no correction sentence from grounding: {e}");
                    c.plain()
                }
            };
            tracing::info!(object = %c.object, property = %c.property, %text, "correction");
            let event = OperatorEvent {
                command_id: how.command_id,
                robot: c.robot.clone().unwrap_or_default(),
                status: MissionStatus::Running,
                text,
            };
            for op in &to {
                crate::relay::relay(how.session, how.keys, op, &event).await;
            }
            told.insert(c.key());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::common::Pose2;
    use schemas::world::{Belief, Category, Provenance};

    fn barrel(declared: bool, measured: f64) -> WorldObject {
        let mut o = WorldObject::new(
            Uuid::from_u128(1),
            Category::Object,
            "barrel",
            Pose2::default(),
            Source::Map,
        );
        let mut belief = Belief::new(1.0, 1.0);
        belief.declared = Some(Declaration {
            by: Source::Operator("op".into()),
            value: declared,
            unix_ms: 5,
        });
        o.properties.insert("full".into(), belief);
        o.provenance.push(Provenance {
            source: Source::Robot("ur5".into()),
            act: Act::Measured {
                property: "full".into(),
                p_true: measured,
            },
            unix_ms: 9,
        });
        o
    }

    #[test]
    fn a_measurement_against_the_declaration_is_a_contradiction_and_agreement_is_not() {
        let found = Contradiction::in_object(&barrel(true, 0.02));
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].robot.as_deref(), Some("ur5"));
        assert_eq!(found[0].declared_by(), Some("op"));
        assert!(!found[0].measured);
        assert_eq!(found[0].plain(), "The barrel said to be full is not full.");
        assert!(Contradiction::in_object(&barrel(true, 0.98)).is_empty());
        assert!(Contradiction::in_object(&barrel(false, 0.02)).is_empty());
    }
}
